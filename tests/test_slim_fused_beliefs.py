"""The compiled SLiM step (models/slim_fused.py) against the torch reference (models/slim.py) from
generated beliefs, and its polynomial math (no libm calls) against numpy's."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from models import slim_fused
from models.slim import SlimConfig, SlimFilter
from models.slim_fused_math import (
    _cos_turn,
    _exp32,
    _exp_neg,
    _log_unit,
    _normalise,
    _phi_sum,
    normals,
)
from tests.test_slim_fused import SMAP, _filter, steps_agree

_F = dict(allow_nan=False, allow_infinity=False)


def test_the_step_is_recompiled_when_its_math_changes() -> None:
    """numba caches models/slim_fused.py's machine code keyed on that file alone; it inlines
    models/slim_fused_math.py's kernels, so the pinned hash of that file must be current."""
    path = Path(slim_fused.__file__).with_name("slim_fused_math.py")
    assert hashlib.sha256(path.read_bytes()).hexdigest() == slim_fused.MATH_SHA256


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(1, 300), elements=st.floats(0.0, 1.0, exclude_max=True, **_F)))
def test_the_log_of_a_unit_draw_is_numpys(u: np.ndarray) -> None:
    v = 1.0 - u
    assert np.allclose(_log_unit(v), np.log(v), rtol=1e-13, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(1, 200), elements=st.floats(1e-12, 1e12, **_F)))
def test_the_log_of_a_potential_ratio_is_numpys(v: np.ndarray) -> None:
    """The change of eq. 5.3's log context potential: a ratio of floored potentials, any positive value."""
    assert np.allclose(_log_unit(v), np.log(v), rtol=1e-13, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 2 * math.pi, **_F))
def test_the_cosine_of_a_turn_is_numpys(a: float) -> None:
    assert abs(_cos_turn(a) - math.cos(a)) <= 1e-11


@settings(max_examples=40, deadline=None)
@given(st.floats(-80.0, 0.0, **_F))
def test_the_exponentials_are_numpys(e: float) -> None:
    assert abs(_exp_neg(e) / math.exp(e) - 1.0) <= 5e-8
    if e >= -40.0:
        assert abs(float(_exp32(np.float32(e))) / math.exp(float(np.float32(e))) - 1.0) <= 2e-5


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 400), st.integers(0, 10_000))
def test_the_step_normals_are_box_muller(n_normal: int, seed: int) -> None:
    """The step's normals are :class:`models.slim_sampling.Draws`' Box-Muller on the same draw."""
    half = (n_normal + 1) // 2
    buf = torch.rand(7 + 2 * half, generator=torch.Generator().manual_seed(seed))
    got = normals(buf.numpy(), 7, n_normal)
    u1, a = buf[7:7 + half].double(), (buf[7 + half:] * (2 * math.pi)).double()
    r = torch.sqrt(-2 * torch.log1p(-u1))
    want = torch.cat([r * torch.cos(a), r * torch.sin(a)]).float()
    assert np.allclose(got, want.numpy(), atol=2e-6, rtol=1e-6)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float32, (3, 40), elements=st.floats(-200.0, 5.0, width=32, **_F)))
def test_the_normalised_weights_are_a_softmax(logw: np.ndarray) -> None:
    out = np.empty_like(logw)
    _normalise(logw, out)
    d = np.maximum(logw.astype(np.float64) - logw.max(1, keepdims=True), -80.0)
    want = np.exp(d) / np.exp(d).sum(1, keepdims=True)
    assert np.allclose(out, want, rtol=1e-5, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float32, (2, 60), elements=st.floats(0.0, 10.0, width=32, **_F)),
       arrays(np.float32, (16, 2), elements=st.floats(0.0, 10.0, width=32, **_F)),
       st.floats(0.05, 1.0), st.floats(0.05, 1.0), st.floats(-3.0, -0.1))
def test_the_float32_context_sum_is_the_plain_sum(pts: np.ndarray, reps: np.ndarray, hj: float, hi: float,
                                                  g: float) -> None:
    """sum_l alpha_j(l) phi_c of eq. 5.3 (In/On boxes and the Proximity Gaussian) in float32 equals
    the float64 sum (Proximity dropped below e^-40, as documented)."""
    rep_w = np.full(16, 1 / 16, dtype=np.float32)
    tab = np.array([hj, hj * 0.7, hi, hi * 0.6, 0.3, 0.2, 0.5, g, 0.01], dtype=np.float32)
    acc = np.empty(60, dtype=np.float32)
    _phi_sum(pts[0], pts[1], reps, rep_w, tab, acc)
    t = tab.astype(np.float64)
    dx = np.abs(pts[0][:, None].astype(np.float64) - reps[None, :, 0])
    dy = np.abs(pts[1][:, None].astype(np.float64) - reps[None, :, 1])
    e = (dx**2 + dy**2) * t[7]
    k = np.where(e > -40, t[6] * np.exp(np.maximum(e, -40)), 0.0)
    k += np.where((dx <= t[0]) & (dy <= t[1]), t[4], 0.0) + np.where((dx <= t[2]) & (dy <= t[3]), t[5], 0.0)
    want = (k * rep_w.astype(np.float64)).sum(1)
    # a difference sitting on a box edge may round to the other side in float32: one term of 1/16
    off = np.abs(acc - want) > 1e-5 * (1 + want)
    assert int(off.sum()) <= 2
    assert np.all(np.abs(acc - want)[off] <= (t[4] + t[5]) / 16 + 1e-5)


_CLUSTER = st.tuples(st.floats(0.5, 9.5), st.floats(0.5, 4.5), st.floats(0.02, 2.0), st.floats(0.0, 3.0))


def _belief(f: SlimFilter, clusters: list, anchored: list, evidence: list, seed: int) -> None:
    """Put a generated belief into ``f``: per object, particles scattered around a centre (spread in
    m, clipped to the map), weights e^(skew * N(0, 1)) normalised; anchors and evidence as given."""
    g = torch.Generator().manual_seed(seed)
    n, m = f.weights.shape
    parts, weights = [], []
    for x, y, spread, skew in clusters[:n]:
        p = torch.tensor([x, y]) + spread * torch.randn(m, 2, generator=g)
        parts.append(torch.stack([p[:, 0].clamp(0.05, 9.95), p[:, 1].clamp(0.05, 4.95)], 1))
        w = torch.exp(skew * torch.randn(m, generator=g))
        weights.append(w / w.sum())
    f.particles, f.weights = torch.stack(parts).contiguous(), torch.stack(weights).contiguous()
    f.anchored = torch.tensor(anchored[:n], dtype=torch.bool)
    f.evidence = torch.tensor(evidence[:n], dtype=torch.float32) * f.anchored
    f._ctx_on = f.localised()
    f._ctx_reps = f._representatives(f.particles, f.weights)
    f._prior_done = True


_POSE = st.tuples(st.floats(0.4, 9.6), st.floats(0.4, 4.6), st.floats(-math.pi, math.pi))
_DET = st.tuples(st.sampled_from(["Cup", "Table", "Sofa"]), st.floats(-math.pi, math.pi), st.floats(0.05, 0.5),
                 st.one_of(st.none(), st.floats(0.5, 3.5)))


@settings(max_examples=12, deadline=None)
@given(st.lists(_CLUSTER, min_size=3, max_size=3), st.lists(st.booleans(), min_size=3, max_size=3),
       st.lists(st.floats(0.0, 6.0), min_size=3, max_size=3),
       st.lists(st.tuples(_POSE, st.lists(_DET, max_size=2), st.booleans()), min_size=1, max_size=3),
       st.integers(0, 10_000))
def test_the_compiled_step_equals_the_reference_from_generated_beliefs(clusters: list, anchored: list,
                                                                       evidence: list, steps: list, seed: int) -> None:
    """From a generated belief (compact or spread, flat or peaked weights, anchored or not: the
    localised / context branches of eq. 5.3 and the anchor release), the compiled step and the torch
    reference give the same particles, weights, anchors, evidence and view memory, step by step."""
    ref = _filter(seed)
    fused = SlimFilter(ref.objects, SMAP, ref.relations, torch.ones(3, 2), SlimConfig(fused=True), seed=seed)
    ref = SlimFilter(ref.objects, SMAP, ref.relations, torch.ones(3, 2), SlimConfig(fused=False), seed=seed)
    _belief(ref, clusters, anchored, evidence, seed)
    steps_agree(ref, fused, steps)
