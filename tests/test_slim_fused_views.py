"""The compiled SLiM step's branch-free loops equal their plain definitions: the depth profile of a
pose (E of eq. 5.2: per ray, the nearest wall segment), the view memory raster's update (+1 per
range at each cell centre in E) and the systematic picks (torch.searchsorted on the cumulative weights)."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.slim_fused import _representatives
from models.slim_fused_views import profile_kernel, raster_add_kernel, view_box

_XY = st.floats(-4.0, 4.0, allow_nan=False)
_SEG = st.tuples(_XY, _XY, _XY, _XY, st.floats(0.0, 0.2), st.floats(0.01, 0.5))


def _walls(segs: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    a = np.array([[s[0], s[1]] for s in segs], dtype=np.float64).reshape(-1, 2)
    # the perpendicular of each edge, scaled so that (a - c) . eperp / (u . eperp) is the ray's length
    e = np.array([[s[2] - s[0], s[3] - s[1]] for s in segs], dtype=np.float64).reshape(-1, 2)
    eperp = np.ascontiguousarray(np.stack([-e[:, 1], e[:, 0]]))
    reach = np.array([s[4] for s in segs], dtype=np.float64)
    floor = np.array([s[5] for s in segs], dtype=np.float64)
    return a, eperp, reach, floor


def _plain_profile(cx: float, cy: float, ang: np.ndarray, a: np.ndarray, eperp: np.ndarray, reach: np.ndarray,
                   floor: np.ndarray) -> np.ndarray:
    """Ray by ray, segment by segment (the order of the original kernel)."""
    prof = np.empty(ang.shape[0] + 2, dtype=np.float32)
    prof[0] = prof[-1] = -1.0
    for q, th in enumerate(ang):
        ux, uy = math.cos(th), math.sin(th)
        best = math.inf
        for s in range(a.shape[0]):
            ax, ay = a[s, 0] - cx, a[s, 1] - cy
            ex, ey = eperp[0, s], eperp[1, s]
            denom = ux * ex + uy * ey
            if denom == 0.0:
                continue
            t = (ax * ex + ay * ey) * (1.0 / denom)
            sg = (-ux * ay + uy * ax) * (1.0 / denom)
            if t >= 0.0 and abs(sg - 0.5) <= 0.5:
                best = min(best, t - reach[s] / max(abs(denom), floor[s]))
        prof[q + 1] = max(best, 0.0)
    return prof


@settings(max_examples=40, deadline=None)
@given(st.lists(_SEG, max_size=12), _XY, _XY, st.floats(-math.pi, math.pi), st.integers(1, 40))
def test_the_depth_profile_is_the_nearest_segment_per_ray(segs: list, cx: float, cy: float, yaw: float, bins: int) -> None:
    a, eperp, reach, floor = _walls(segs)
    ang = yaw + np.linspace(-0.5, 0.5, bins)
    got = profile_kernel(cx, cy, ang, a, eperp, reach, floor)
    assert np.array_equal(got, _plain_profile(cx, cy, ang, a, eperp, reach, floor))


def _plain_add(raster: np.ndarray, cut: np.ndarray, box: tuple, cx: float, cy: float, yaw: float, prof: np.ndarray,
               scale: float, grid: np.ndarray) -> None:
    """Cell by cell: +1 per range where the cell centre is in E (in front, in its column's free depth, in range)."""
    c, s, bins = math.cos(yaw), math.sin(yaw), prof.shape[0] - 2
    far = float(cut.max()) + 0.2
    for r in range(box[0], box[1]):
        for q in range(box[2], box[3]):
            x, y = grid[0] + grid[2] * (q - 1 + 0.5), grid[1] + grid[2] * (r - 1 + 0.5)
            lx, ly = (x - cx) * c + (y - cy) * s, -(x - cx) * s + (y - cy) * c
            if lx <= 0.0:
                continue
            dist = math.sqrt(lx * lx + ly * ly) - 0.2
            if dist >= far - 0.2:
                continue
            col = int(min(max((ly / max(lx, 1e-6)) * scale + (bins / 2 + 1), 0.0), float(bins + 1)))
            for u in range(raster.shape[0]):
                if min(prof[col], cut[u]) > dist:
                    raster[u, r, q] += 1.0


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 6.0), st.floats(0.0, 5.0), st.floats(-math.pi, math.pi), st.floats(0.3, 2.0),
       st.lists(st.floats(0.0, 6.0), min_size=18, max_size=18), st.lists(st.floats(0.5, 3.5), min_size=1, max_size=3))
def test_the_raster_update_counts_the_cell_centres_in_e(cx: float, cy: float, yaw: float, hfov: float, depth: list,
                                                        ranges: list) -> None:
    grid = np.array([-0.5, -0.3, 0.1, 60, 50], dtype=np.float64)
    prof = np.array([-1.0, *depth[:16], -1.0], dtype=np.float32)
    cut = np.array(ranges, dtype=np.float32) - np.float32(0.2)
    scale = 16 / (2 * math.tan(hfov / 2))
    box = view_box(cx, cy, yaw, hfov, float(cut.max()) + 0.2, -0.5, -0.3, 0.1, 60, 50)
    got = np.zeros((len(ranges), 52, 62), dtype=np.float32)
    want = got.copy()
    raster_add_kernel(got, cut, box, cx, cy, math.cos(yaw), math.sin(yaw), prof, scale, 16, -0.5, -0.3, 0.1)
    _plain_add(want, cut, box, cx, cy, yaw, prof, scale, grid)
    assert np.array_equal(got, want)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 5), st.integers(1, 60), st.integers(1, 20), st.integers(0, 10_000))
def test_the_representatives_are_the_systematic_picks(n: int, m: int, c: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    parts = torch.rand(n, m, 2, generator=g)
    w = torch.rand(n, m, generator=g) ** 4  # uneven, some near zero
    w = w / w.sum(1, keepdim=True)
    reps, rw = np.empty((n, min(c, m), 2), dtype=np.float32), np.empty((n, min(c, m)), dtype=np.float32)
    _representatives(parts.numpy(), w.numpy(), c, reps, rw)
    if c >= m:
        assert np.array_equal(reps, parts.numpy()) and np.array_equal(rw, w.numpy())
        return
    cdf = torch.cumsum(w, 1)
    x = (torch.arange(c, dtype=torch.float32) + 0.5).div(c).unsqueeze(0) * cdf[:, -1:]
    idx = torch.searchsorted(cdf, x).clamp_max(m - 1)
    assert np.array_equal(reps, torch.gather(parts, 1, idx.unsqueeze(-1).expand(n, c, 2)).numpy())
    assert np.allclose(rw, 1.0 / c)
