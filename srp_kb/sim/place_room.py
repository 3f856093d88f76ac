"""Room left beside a place for the objects still to come near it (seed 3.5.3: the plan is
over relations, placed edge by edge; a place that satisfies near(x, a) can leave x where no
spot near it is free for the object y of a later near(y, x) goal).

:func:`room_for` tells, for each candidate pose of the placed object, whether a pose of
each waiting object exists on the same surface, inside it, in x's near ring (the same gaps
as :mod:`srp_kb.sim.place_poses` samples) and clear of the other objects and of x itself:
a what-if over the place sampler with x already there. Vectorised: the [K candidates, M
draws] footprints are tested at once.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

#: candidate poses checked, and draws per candidate and waiting object
CHECKED = 96
DRAWS = 160


def outline(fp: Polygon) -> np.ndarray:
    """A footprint's outline [K, 2] relative to its centroid (as it rests now)."""
    xy = np.asarray(fp.exterior.coords)[:-1]
    return xy - np.asarray([fp.centroid.x, fp.centroid.y])


def room_for(fps: np.ndarray, waiting: Sequence[np.ndarray], inner: Polygon, obstacles: Sequence[Polygon],
             gap: tuple[float, float], clearance: float, rng: np.random.Generator) -> np.ndarray:
    """How many of the ``waiting`` outlines (each [K_j, 2] about its centre) still fit near
    each candidate footprint of ``fps`` [N] (shapely polygons), together: an int array [N],
    counted for the first :data:`CHECKED` candidates (the rest count 0).

    The largest waiting object first, each fits when one of :data:`DRAWS` poses (centre in
    the candidate's grown bounds, a quarter turn) lies within ``inner``, at a footprint gap
    in ``gap`` from the candidate, clear of ``obstacles``, of the candidate and of the
    waiting objects fitted before it (grown by ``clearance``) and within the near gap of
    those too (partners of one object are often each other's: a triangle of near goals
    needs them side by side, not on opposite sides of it); of the poses that fit, the one
    closest to the candidate is kept."""
    n = len(fps)
    out = np.zeros(n, dtype=int)
    k = min(n, CHECKED)
    if k == 0 or not waiting:
        return out
    bounds = shapely.bounds(fps[:k])                                   # [k, 4]
    grown = shapely.buffer(fps[:k], clearance)
    fitted: list[tuple[np.ndarray, np.ndarray]] = []   # ([k] grown, [k] as drawn), None where none fit
    for shape in sorted(waiting, key=lambda q: -float(np.ptp(q[:, 0]) * np.ptp(q[:, 1]))):
        r = float(np.abs(shape).max())
        lo = bounds[:, :2] - (gap[1] + r)                              # [k, 2]
        hi = bounds[:, 2:] + (gap[1] + r)
        u = rng.uniform(size=(k, DRAWS, 2))
        centres = lo[:, None, :] + u * (hi - lo)[:, None, :]           # [k, M, 2]
        turns = rng.integers(4, size=(k, DRAWS)) * (np.pi / 2)
        c, s = np.cos(turns)[..., None], np.sin(turns)[..., None]      # [k, M, 1]
        ring = np.concatenate([shape, shape[:1]])                      # [P + 1, 2]
        px = centres[..., :1] + c * ring[None, None, :, 0] - s * ring[None, None, :, 1]
        py = centres[..., 1:] + s * ring[None, None, :, 0] + c * ring[None, None, :, 1]
        polys = shapely.polygons(np.stack([px, py], axis=-1).reshape(k * DRAWS, -1, 2))
        ok = shapely.within(polys, inner)
        own = np.repeat(np.arange(k), DRAWS)
        d = shapely.distance(polys, fps[:k][own])
        ok &= (d >= gap[0]) & (d <= gap[1]) & ~shapely.intersects(polys, grown[own])
        for o in obstacles:
            ok &= ~shapely.intersects(polys, o)
        for f, raw in fitted:
            ok &= ~shapely.intersects(polys, f[own])
            d_prev = shapely.distance(polys, raw[own])                  # NaN where it did not fit
            ok &= ~(d_prev > gap[1])
        ok2 = ok.reshape(k, DRAWS)
        has = ok2.any(axis=1)
        out[:k] += has
        # the fitted pose closest to the candidate: the tightest packing leaves the most room
        pick = np.where(ok2, d.reshape(k, DRAWS), np.inf).argmin(axis=1)
        first = np.where(has, polys.reshape(k, DRAWS)[np.arange(k), pick], None)
        fitted.append((shapely.buffer(first, clearance), first))
    return out
