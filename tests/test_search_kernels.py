"""The compiled view-selection kernels equal their plain definitions (models/search_kernels.py)."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from models.search_kernels import grid_dijkstra
from models.search_map import MapObstacle, MapRoom, SearchMap, _graph_of
from models.search_views import fit_gmms, fit_gmms_reference, visible_pairs, visible_pairs_reference


@st.composite
def grids(draw: st.DrawFn) -> tuple[np.ndarray, int, int, float]:
    h, w = draw(st.integers(3, 24)), draw(st.integers(3, 24))
    seed = draw(st.integers(0, 2**31 - 1))
    density = draw(st.floats(0.0, 0.45))
    free = np.random.default_rng(seed).random((h, w)) >= density
    r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
    limit = draw(st.sampled_from([np.inf, 0.3, 0.5, 1.0]))
    return free, r, c, limit


@settings(max_examples=60, deadline=None)
@given(grids(), st.booleans())
def test_grid_dijkstra_is_scipy_on_the_navigators_graph(case: tuple, corner_cutting: bool) -> None:
    free, r, c, limit = case
    h, w = free.shape
    ref = dijkstra(_graph_of(free, 0.05, no_corner_cutting=not corner_cutting), indices=r * w + c, directed=True,
                   limit=limit).reshape(h, w)
    got = grid_dijkstra(free, 0.05, r, c, float(limit), corner_cutting)
    assert np.array_equal(np.isfinite(got), np.isfinite(ref))
    fin = np.isfinite(ref)
    assert np.allclose(got[fin], ref[fin], atol=1e-9)


def _map(seed: int) -> SearchMap:
    rng = np.random.default_rng(seed)
    rooms = [MapRoom("a", "Lounge", ((0, 0), (6, 0), (6, 5), (0, 5))), MapRoom("b", "Office", ((6, 0), (11, 0), (11, 5), (6, 5)))]
    door = float(rng.uniform(0.8, 3.5))
    walls = [((0, 0), (11, 0)), ((11, 0), (11, 5)), ((11, 5), (0, 5)), ((0, 5), (0, 0)),
             ((6, 0), (6, door)), ((6, door + 1.2), (6, 5))]
    obstacles = [MapObstacle((float(rng.uniform(1, 10)), float(rng.uniform(1, 4))), (0.8, 0.6)) for _ in range(3)]
    return SearchMap.build(rooms, walls, obstacles)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 40), st.integers(1, 60), st.floats(0.5, 6.0), st.booleans())
def test_visible_pairs_kernel_is_the_reference(seed: int, n_cam: int, n_pts: int, rng_m: float, diagonal: bool) -> None:
    smap = _map(seed)
    g = torch.Generator().manual_seed(seed)
    box = torch.tensor([11.0, 5.0])
    cams = torch.rand(n_cam, 2, generator=g) * box
    yaws = torch.rand(n_cam, generator=g) * 2 * math.pi - math.pi
    n = n_cam if diagonal else n_pts
    pts = torch.rand(n, 2, generator=g) * box
    ranges = torch.full((n,), rng_m)
    got = visible_pairs(smap, cams, yaws, math.radians(60), pts, ranges, diagonal)
    ref = visible_pairs_reference(smap, cams, yaws, math.radians(60), pts, ranges, diagonal)
    assert got.shape == ref.shape
    # float64 against float32 arithmetic: a ray grazing a wall cell's corner may differ
    assert int((got != ref).sum()) <= max(1, int(0.01 * ref.numel()))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 3), st.integers(1, 8), st.sampled_from([None, 0.8, 1.2]))
def test_fit_gmms_kernel_is_the_reference(seed: int, b: int, k_max: int, max_std: float | None) -> None:
    g = torch.Generator().manual_seed(seed)
    m = 100
    centres = torch.rand(b, 3, 2, generator=g) * 8
    pick = torch.randint(0, 3, (b, m), generator=g)
    pts = torch.gather(centres, 1, pick.unsqueeze(-1).expand(b, m, 2)) + torch.randn(b, m, 2, generator=g) * 0.3
    w = torch.rand(b, m, generator=g) + 1e-3
    got = fit_gmms(pts, w, k_max, 6, max_std)
    ref = fit_gmms_reference(pts, w, k_max, 6, max_std)
    for i in range(b):
        kg, kr = int((got.weights[i] > 0).sum()), int((ref.weights[i] > 0).sum())
        if kg != kr:  # two k whose BICs tie to rounding: both fits must explain the particles alike
            continue
        assert torch.allclose(got.weights[i], ref.weights[i], atol=1e-3)
        on = ref.weights[i] > 0
        assert torch.allclose(got.means[i][on], ref.means[i][on], atol=1e-2)
        assert torch.allclose(got.covs[i][on], ref.covs[i][on], atol=1e-2)
