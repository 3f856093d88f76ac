"""Primitive part geometry of every shape, shared by the simulator and the depth renderer.

An object's frame sits at the centre of the bottom face of its bounding box ``size =
(sx, sy, sz)``, z up. Each shape is a list of :class:`Part` (boxes and cylinders) in that
frame; pybullet compounds and the DIGEST ray caster build exactly these parts.

Shapes (all lengths in metres):

- ``box``: one box filling the bounding box.
- ``cylinder``: one cylinder, radius ``min(sx, sy) / 2``, height ``sz``, axis z.
- ``tray``: a base slab ``sx x sy x 0.008`` (z 0..0.008) and four rims 0.01 thick along the
  edges, from the base top to ``sz``. Inner floor at z = 0.008; usable area
  ``(sx - 0.02) x (sy - 0.02)``. Any rim height: its support surfaces
  (:func:`support_surfaces`) are the inner floor and the rim tops.
- ``open_box``: base 0.01 thick and four walls 0.01 thick up to ``sz``; open top. Inner
  floor z = 0.01, inner area ``(sx - 0.02) x (sy - 0.02)``.
- ``bowl``: a base disk (radius r = ``min(sx, sy) / 2``, 0.004 thick) and a wall ring
  approximated by 12 box staves 0.004 thick, from z = 0.004 to ``sz``, whose outer corners
  lie on the circle of radius r (stave k at yaw ``k * 30 deg``). Inner floor z = 0.004,
  usable disc of radius ``r cos(15 deg) - 0.004``.
- ``mug``: a bowl-like body of radius ``sy / 2`` centred at ``x = -sx/2 + sy/2`` plus a
  handle box from the body's wall to ``x = sx/2``, 0.012 wide (y), z from 0.25 sz to 0.8 sz.
- ``cabinet``: a box open at its front (+x): bottom and top slabs, back wall (-x) and two
  side walls, all 0.02 thick, and one shelf 0.02 thick at mid height. Inner floor z = 0.02.
  The Fridge uses it too.
- ``sink``: a base block up to ``sz - 0.2`` and a basin of four walls 0.02 thick above it;
  the basin floor (the base top, z = ``sz - 0.2``) is the inner floor.
- ``table``: a top slab 0.04 thick at ``sz - 0.04 .. sz`` and four 0.05 x 0.05 legs inset
  0.03 from the edges (Table, CoffeeTable, Desk).
- ``sofa``: a seat box over the whole footprint up to 0.45 (or ``sz`` when lower) and a
  back box 0.2 deep along the -y edge up to ``sz``. The sofa faces +y.
- ``shelf``: an open-front bookcase facing +y: a back panel along the -y edge and two side
  panels, all 0.02 thick and ``sz`` high, and ``shelf_boards(sz)`` boards 0.02 thick
  between the sides (the bottom board on the ground, the top one the shelf's top, the rest
  evenly spaced: compartments of about ``SHELF_PITCH``). Every board's top is a support
  surface (:func:`support_surfaces`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

TRAY_BASE = 0.008
TRAY_RIM = 0.01
BOX_WALL = 0.01
BOWL_WALL = 0.004
BOWL_STAVES = 12
CABINET_WALL = 0.02
SINK_DEPTH = 0.2
TABLE_TOP = 0.04
TABLE_LEG = 0.05
TABLE_INSET = 0.03
SOFA_SEAT = 0.45
SOFA_BACK = 0.2
SHELF_WALL = 0.02
#: the clear height a shelf compartment aims at (m): boards at known heights
SHELF_PITCH = 0.32

SHAPES = ("box", "cylinder", "tray", "open_box", "bowl", "mug", "cabinet", "sink", "table", "sofa", "shelf")


@dataclass(frozen=True)
class Part:
    """One primitive of a shape, in the object frame.

    ``kind`` is ``"box"`` or ``"cylinder"`` (axis along the part's z). ``centre`` is the
    part's centre; ``half_extents`` its half sizes (a cylinder: ``(r, r, h / 2)``); ``yaw``
    its rotation about the object's z axis (radians).
    """

    kind: str
    centre: Vec3
    half_extents: Vec3
    yaw: float = 0.0

    @property
    def radius(self) -> float:
        return self.half_extents[0]

    @property
    def height(self) -> float:
        return 2.0 * self.half_extents[2]


@dataclass(frozen=True)
class SupportArea:
    """Where ``on:`` / ``in:`` puts an object, in the supporter's frame.

    ``height`` is the z of the surface; the area is a rectangle (``radius`` None: centre
    +- ``half``) or a disc of ``radius`` about ``centre``.
    """

    height: float
    centre: tuple[float, float]
    half: tuple[float, float]
    radius: float | None = None


def _box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> Part:
    return Part("box", ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
                ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2))


def _walls(sx: float, sy: float, t: float, z0: float, z1: float) -> list[Part]:
    """Four walls of thickness ``t`` on the edges of an ``sx x sy`` rectangle."""
    hx, hy = sx / 2, sy / 2
    return [
        _box(-hx, hx, hy - t, hy, z0, z1),
        _box(-hx, hx, -hy, -hy + t, z0, z1),
        _box(hx - t, hx, -hy + t, hy - t, z0, z1),
        _box(-hx, -hx + t, -hy + t, hy - t, z0, z1),
    ]


def _open_cylinder(cx: float, r: float, sz: float) -> list[Part]:
    """Base disk plus 12 staves whose outer corners lie on radius ``r``."""
    t = BOWL_WALL
    parts = [Part("cylinder", (cx, 0.0, t / 2), (r, r, t / 2))]
    step = 2 * math.pi / BOWL_STAVES
    apothem = r * math.cos(step / 2)
    half_len = r * math.sin(step / 2)
    zc, hz = (t + sz) / 2, (sz - t) / 2
    for k in range(BOWL_STAVES):
        a = k * step
        rc = apothem - t / 2
        parts.append(Part("box", (cx + rc * math.cos(a), rc * math.sin(a), zc), (t / 2, half_len, hz), a))
    return parts


def parts_for_shape(shape: str, size: Vec3) -> list[Part]:
    """The primitive parts of ``shape`` at bounding box ``size`` (see the module docstring)."""
    sx, sy, sz = (float(v) for v in size)
    hx, hy = sx / 2, sy / 2
    if shape == "box":
        return [_box(-hx, hx, -hy, hy, 0.0, sz)]
    if shape == "cylinder":
        r = min(sx, sy) / 2
        return [Part("cylinder", (0.0, 0.0, sz / 2), (r, r, sz / 2))]
    if shape == "tray":
        base = min(TRAY_BASE, sz)
        return [_box(-hx, hx, -hy, hy, 0.0, base), *_walls(sx, sy, TRAY_RIM, base, sz)]
    if shape == "open_box":
        return [_box(-hx, hx, -hy, hy, 0.0, BOX_WALL), *_walls(sx, sy, BOX_WALL, BOX_WALL, sz)]
    if shape == "bowl":
        return _open_cylinder(0.0, min(sx, sy) / 2, sz)
    if shape == "mug":
        rb = sy / 2
        bx = -hx + rb
        handle = _box(bx + rb - 0.003, hx, -0.006, 0.006, 0.25 * sz, 0.8 * sz)
        return [*_open_cylinder(bx, rb, sz), handle]
    if shape == "cabinet":
        t = CABINET_WALL
        return [
            _box(-hx, hx, -hy, hy, 0.0, t),
            _box(-hx, hx, -hy, hy, sz - t, sz),
            _box(-hx, -hx + t, -hy, hy, t, sz - t),
            _box(-hx + t, hx, hy - t, hy, t, sz - t),
            _box(-hx + t, hx, -hy, -hy + t, t, sz - t),
            _box(-hx + t, hx, -hy + t, hy - t, sz / 2 - t / 2, sz / 2 + t / 2),
        ]
    if shape == "sink":
        floor = max(sz - SINK_DEPTH, 0.0)
        return [_box(-hx, hx, -hy, hy, 0.0, floor), *_walls(sx, sy, CABINET_WALL, floor, sz)]
    if shape == "table":
        top = min(TABLE_TOP, sz)
        parts = [_box(-hx, hx, -hy, hy, sz - top, sz)]
        leg, inset = TABLE_LEG, TABLE_INSET
        for ex in (-1, 1):
            for ey in (-1, 1):
                cx, cy = ex * (hx - inset - leg / 2), ey * (hy - inset - leg / 2)
                parts.append(_box(cx - leg / 2, cx + leg / 2, cy - leg / 2, cy + leg / 2, 0.0, sz - top))
        return parts
    if shape == "sofa":
        seat = min(SOFA_SEAT, sz)
        parts = [_box(-hx, hx, -hy, hy, 0.0, seat)]
        if sz > seat:
            parts.append(_box(-hx, hx, -hy, -hy + min(SOFA_BACK, sy), seat, sz))
        return parts
    if shape == "shelf":
        t = min(SHELF_WALL, sz / 2)
        parts = [_box(-hx, hx, -hy, -hy + t, 0.0, sz), _box(-hx, -hx + t, -hy + t, hy, 0.0, sz),
                 _box(hx - t, hx, -hy + t, hy, 0.0, sz)]
        return parts + [_box(-hx + t, hx - t, -hy + t, hy, z - t, z) for z in shelf_board_tops(sz)]
    raise ValueError(f"unknown shape '{shape}'")


def shelf_boards(sz: float) -> int:
    """How many boards a shelf of height ``sz`` has: bottom and top, and one more per
    ``SHELF_PITCH`` of height between them (at least 1; 2 once the shelf is 4 board
    thicknesses high)."""
    if sz < 4 * SHELF_WALL:
        return 1
    return max(2, round((sz - SHELF_WALL) / (SHELF_PITCH + SHELF_WALL)) + 1)


def shelf_board_tops(sz: float) -> list[float]:
    """Heights (object frame) of the top faces of a shelf's boards, lowest first; the last
    is ``sz`` (the shelf's top), the rest evenly spaced down to the bottom board's top."""
    n = shelf_boards(sz)
    t = min(SHELF_WALL, sz / 2)
    if n == 1:
        return [sz]
    return [t + k * (sz - t) / (n - 1) for k in range(n)]


@dataclass(frozen=True)
class SupportSurface:
    """One surface an upright object of a shape carries things on (CONTRACT section 2,
    rule 2), in the object frame: height ``z`` over the rectangle ``centre +- half``, less
    the rectangle ``hole`` (centre +- hole half sizes) when given (a tray's rim tops are its
    top face less its inner floor). ``walled``: walls stand round it (a tray's inner floor),
    so only what lies within it rests on it."""

    z: float
    centre: tuple[float, float]
    half: tuple[float, float]
    hole: tuple[float, float] | None = None
    walled: bool = False


def support_surfaces(shape: str, size: Vec3) -> list[SupportSurface]:
    """The support model of a shape: every surface rule 2 of the scene graph tests.

    The one place that says where a class supports what rests on it; the scene graph of
    a file, of the settled simulation and of perceived estimates all read it. A tray: its
    inner floor (z = 0.008, inside the rims) and its rim tops (z = sz, the ring of the top
    face outside the inner floor), whatever the rim height. Every other shape: the top of
    its box over the whole footprint (a plate's top; containers' floors are rule 1's). A
    shelf: its top over the whole footprint and each lower board's top between the side
    panels, in front of the back panel (:func:`shelf_board_tops`).
    """
    sx, sy, sz = (float(v) for v in size)
    hx, hy = sx / 2, sy / 2
    if shape == "shelf":
        t = min(SHELF_WALL, sz / 2)
        tops = shelf_board_tops(sz)
        # the lower boards, between the side panels and in front of the back panel
        boards = [SupportSurface(z, (0.0, t / 2), (max(hx - t, 0.0), max(hy - t / 2, 0.0))) for z in tops[:-1]]
        return [SupportSurface(sz, (0.0, 0.0), (hx, hy)), *reversed(boards)]
    if shape == "tray":
        inner = (max(hx - TRAY_RIM, 0.0), max(hy - TRAY_RIM, 0.0))
        floor = min(TRAY_BASE, sz)
        if sz - floor <= 1e-6:
            return [SupportSurface(sz, (0.0, 0.0), (hx, hy))]
        return [SupportSurface(floor, (0.0, 0.0), inner, walled=True), SupportSurface(sz, (0.0, 0.0), (hx, hy), inner)]
    return [SupportSurface(sz, (0.0, 0.0), (hx, hy))]


def support_area(shape: str, size: Vec3, relation: str) -> SupportArea:
    """Where ``relation`` ("on" or "in") puts an object on/in a supporter of ``shape``.

    ``on``: the top of the bounding box over the whole footprint, except a tray (its inner
    floor). ``in``: the container's inner floor (open_box, bowl, mug, cabinet, sink).
    """
    sx, sy, sz = (float(v) for v in size)
    hx, hy = sx / 2, sy / 2
    if relation == "on":
        if shape == "tray":
            return SupportArea(min(TRAY_BASE, sz), (0.0, 0.0), (hx - TRAY_RIM, hy - TRAY_RIM))
        return SupportArea(sz, (0.0, 0.0), (hx, hy))
    if shape == "open_box":
        return SupportArea(BOX_WALL, (0.0, 0.0), (hx - BOX_WALL, hy - BOX_WALL))
    if shape in ("bowl", "mug"):
        r = min(sx, sy) / 2 if shape == "bowl" else sy / 2
        cx = 0.0 if shape == "bowl" else -hx + r
        inner = r * math.cos(math.pi / BOWL_STAVES) - BOWL_WALL
        return SupportArea(BOWL_WALL, (cx, 0.0), (inner, inner), inner)
    if shape == "cabinet":
        t = CABINET_WALL
        return SupportArea(t, (t / 2, 0.0), (hx - t / 2, hy - t))
    if shape == "sink":
        t = CABINET_WALL
        return SupportArea(max(sz - SINK_DEPTH, 0.0), (0.0, 0.0), (hx - t, hy - t))
    return SupportArea(sz, (0.0, 0.0), (hx, hy))
