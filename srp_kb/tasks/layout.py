"""The demonstrated layout as the first place to try (seed 3.4.2: the scene graph of the
demonstrated goal holds the objects' poses as well as their relations; 3.5.3: place poses
are sampled in the free space so that the goal relations hold).

The planner works on relations only, and a place samples its pose without knowing where the
objects still to come will need room: on a crowded tray the first objects placed can leave
no spot for the last (a plate at the tray's centre, a lying shampoo with no 19 x 8 cm left
beside the knife). The demonstration itself is one arrangement in which every goal relation
holds at once. :func:`place_hints` maps where the taught task had the placed object -- its
footprint in the frame of its goal supporter, and in the frame of the anchor of a near
place -- onto where that reference object is seen now (a rigid motion in the plane: the
change of the reference's position and yaw). The place sampler
(:func:`srp_kb.sim.place_poses.sample_place_poses`) tries poses covering these footprints
first; every pose still has to pass the sampler's own tests (free, inside the support, the
relation holding), so a hint that does not fit the world as it is now is simply not used.

The demonstration's footprint is not always what the robot can put down: an object that
stood upright in the demonstration and lies in the start is carried lying (the top-down
grasp keeps its orientation), so its footprint is several times larger and the demonstrated
layout of that surface no longer fits (gen_25: a shampoo 8 x 4.5 cm upright, 19 x 8 cm
lying, on a tray with a plate and a knife). :func:`plan_layout` therefore lays out, at each
place, every object whose goal puts it on that surface and that is not there yet, with the
footprint each has now (quarter turns of it), inside the surface, clear of what rests
there and of each other, with the goal's near gaps between them: greedily, each as close
to its demonstrated spot as fits, then with random restarts. The held object's slot in a
full layout is the first hint, the raw demonstrated footprints follow.

Only what the robot perceived is read: the taught task's object poses (the teach
perception), the poses and the scene graph of the present perception, and the catalog's
support areas.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.affinity import rotate, translate
from shapely.geometry import Point, Polygon, box

from srp_kb.scene.geometry import footprint

if TYPE_CHECKING:
    from srp_kb.kb import TaskRecord
    from srp_kb.planning import Action
    from srp_kb.scene.catalog import Catalog
    from srp_kb.scene.graph import ObjectState


@dataclass(frozen=True)
class LayoutConfig:
    """Layout sampling: candidates per object (uniform over the surface, and around the
    demonstrated spot within ``jitter`` m), restarts, and the geometry kept (m): gap between
    footprints, margin inside the surface's edge, and the near gaps aimed at (inside the
    0.10 m of CONTRACT 2 and the place sampler's 0.015-0.085)."""

    draws: int = 400
    demo_draws: int = 80
    jitter: float = 0.05
    restarts: int = 48
    clearance: float = 0.025
    margin: float = 0.012
    near_gap: tuple[float, float] = (0.02, 0.075)


def moved_footprint(fp: Polygon, ref_then: Sequence[float], ref_now: Sequence[float]) -> Polygon:
    """``fp`` carried along by the rigid planar motion that takes the pose ``ref_then``
    (x, y, ..., yaw at index 5) to ``ref_now``: turned by the yaw change about the old
    reference position, then shifted by the position change."""
    turn = math.remainder(float(ref_now[5]) - float(ref_then[5]), 2 * math.pi)
    out = rotate(fp, turn, origin=(float(ref_then[0]), float(ref_then[1])), use_radians=True)
    return translate(out, float(ref_now[0]) - float(ref_then[0]), float(ref_now[1]) - float(ref_then[1]))


def place_hints(record: TaskRecord, matching: Mapping[str, str], seen: Sequence[ObjectState],
                step: Action) -> list[Polygon]:
    """Footprints (world frame, now) where the demonstration had the object of the place
    ``step`` (start ids): relative to its goal supporter when the step places it there, and
    relative to the anchor of a ``place_near`` (in that order: the sampler prefers the first
    it can use); [] when the object or the reference is not
    in the taught task or not seen now."""
    if step.name not in ("place_on", "place_in", "place_near"):
        return []
    obj, target = step.args[0], step.args[1]
    goal_id = {s: g for g, s in matching.items()}
    demo = {o.id: o for o in record.objects}
    now = {o.id: o for o in seen}
    g_obj, g_target = goal_id.get(obj), goal_id.get(target)
    if g_obj not in demo or g_target is None:
        return []
    support = next((b for r, a, b in record.goal if a == g_obj and r in ("on", "in")), None)
    if step.name == "place_near":   # the supporter's frame first: the whole layout moves with it
        refs = [*([support] if support is not None else []), g_target]
    else:
        refs = [g_target] if support == g_target else []
    fp = footprint(demo[g_obj].pose, demo[g_obj].size)
    out = []
    for ref in dict.fromkeys(refs):
        s = matching.get(ref)
        if ref in demo and s in now:
            out.append(moved_footprint(fp, demo[ref].pose, now[s].pose))
    return out


def area_polygon(catalog: Catalog, cls: str, pose: Sequence[float], size: Sequence[float],
                 relation: str) -> Polygon:
    """The support area of an instance of ``cls`` at ``pose`` (the catalog's surface: a
    tray's inner floor, a bowl's disc) as a world polygon."""
    area = catalog.support_area(cls, tuple(size), relation)
    if area.radius is not None:
        local: Polygon = Point(area.centre).buffer(area.radius, quad_segs=16)
    else:
        (cx, cy), (hx, hy) = area.centre, area.half
        local = box(cx - hx, cy - hy, cx + hx, cy + hy)
    return translate(rotate(local, float(pose[5]), origin=(0, 0), use_radians=True), float(pose[0]), float(pose[1]))


def _outline(fp: Polygon) -> np.ndarray:
    xy = np.asarray(fp.exterior.coords)[:-1]
    return xy - np.asarray([fp.centroid.x, fp.centroid.y])


def _candidates(shape: np.ndarray, lo: np.ndarray, hi: np.ndarray, demo: np.ndarray | None,
                cfg: LayoutConfig, rng: np.random.Generator,
                around: tuple[float, float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Candidate footprints [N] of the outline ``shape`` [K, 2] (quarter turns of it) with
    centres uniform in the box [lo, hi] and, first, around ``demo``; with ``around`` (the
    bounds (minx, miny, maxx, maxy) of where a near partner lies, grown by the near gap and
    the outline's radius) half of them drawn there, clipped to the box: a place near an
    object already laid is a small part of the surface; and the centres [N, 2]."""
    centres = lo + rng.uniform(size=(cfg.draws, 2)) * (hi - lo)
    if around is not None:
        a_lo = np.maximum(lo, np.array(around[:2]))
        a_hi = np.minimum(hi, np.array(around[2:]))
        if np.all(a_hi > a_lo):
            half = cfg.draws // 2
            centres[:half] = a_lo + rng.uniform(size=(half, 2)) * (a_hi - a_lo)
    turns = rng.integers(4, size=len(centres)) * (np.pi / 2)
    if demo is not None:   # the demonstrated spot itself at each quarter turn first, then around it
        near = demo + rng.uniform(-cfg.jitter, cfg.jitter, size=(cfg.demo_draws, 2))
        centres = np.concatenate([np.repeat(demo[None, :], 4, axis=0), near, centres])
        turns = np.concatenate([np.arange(4) * (np.pi / 2), rng.integers(4, size=len(near)) * (np.pi / 2), turns])
    c, s = np.cos(turns)[:, None], np.sin(turns)[:, None]                    # [N, 1]
    ring = np.concatenate([shape, shape[:1]])                                 # [K + 1, 2]
    px = centres[:, :1] + c * ring[None, :, 0] - s * ring[None, :, 1]       # [N, K + 1]
    py = centres[:, 1:] + s * ring[None, :, 0] + c * ring[None, :, 1]
    return shapely.polygons(np.stack([px, py], axis=-1)), centres


def plan_layout(record: TaskRecord, matching: Mapping[str, str], seen: Sequence[ObjectState],
                supporter: Mapping[str, str | None], catalog: Catalog, held: str, surface: str,
                rng: np.random.Generator, cfg: LayoutConfig | None = None,
                moving: Sequence[str] = ()) -> dict[str, Polygon] | None:
    """Footprints (world) for ``held`` and every other object whose goal puts it on/in
    ``surface`` and that does not rest there now (start ids), each with its present
    footprint turned by a quarter turn or none, inside the surface, ``cfg.clearance`` from
    each other and from what rests there, and with each goal near pair among them (or with
    what rests there) at a gap in ``cfg.near_gap``; None when ``held`` is not one of them or
    no full layout was found. Objects of ``moving`` (the rest of the plan picks them) that
    rest there are laid out too, not kept where they are. Restart 0 takes each object's candidate closest to its
    demonstrated spot (largest objects first), later restarts random ones in random orders."""
    cfg = cfg or LayoutConfig()
    now = {o.id: o for o in seen}
    goal_support: dict[str, str] = {}
    nears: list[tuple[str, str]] = []
    for r, a, b in record.goal:
        if a in matching and b in matching:
            if r in ("on", "in"):
                goal_support[matching[a]] = matching[b]
            elif r == "near":
                nears.append((matching[a], matching[b]))
    coming = [o for o, s in goal_support.items() if s == surface and o in now
              and (o == held or supporter.get(o) != surface or o in moving)]
    if held not in coming or surface not in now:
        return None
    ref = now[surface]
    relation = "in" if catalog.is_container(ref.cls) else "on"
    inner = area_polygon(catalog, ref.cls, ref.pose, ref.size, relation).buffer(-cfg.margin)
    if inner.is_empty:
        return None
    # what rests there and stays (objects the goal puts elsewhere leave: the plan clears a
    # surface before filling it, srp_kb.tasks.replan.clear_before_fill)
    resting = {o: footprint(now[o].pose, now[o].size) for o in now
               if supporter.get(o) == surface and o not in coming and o != surface
               and goal_support.get(o, surface) == surface}
    shapes = {o: _outline(footprint(now[o].pose, now[o].size)) for o in coming}
    shown = _demo_footprints(record, matching, now, surface, coming)
    demo = {o: np.array([fp.centroid.x, fp.centroid.y]) for o, fp in shown.items()}
    partners = {o: [b if a == o else a for a, b in nears if o in (a, b)] for o in coming}
    minx, miny, maxx, maxy = inner.bounds
    boundary = inner.exterior
    order = sorted(coming, key=lambda o: -float(np.ptp(shapes[o][:, 0]) * np.ptp(shapes[o][:, 1])))
    for attempt in range(cfg.restarts):
        if attempt:
            order = [order[i] for i in rng.permutation(len(order))]
        laid: dict[str, Polygon] = {}
        for o in order:
            r = float(np.abs(shapes[o]).max())
            lo, hi = np.array([minx + r, miny + r]), np.array([maxx - r, maxy - r])
            if np.any(hi <= lo):
                return None
            placed = [q for q in (laid.get(p, resting.get(p)) for p in partners[o]) if q is not None]
            grow = cfg.near_gap[1] + float(np.abs(shapes[o]).max())
            around = None
            if placed:   # where it can be near all of them: the grown bounds' intersection
                b = np.array([q.bounds for q in placed]) + np.array([-grow, -grow, grow, grow])   # [P, 4]
                around = (*b[:, :2].max(axis=0), *b[:, 2:].min(axis=0))
            polys, centres = _candidates(shapes[o], lo, hi, demo.get(o) if attempt == 0 else None, cfg, rng, around)
            ok = shapely.within(polys, inner)
            for q in [*resting.values(), *laid.values()]:
                ok &= shapely.distance(polys, q) >= cfg.clearance
            for p in partners[o]:
                q = laid.get(p, resting.get(p))
                if q is not None:
                    d = shapely.distance(polys, q)
                    ok &= (d >= cfg.near_gap[0]) & (d <= cfg.near_gap[1])
            idx = np.flatnonzero(ok)
            if not len(idx):
                break
            if attempt == 0 and o in demo:   # closest to the demonstrated spot, then turned like it
                overlap = shapely.area(shapely.intersection(polys[idx], shown[o])) / max(shown[o].area, 1e-12)
                pick = idx[np.argmin(np.hypot(*(centres[idx] - demo[o]).T) - 0.01 * overlap)]
            elif attempt % 2:   # packed against the surface's edge and what is there: the most room left
                packed = np.asarray(shapely.distance(polys[idx], boundary), dtype=float)
                for q in [*resting.values(), *laid.values()]:
                    packed += np.asarray(shapely.distance(polys[idx], q), dtype=float)
                pick = idx[np.argmin(packed + rng.uniform(0.0, cfg.clearance, len(idx)))]
            else:
                pick = idx[rng.integers(len(idx))]
            laid[o] = polys[pick]
        else:
            return laid
    return None


def _demo_footprints(record: TaskRecord, matching: Mapping[str, str], now: Mapping[str, ObjectState],
                     surface: str, coming: Sequence[str]) -> dict[str, Polygon]:
    """Where the demonstration had each coming object on ``surface``: its footprint moved
    to the surface as seen now (world)."""
    demo = {o.id: o for o in record.objects}
    goal_id = {s: g for g, s in matching.items()}
    g_surface = goal_id.get(surface)
    out = {}
    for o in coming:
        g = goal_id.get(o)
        if g in demo and g_surface in demo:
            out[o] = moved_footprint(footprint(demo[g].pose, demo[g].size), demo[g_surface].pose, now[surface].pose)
    return out


def layout_hints(record: TaskRecord, matching: Mapping[str, str], seen: Sequence[ObjectState],
                 supporter: Mapping[str, str | None], catalog: Catalog, step: Action, seed: int,
                 moving: Sequence[str] = ()) -> list[Polygon]:
    """The hints of a place ``step``: the held object's slot in a full layout of the surface
    it goes on (:func:`plan_layout`, seeded by ``seed``; ``moving``: what the rest of the
    plan picks), then :func:`place_hints`."""
    hints = place_hints(record, matching, seen, step)
    surface = supporter.get(step.args[1]) if step.name == "place_near" else step.args[1]
    if surface is None:
        return hints
    slots = plan_layout(record, matching, seen, supporter, catalog, step.args[0], surface,
                        np.random.default_rng(seed), moving=moving)
    return ([slots[step.args[0]]] if slots else []) + hints
