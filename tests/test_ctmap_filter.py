"""CT-Map's Pyro filter (models/ctmap_filter.py) and its extent evidence (models/ctmap_extent.py)."""

from __future__ import annotations

import math

import pyro
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap_extent import apparent_extent, extent_log_likelihood
from models.ctmap_filter import CTMapModel, ObjectsSMC, PredictionGuide
from models.ctmap_potentials import CameraView


def _smc(M: int) -> ObjectsSMC:
    return ObjectsSMC(CTMapModel(None), PredictionGuide(), M)


@settings(max_examples=25, deadline=None)
@given(M=st.integers(4, 64), N=st.integers(1, 5), data=st.data())
def test_each_object_is_resampled_by_its_own_weights(M: int, N: int, data: st.DataObject) -> None:
    """One dominant particle in object 0: all its particles become copies of it; the other
    objects (uniform weights) keep their particles (resampling is per object, not joint)."""
    pyro.set_rng_seed(data.draw(st.integers(0, 1000)))
    k = data.draw(st.integers(0, M - 1))
    smc = _smc(M)
    pose = torch.randn(M, N, 6)
    smc.state["pose"] = pose.clone()
    smc.state["cls"] = torch.arange(M)[:, None].expand(M, N).contiguous()
    logw = torch.zeros(M, N)
    logw[:, 0] = -50.0
    logw[k, 0] = 0.0
    smc.state._log_weights = logw
    smc._maybe_importance_resample()
    assert bool((smc.state["cls"][:, 0] == k).all())
    assert torch.equal(smc.state["pose"][:, 0], pose[k, 0].expand(M, 6))
    for i in range(1, N):
        # uniform weights: every particle kept once (systematic resampling of equal weights)
        assert sorted(smc.state["cls"][:, i].tolist()) == list(range(M))
    assert smc.fitness.shape == (M, N)
    assert float(smc.fitness[:, 0].max()) == 0.0


@settings(max_examples=10, deadline=None)
@given(M=st.integers(2, 32), N=st.integers(1, 4))
def test_weights_add_up_per_object_from_the_factor_sites(M: int, N: int) -> None:
    """``_update_weights`` keeps one weight per (particle, object) from the traced factors."""
    from pyro import poutine

    smc = _smc(M)
    smc.state["pose"] = torch.zeros(M, N, 6)
    smc.state._log_weights = torch.zeros(M, N)
    f = torch.randn(M, N)

    def model() -> None:
        with smc.particle_plate, pyro.plate("objects", N, dim=-1):
            pyro.factor("measurement", f)

    tr = poutine.trace(model).get_trace()
    smc._update_weights(tr, poutine.trace(lambda: None).get_trace())
    assert torch.allclose(smc.state._log_weights, f - f.amax(0, keepdim=True))


def _view(depth: float, H: int = 60, W: int = 80) -> CameraView:
    K = torch.tensor([[70.0, 0.0, W / 2], [0.0, 70.0, H / 2], [0.0, 0.0, 1.0]])
    return CameraView(torch.full((H, W), depth), K, torch.eye(4), 0.0)


@settings(max_examples=40, deadline=None)
@given(depth=st.floats(0.5, 5.0), w=st.floats(4.0, 70.0), h=st.floats(4.0, 50.0))
def test_apparent_extent_is_the_box_span_at_its_depth(depth: float, w: float, h: float) -> None:
    box = torch.tensor([[5.0, 5.0, 5.0 + w, 5.0 + h]])
    span = float(apparent_extent(_view(depth), box)[0])
    assert math.isclose(span, max(w, h) / 70.0 * depth, rel_tol=1e-4)


@settings(max_examples=40, deadline=None)
@given(span=st.floats(0.0, 4.0), sizes=st.lists(st.tuples(*[st.floats(0.02, 2.5)] * 3), min_size=1, max_size=6))
def test_extent_evidence_is_one_sided_and_monotone(span: float, sizes: list[tuple[float, float, float]]) -> None:
    """Classes at least as large as the span score 0; smaller ones lose more as the span grows."""
    size = torch.tensor(sizes)
    ll = extent_log_likelihood(torch.tensor([span, span + 0.5, float("nan")]), size)
    diag = size.norm(dim=-1)
    assert bool((ll <= 0).all())
    assert bool((ll[0][diag >= span] == 0).all())
    assert bool((ll[1] <= ll[0] + 1e-6).all())
    assert bool((ll[2] == 0).all())
