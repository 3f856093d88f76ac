"""Aliased landmarks (models.slim_alias): located landmarks of one class whose footprints overlap are one
physical object, so eq. 5.3's product in the target's refreshed prior takes one potential's worth of them
(the geometric mean of the group's), and landmarks apart keep the plain product."""

from __future__ import annotations

import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT, R_IN, R_PROX
from models.search_map import MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_alias import alias_weights

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (12, 0), (12, 6), (0, 6)))]
WALLS = [((0, 0), (12, 0)), ((12, 0), (12, 6)), ((12, 6), (0, 6)), ((0, 6), (0, 0))]
SMAP = SearchMap.build(ROOMS, WALLS, [])
BOX = (0.3, 0.2, 0.12)


def _groups(mean: list, cls: list, on: list, half: list) -> list[float]:
    """The plain definition: connected components of "both located, same class, footprints overlap"."""
    n = len(mean)
    seen, out = [-1] * n, [1.0] * n
    for s in range(n):
        if seen[s] >= 0:
            continue
        comp, todo = [], [s]
        seen[s] = s
        while todo:
            a = todo.pop()
            comp.append(a)
            for b in range(n):
                if seen[b] < 0 and on[a] and on[b] and cls[a] == cls[b] and all(
                        abs(mean[a][k] - mean[b][k]) < half[a][k] + half[b][k] for k in range(2)):
                    seen[b] = s
                    todo.append(b)
        for a in comp:
            out[a] = 1.0 / len(comp)
    return out


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 7), seed=st.integers(0, 10_000), spread=st.floats(0.2, 3.0))
def test_the_exponents_are_one_over_the_group_size(n: int, seed: int, spread: float) -> None:
    """Each located object's exponent is 1 / (the size of its group of one class linked by overlapping
    footprints, transitively); an unlocated object, or one alone, keeps 1; a group's exponents sum to 1."""
    g = torch.Generator().manual_seed(seed)
    reps = torch.rand(n, 4, 2, generator=g) * spread
    rep_w = torch.rand(n, 4, generator=g) + 0.1
    cls = torch.randint(0, 2, (n,), generator=g)
    on = torch.rand(n, generator=g) < 0.8
    half = torch.rand(n, 2, generator=g) * 0.4 + 0.05
    got = alias_weights(reps, rep_w, on, cls, half)
    mean = ((reps * rep_w.unsqueeze(-1)).sum(1) / rep_w.sum(1, keepdim=True)).tolist()
    want = _groups(mean, cls.tolist(), on.tolist(), half.tolist())
    assert torch.allclose(got, torch.tensor(want), atol=1e-6)
    assert all(float(got[i]) == 1.0 for i in range(n) if not bool(on[i]))


def _prior(boxes: list[tuple[float, float]], b_in: list[float], merge: bool = True) -> torch.Tensor:
    """The target's refreshed log prior over the cells (no view yet) with Box landmarks pinned at ``boxes``."""
    objs = [SlimObject("coke", "Coke", (0.06, 0.06, 0.12), 1.5)]
    objs += [SlimObject(f"box{k}", "Box", BOX, 3.0, pinned=True, container=True) for k in range(len(boxes))]
    n = len(objs)
    rel = torch.zeros(n, n, 6)
    rel[..., R_DISJOINT] = 1.0
    for k, b in enumerate(b_in, start=1):
        rel[0, k] = 0.0
        rel[0, k, R_IN], rel[0, k, R_PROX], rel[0, k, R_DISJOINT] = b, 0.1, 0.9 - b
    f = SlimFilter(objs, SMAP, rel, torch.ones(n, 1), SlimConfig(merge_aliases=merge), seed=0)
    for k, xy in enumerate(boxes, start=1):
        f.set_prior(k, xy, 0.0)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))
    g = f.memory_log_posterior(0)
    ok = torch.isfinite(g)
    g = g[ok] - f._cell_logp[0][ok]  # the context's part (the room prior's cumsum rounding taken out)
    return g - g.mean()


@settings(max_examples=4, deadline=None)
@given(b1=st.floats(0.25, 0.8), b2=st.floats(0.25, 0.8), dx=st.floats(-0.25, 0.25), dy=st.floats(-0.15, 0.15))
@example(b1=0.5, b2=0.5, dx=0.0, dy=0.0)
def test_two_boxes_on_one_box_lend_one_potential(b1: float, b2: float, dx: float, dy: float) -> None:
    """Two Box landmarks localised onto one box (footprints overlap): the refreshed prior is the geometric mean
    of the two one-box priors (one potential's worth), not their product; co-located with equal B(In), it is
    the one-box prior itself. With the merge off (``SlimConfig(merge_aliases=False)``): the product."""
    a, b = (4.0, 3.0), (4.0 + dx, 3.0 + dy)
    both = _prior([a, b], [b1, b2])
    one_a, one_b = _prior([a], [b1]), _prior([b], [b2])
    assert torch.allclose(both, 0.5 * (one_a + one_b), atol=1e-3)
    product = _prior([a, b], [b1, b2], merge=False)
    assert torch.allclose(product, one_a + one_b, atol=1e-3)
    # the box's place: the merged prior is less peaked there than the double-counted product
    assert float(both.max()) < float(product.max()) - 1.0
    if dx == 0 and dy == 0 and b1 == b2:
        assert torch.allclose(both, one_a, atol=1e-3)


@settings(max_examples=3, deadline=None)
@given(b1=st.floats(0.25, 0.8), b2=st.floats(0.25, 0.8), x2=st.floats(6.0, 10.0))
def test_boxes_apart_keep_eq_5_3_s_product(b1: float, b2: float, x2: float) -> None:
    """Two boxes whose footprints do not overlap are two objects: both potentials count (the plain product)."""
    a, b = (3.0, 3.0), (x2, 2.0)
    both = _prior([a, b], [b1, b2])
    assert torch.allclose(both, _prior([a], [b1]) + _prior([b], [b2]), atol=1e-3)
    assert torch.allclose(both, _prior([a, b], [b1, b2], merge=False), atol=1e-5)
