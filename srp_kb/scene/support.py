"""The support model in the world: where an object, at its pose, carries what rests on it.

One place turns a class's support surfaces (:func:`srp_kb.scene.shapes.support_surfaces`:
a tray's inner floor and rim tops, the top of anything else) into world heights and
ground-plane regions. The scene graph (CONTRACT section 2, rule 2, after seed section
3.4.2's support heuristic) of a file, of the settled simulation and of perceived estimates
all use :func:`world_surfaces`, as does the resting-pose projection of perceived beliefs.

An object tilted more than ``UPRIGHT_TOL`` from upright supports only on the top of its
oriented box (its shape's cavities no longer face up).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import Polygon

from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.geometry import footprint, z_range

UPRIGHT_TOL = 0.05
#: what rests on a walled surface (a tray's inner floor) lies within it up to this margin
#: (the 1 cm interpenetration a scene file may hold)
WALL_MARGIN = 0.01


@dataclass(frozen=True)
class WorldSurface:
    """A support surface in the world: height ``z`` over the ground-plane ``region``;
    ``walled``: only a footprint within the region (up to ``WALL_MARGIN``) rests on it."""

    z: float
    region: Polygon
    walled: bool = False


def is_upright(pose: Sequence[float], tol: float = UPRIGHT_TOL) -> bool:
    """Whether roll and pitch are both within ``tol`` of zero."""
    return abs(math.remainder(pose[3], 2 * math.pi)) <= tol and abs(math.remainder(pose[4], 2 * math.pi)) <= tol


def _rect(pose: Sequence[float], centre: tuple[float, float], half: tuple[float, float]) -> Polygon:
    c, s = math.cos(pose[5]), math.sin(pose[5])
    pts = []
    for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        x, y = centre[0] + u * half[0], centre[1] + v * half[1]
        pts.append((pose[0] + c * x - s * y, pose[1] + s * x + c * y))
    return Polygon(pts)


def world_surfaces(cls: str, pose: Sequence[float], size: Sequence[float]) -> list[WorldSurface]:
    """The support surfaces of an object of class ``cls`` at ``pose`` (highest first)."""
    bottom, top = z_range(pose, size)
    if is_upright(pose):
        try:
            surfaces = get_catalog().support_surfaces(cls, tuple(float(v) for v in size))
        except (KeyError, ValueError, LookupError):
            surfaces = []
        out = []
        for s in surfaces:
            region = _rect(pose, s.centre, s.half)
            if s.hole is not None:
                region = region.difference(_rect(pose, s.centre, s.hole))
            if not region.is_empty:
                out.append(WorldSurface(bottom + s.z, region, s.walled))
        if out:
            return sorted(out, key=lambda w: -w.z)
    return [WorldSurface(top, footprint(pose, size))]


def surface_under(surfaces: Sequence[WorldSurface], bottom: float, print_: Polygon, tol: float,
                  ) -> tuple[float, float] | None:
    """(surface z, overlap area) of the highest surface within ``tol`` of ``bottom`` whose
    region overlaps the footprint ``print_`` (holds it, when walled); None when there is none."""
    for s in surfaces:
        if abs(s.z - bottom) > tol:
            continue
        if s.walled and not s.region.buffer(WALL_MARGIN).contains(print_):
            continue
        overlap = print_.intersection(s.region).area
        if overlap > 1e-8:
            return s.z, overlap
    return None
