"""The view kernels of the compiled SLiM step (:mod:`models.slim_step`), numba: the depth profile of
a camera pose (E of eq. 5.2, as :meth:`models.slim_views.ViewBank.frame`) and the view memory
raster's update (:meth:`ViewBank.add`). Self-contained (no calls into other modules' kernels):
numba's cache tracks the source of this file only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def view_box(cx, cy, yaw, hfov, rmax, org_x, org_y, res, w, h):  # noqa: ANN001, ANN201
    """The padded rows / columns ``(r0, r1, c0, c1)`` a view may touch (:meth:`ViewBank.add`): the
    bounding box of its field-of-view wedge, the arc sampled every <= 12 deg, plus a cell."""
    steps = max(2, int(math.ceil(hfov / math.radians(12))))
    x0 = x1 = cx
    y0 = y1 = cy
    for q in range(steps + 1):
        a = yaw - hfov / 2 + hfov * q / steps
        x, y = cx + rmax * math.cos(a), cy + rmax * math.sin(a)
        x0, x1, y0, y1 = min(x0, x), max(x1, x), min(y0, y), max(y1, y)
    c_lo, c_hi = int((x0 - org_x) / res) + 1, int((x1 - org_x) / res) + 1
    r_lo, r_hi = int((y0 - org_y) / res) + 1, int((y1 - org_y) / res) + 1
    return max(r_lo - 1, 0), min(max(r_hi + 2, 0), h + 2), max(c_lo - 1, 0), min(max(c_hi + 2, 0), w + 2)


@njit(cache=True, error_model="numpy")
def profile_kernel(cx, cy, ang, wall_a, eperp, reach, floor):  # noqa: ANN001, ANN201
    """The padded depth profile ``[B + 2]`` of a pose (:meth:`ViewBank.frame`): the free distance
    along each bin's ray to the first wall segment, less the wall cells' reach; -1 in the padding.
    Segments outer, bins inner (branch-free: the loop over the bins runs in SIMD lanes; the minimum
    over the segments is exact in any order)."""
    b = ang.shape[0]
    ux, uy = np.empty(b), np.empty(b)
    best = np.full(b, np.inf)
    for q in range(b):
        ux[q], uy[q] = math.cos(ang[q]), math.sin(ang[q])
    for s in range(wall_a.shape[0]):
        ax, ay = wall_a[s, 0] - cx, wall_a[s, 1] - cy
        ex, ey = eperp[0, s], eperp[1, s]
        rs, fs = reach[s], floor[s]
        for q in range(b):
            denom = ux[q] * ex + uy[q] * ey
            inv = 1.0 / denom  # error_model numpy: inf at 0 (such a ray never counts)
            t = (ax * ex + ay * ey) * inv
            sg = (-ux[q] * ay + uy[q] * ax) * inv
            hit = denom != 0.0 and t >= 0.0 and abs(sg - 0.5) <= 0.5
            best[q] = min(best[q], t - rs / max(abs(denom), fs)) if hit else best[q]
    prof = np.empty(b + 2, dtype=np.float32)
    prof[0] = -1.0
    prof[b + 1] = -1.0
    for q in range(b):
        prof[q + 1] = max(best[q], 0.0)
    return prof


@njit(cache=True)
def raster_add_kernel(raster, cut, box, cx, cy, c, s, prof, scale, bins, org_x, org_y, res):  # noqa: ANN001, ANN201
    """:meth:`ViewBank.add`: +1 at each cell (centre) of the box ``(r0, r1, c0, c1)`` in E, per range
    (``cut`` ``[U]`` = range - 0.2; the test of :func:`models.slim_fused._seen`, the column and distance
    once per cell). Per row: the cells' distances and free depths, then +1 (or +0) per range, each
    loop branch-free over the row's cells (SIMD lanes)."""
    r0, r1, c0, c1 = box
    far = cut.max() + 0.2
    nq = max(c1 - c0, 0)
    dist, free = np.empty(nq), np.empty(nq, dtype=np.float32)
    for r in range(r0, r1):
        y = org_y + res * (r - 1 + 0.5)
        for j in range(nq):
            x = org_x + res * (c0 + j - 1 + 0.5)
            dx, dy = x - cx, y - cy
            lx, ly = dx * c + dy * s, -dx * s + dy * c
            d = math.sqrt(lx * lx + ly * ly) - 0.2
            col = int(min(max((ly / max(lx, 1e-6)) * scale + (bins / 2 + 1), 0.0), float(bins + 1)))
            free[j] = prof[col]
            # behind the camera (the padding bin, -1) or past the farthest range: never in E
            dist[j] = d if (lx > 0.0 and d < far - 0.2) else np.inf
        for u in range(raster.shape[0]):
            cu = cut[u]
            row = raster[u, r]
            for j in range(nq):
                row[c0 + j] += 1.0 if min(free[j], cu) > dist[j] else 0.0


@njit(cache=True)
def view_profile(cx, cy, yaw, ang, wall_a, eperp, reach, floor):  # noqa: ANN001, ANN201
    """The padded depth profile ``[B + 2]`` at a pose, ``ang`` the bins' bearings off the optical
    axis (no walls: free to infinity)."""
    if wall_a.shape[0]:
        return profile_kernel(cx, cy, ang + yaw, wall_a, eperp, reach, floor)
    prof = np.full(ang.shape[0] + 2, np.inf, dtype=np.float32)
    prof[0] = prof[-1] = -1.0
    return prof


@njit(cache=True)
def view_add(raster, cut, cx, cy, yaw, hfov, rmax, grid, prof, scale):  # noqa: ANN001, ANN201
    """Add the view at (cx, cy, yaw) to the raster (+1 per range at each cell centre in E)."""
    box = view_box(cx, cy, yaw, hfov, rmax, grid[0], grid[1], grid[2], int(grid[3]), int(grid[4]))
    raster_add_kernel(raster, cut, box, cx, cy, math.cos(yaw), math.sin(yaw), prof, scale, prof.shape[0] - 2,
                      grid[0], grid[1], grid[2])
