"""Place poses that make a relation hold: sampled (seeded by the world's rng) inside the
target's support area for ``on`` / ``in``, or on the target's supporter anywhere in the
ring around the target that the near rule admits (CONTRACT section 2: a footprint gap of at
most 0.10 m, kept inside by a margin); free of other objects' footprints. Poses that also
make the placed object near the other objects it should end near come first."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.affinity import rotate, translate
from shapely.geometry import Point, Polygon, box

from srp_kb.scene.geometry import footprint, z_range
from srp_kb.sim.place_room import outline, room_for

if TYPE_CHECKING:
    from srp_kb.sim.world import World

Pose6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class PlaceConfig:
    """Sampling settings: ``near_gap`` is the wanted footprint gap (m, inside the 0.10 of
    near by a margin for the release's drift); ``near_draws`` candidates are drawn for
    ``near`` (the admissible ring is a small part of the area drawn from)."""

    samples: int = 16
    raw_draws: int = 600
    near_draws: int = 3000
    margin: float = 0.008
    #: in a container the object is dropped from above the rim, so it may nearly fill it
    in_margin: float = 0.001
    #: ``on`` a surface other than a tray: the share of the footprint that must rest on it
    min_overlap: float = 0.6
    near_gap: tuple[float, float] = (0.015, 0.085)
    #: a pose near one of ``prefer_near`` counts when the footprint gap is at most this
    prefer_gap: float = 0.08
    #: kept free around the object for the opening fingers
    clearance: float = 0.02
    #: ... and beside objects taller than the placed one (palm and wrist tube, 0.063 / 0.052)
    #: when the hand's place over the object is not known
    palm_clearance: float = 0.045
    #: the palm box's horizontal half-extents (fetch.urdf gripper_link: 0.126 along the
    #: fingers' closing axis, 0.080 across it) and the room kept around it
    palm_half: tuple[float, float] = (0.063, 0.040)
    palm_margin: float = 0.01
    #: footprint gap kept, where the pose allows, from objects still to be picked (``spare``):
    #: room for the fingers and the palm beside them later
    spare_gap: float = 0.06
    #: a demonstrated footprint (``hints``): candidates drawn at its centre (each yaw) and this
    #: many jittered within ``hint_jitter`` (m) of it; a pose follows the hint when its centre
    #: lies within ``hint_shift`` of the hint's and, moved onto it, its footprint covers the
    #: hint with an intersection over union of at least ``hint_iou`` (:func:`hint_rank`)
    hint_draws: int = 48
    hint_jitter: float = 0.03
    hint_iou: float = 0.5
    hint_shift: float = 0.025
    #: at most this many poses that follow a hint go first (the others keep their rank, so a
    #: hint out of the arm's reach costs a few IK tries, not the place)
    hint_lead: int = 4
    #: a place "aside" (out of the way of ``keep_away``): footprint gap kept from each of
    #: them, beyond the 0.10 m of near (CONTRACT 2) so that it makes no near relation
    keep_gap: float = 0.13
    #: ... and kept this far inside the surface's edge, as near as may be this far from the
    #: base centre (m; the top-down grasp reaches 0.42-0.82 m), to be picked again from there
    aside_margin: float = 0.04
    aside_reach: float = 0.62


def tight(config: PlaceConfig | None = None) -> PlaceConfig:
    """The last-resort settings for a crowded spot: half the clearances, twice the draws."""
    c = config or PlaceConfig()
    return dataclasses.replace(c, clearance=c.clearance / 2, margin=c.margin / 2, palm_margin=c.palm_margin / 2,
                               palm_clearance=c.palm_clearance / 2, near_draws=2 * c.near_draws,
                               raw_draws=2 * c.raw_draws)


@dataclass(frozen=True)
class Hand:
    """Where the hand holds the object, in the object's frame: the gripper's xy offset from
    the footprint centre (m) and the angle of the fingers' closing axis (rad)."""

    dx: float
    dy: float
    closing: float


def _area_polygon(world: World, support_id: str, relation: str) -> tuple[Polygon, float]:
    """Support area of ``support_id`` as a world polygon, and its surface height (world z)."""
    pose = world.pose_of(support_id)
    size = world.sizes[support_id]
    area = world.catalog.support_area(world.classes[support_id], size, relation)
    if area.radius is not None:
        local: Polygon = Point(area.centre).buffer(area.radius, resolution=16)
    else:
        (cx, cy), (hx, hy) = area.centre, area.half
        local = box(cx - hx, cy - hy, cx + hx, cy + hy)
    world_poly = translate(rotate(local, pose[5], origin=(0, 0), use_radians=True), pose[0], pose[1])
    return world_poly, float(pose[2] + area.height)


def _floor_polygon(world: World) -> Polygon:
    rooms = [Polygon(r.polygon) for r in world.scene.rooms or []]
    if rooms:
        out = rooms[0]
        for r in rooms[1:]:
            out = out.union(r)
        return out
    return box(-50, -50, 50, 50)


def _obstacles(world: World, obj_id: str, z0: float, z1: float, skip: set[str],
               clearance: float, palm: float | None) -> tuple[list[Polygon], list[Polygon]]:
    """Footprints of objects reaching into the height band [z0, z1] (the held one excluded),
    grown by ``clearance``; and those of objects taller than the band, which the palm and
    wrist come down beside. With ``palm`` (the hand's place is not known) the taller ones
    are grown by ``palm`` and join the first list; else they are returned second, grown by
    ``clearance`` only, to be tested against the palm's own footprint."""
    low, tall = [], []
    for s in world.object_states():
        if s.id == obj_id or s.id in skip:
            continue
        b, t = z_range(s.pose, s.size)
        if t > z0 + 0.005 and b < z1:
            fp = footprint(s.pose, s.size)
            if t > z1 - 0.01:
                tall.append(fp)
                low.append(fp.buffer(palm if palm is not None else clearance))
            else:
                low.append(fp.buffer(clearance))
    return low, (tall if palm is None else [])


def sample_place_poses(world: World, obj_id: str, relation: str, target_id: str, yaws: list[float],
                       config: PlaceConfig | None = None, hand: Hand | None = None,
                       prefer_near: Sequence[str] = (), shape: np.ndarray | None = None,
                       ignore: Sequence[str] = (), keep_away: Sequence[str] = (),
                       spare: Sequence[str] = (), hints: Sequence[Polygon] = (),
                       ) -> list[Pose6]:
    """Up to ``config.samples`` poses (bottom-face centre, upright, one of ``yaws``) for ``obj_id``
    at which ``relation(obj_id, target_id)`` holds and no other object is in the way.

    Seed 3.5.3: the goal is the relations, not exact poses, so place poses are sampled to
    satisfy them. ``config.raw_draws`` candidates are drawn from ``world.rng`` and tested at
    once (vectorised shapely); the area's centre comes first for ``on`` / ``in``. With
    ``hand`` (how the gripper holds the object) the palm's own footprint at each candidate
    must clear the objects taller than the placed one; without it those are kept
    ``config.palm_clearance`` from the whole object. Poses near more of ``prefer_near``
    (objects on the same supporter: the other near goals of the placed object) come first.
    ``shape`` [K, 2] is the footprint's outline relative to its centre at yaw 0 (an object
    held tilted: its tilted box's outline, turned with the candidate yaw); default the upright box.
    Objects in ``ignore`` are treated as absent (what-if: would a spot be free were they moved
    away?). With ``keep_away`` (a place out of the way) each pose keeps ``config.keep_gap``
    from those objects' footprints and the poses nearest ``config.aside_reach`` from the base come first.
    Poses that keep ``config.spare_gap`` from the objects of ``spare`` (still to be picked:
    a place must not hem them in) come before those that do not, after the near preference.
    ``hints`` (world footprints where the demonstration had the object, best first:
    :func:`srp_kb.tasks.layout.place_hints`) add candidates at and around them; up to
    :attr:`PlaceConfig.hint_lead` poses that follow one (:func:`hint_rank`), the earlier hint
    first, come before the rest, among the poses near the most of ``prefer_near``.
    """
    cfg = config or PlaceConfig()
    rng = world.rng
    size = world.sizes[obj_id]
    hx, hy = size[0] / 2, size[1] / 2
    if shape is None and world.catalog.get(world.classes[obj_id]).shape == "cylinder":
        shape = circle_outline(min(hx, hy))   # a can in a bowl: its round footprint, not its box's
    if shape is not None:
        hx = hy = float(np.abs(shape).max())
    graph = world.scene_graph()
    if relation in ("on", "in"):
        region, z = _area_polygon(world, target_id, relation)
        anchor = None
        skip = {target_id}
    else:
        support = graph.supporter.get(target_id)
        if support is None:
            return []
        if support == "floor":
            region, z = _floor_polygon(world), 0.0
        else:
            rel = "in" if world.catalog.is_container(world.classes[support]) else "on"
            region, z = _area_polygon(world, support, rel)
        anchor = footprint(world.pose_of(target_id), world.sizes[target_id])
        skip = {support} if support != "floor" else set()
    skip_ids = set(ignore)
    # what the target (or the support) itself stands on is no obstacle
    chain = next(iter(skip), None)
    while chain is not None and chain != "floor":
        skip.add(chain)
        chain = graph.supporter.get(chain)
    obstacles, tall = _obstacles(world, obj_id, z, z + size[2], skip | skip_ids, cfg.clearance,
                                 None if hand is not None else cfg.palm_clearance)
    inner = region.buffer(-(cfg.in_margin if relation == "in" else cfg.aside_margin if keep_away else cfg.margin))
    # on a plain surface the object may overhang a little (CONTRACT 2 needs overlap, not
    # containment); in a container or on a tray (rims) it must lie inside
    # (an object set aside lies wholly on it: it is bumped about less there)
    contain = relation != "on" or world.catalog.get(world.classes[target_id]).shape == "tray" or bool(keep_away)
    if inner.is_empty:
        return []
    if anchor is not None:
        minx, miny, maxx, maxy = anchor.buffer(cfg.near_gap[1] + max(hx, hy) * 1.5).bounds
        minx, miny = max(minx, inner.bounds[0]), max(miny, inner.bounds[1])
        maxx, maxy = min(maxx, inner.bounds[2]), min(maxy, inner.bounds[3])
    else:
        minx, miny, maxx, maxy = inner.bounds
    if maxx <= minx or maxy <= miny:
        return []
    draws = cfg.raw_draws if anchor is None else cfg.near_draws
    xs = rng.uniform(minx, maxx, draws)
    ys = rng.uniform(miny, maxy, draws)
    ks = rng.integers(len(yaws), size=draws)
    if anchor is None:  # the centre of the area first: the only pose when it barely fits
        c = inner.centroid
        xs = np.concatenate([[c.x] * len(yaws), xs])
        ys = np.concatenate([[c.y] * len(yaws), ys])
        ks = np.concatenate([np.arange(len(yaws)), ks])
    if hints:
        xs, ys, ks = _hint_draws(hints, len(yaws), cfg, xs, ys, ks)
    fps = _footprints(xs, ys, np.asarray(yaws, dtype=float)[ks], hx, hy, shape)
    if contain:
        ok = shapely.within(fps, inner)
    else:
        ok = shapely.contains_xy(inner, xs, ys)
        ok &= shapely.area(shapely.intersection(fps, region)) >= cfg.min_overlap * shapely.area(fps)
    if anchor is not None:
        gap = shapely.distance(fps, anchor)
        ok &= (gap >= cfg.near_gap[0]) & (gap <= cfg.near_gap[1]) & ~shapely.intersects(fps, anchor)
    for o in obstacles:
        ok &= ~shapely.intersects(fps, o)
    if tall and hand is not None:
        palms = _palm_footprints(xs, ys, np.asarray(yaws, dtype=float)[ks], hand, cfg)
        for o in tall:
            ok &= ~shapely.intersects(palms, o)
    away = [footprint(world.pose_of(o), world.sizes[o]) for o in keep_away if o in world.bodies]
    for q in away:
        ok &= shapely.distance(fps, q) >= cfg.keep_gap
    keep = np.flatnonzero(ok)
    if away and len(keep):   # out of the way, and where the arm reaches best from the base
        bx, by, _ = world.robot.base_pose()
        keep = keep[np.argsort(np.abs(np.hypot(xs[keep] - bx, ys[keep] - by) - cfg.aside_reach), kind="stable")]
    base = target_id if anchor is None else graph.supporter.get(target_id)
    partners = [footprint(world.pose_of(o), world.sizes[o]) for o in prefer_near
                if o in world.bodies and o not in (obj_id, target_id) and graph.supporter.get(o) == base]
    later = [footprint(world.pose_of(o), world.sizes[o]) for o in spare
             if o in world.bodies and o not in (obj_id, target_id)]
    # near partners not on this surface yet come later: a spot with room beside it for them first
    waiting = [outline(footprint(world.pose_of(o), world.sizes[o])) for o in prefer_near
               if o in world.bodies and o not in (obj_id, target_id) and graph.supporter.get(o) != base]
    if (partners or later or waiting or hints) and len(keep):
        near_count = sum((shapely.distance(fps[keep], q) <= cfg.prefer_gap).astype(int) for q in partners)
        hems = sum((shapely.distance(fps[keep], q) < cfg.spare_gap).astype(int) for q in later)
        room = room_for(fps[keep], waiting, inner, obstacles,
                        cfg.near_gap, cfg.clearance, rng)
        zero = np.zeros(len(keep))
        keep = keep[np.lexsort((zero + hems, -room, -(zero + near_count)))]
        if hints:   # the best few that follow a hint first (of the same near count), the rest as ranked
            follows = hint_rank(fps[keep], hints, cfg.hint_iou, cfg.hint_shift)
            near_now = zero + sum((shapely.distance(fps[keep], q) <= cfg.prefer_gap).astype(int) for q in partners)
            cand = np.flatnonzero((follows < len(hints)) & (near_now >= near_now.max()))
            lead = cand[np.argsort(follows[cand], kind="stable")][: cfg.hint_lead]
            keep = np.concatenate([keep[lead], np.delete(keep, lead)])
    keep = keep[: cfg.samples]
    return [(float(xs[i]), float(ys[i]), z, 0.0, 0.0, float(yaws[ks[i]])) for i in keep]


def _hint_draws(hints: Sequence[Polygon], n_yaws: int, cfg: PlaceConfig,
                xs: np.ndarray, ys: np.ndarray, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The candidate arrays with, in front, each hint's centre at every yaw and
    ``cfg.hint_draws`` jittered points around it (random yaws). The jitter comes from a
    generator seeded by the hints themselves, not the world's: with hints or without, the
    rest of the run draws the same numbers (the same seed, the same faults and samples)."""
    cx = np.array([h.centroid.x for h in hints])                     # [H]
    cy = np.array([h.centroid.y for h in hints])
    rng = np.random.default_rng(np.round(np.abs(np.concatenate([cx, cy])) * 1e5).astype(np.int64))
    j = rng.uniform(-cfg.hint_jitter, cfg.hint_jitter, size=(len(hints), cfg.hint_draws, 2))
    hx = np.concatenate([np.repeat(cx, n_yaws), (cx[:, None] + j[..., 0]).ravel()])
    hy = np.concatenate([np.repeat(cy, n_yaws), (cy[:, None] + j[..., 1]).ravel()])
    hk = np.concatenate([np.tile(np.arange(n_yaws), len(hints)), rng.integers(n_yaws, size=j.shape[0] * j.shape[1])])
    return np.concatenate([hx, xs]), np.concatenate([hy, ys]), np.concatenate([hk, ks])


def hint_rank(fps: np.ndarray, hints: Sequence[Polygon], min_iou: float, max_shift: float) -> np.ndarray:
    """For each footprint of ``fps`` [N] (polygons of equal vertex count), the index of the
    first hint it follows -- its centre within ``max_shift`` of the hint's, and turned like
    it: moved onto the hint's centre, an intersection over union of at least ``min_iou``
    (a thin knife a centimetre aside still follows) -- and ``len(hints)`` where it follows
    none: an int array [N]."""
    rank = np.full(len(fps), len(hints), dtype=int)
    if not len(fps) or not hints:
        return rank
    ring = shapely.get_coordinates(shapely.get_exterior_ring(fps)).reshape(len(fps), -1, 2)   # [N, V, 2]
    c = shapely.get_coordinates(shapely.centroid(fps))                                        # [N, 2]
    for i in range(len(hints) - 1, -1, -1):
        hc = np.array([hints[i].centroid.x, hints[i].centroid.y])
        aligned = shapely.polygons(ring - c[:, None, :] + hc)
        inter = shapely.area(shapely.intersection(aligned, hints[i]))
        union = shapely.area(aligned) + hints[i].area - inter
        follows = (inter >= min_iou * np.maximum(union, 1e-12)) & (np.hypot(*(c - hc).T) <= max_shift)
        rank[follows] = i
    return rank


def circle_outline(radius: float, n: int = 16) -> np.ndarray:
    """A circle's outline [n, 2] as a polygon around it (its edges touch the circle)."""
    a = 2 * np.pi * np.arange(n) / n
    r = radius / math.cos(math.pi / n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def _footprints(xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray, hx: float, hy: float,
                shape: np.ndarray | None = None) -> np.ndarray:
    """Upright footprint rectangles (or the outline ``shape`` [K, 2] at yaw 0) of N candidate
    poses as a shapely array [N].

    :param xs, ys, yaws: shape [N] candidate centres and headings.
    """
    assert xs.shape == ys.shape == yaws.shape
    if shape is None:
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])  # [5, 2] closed ring
    else:
        local = np.concatenate([shape, shape[:1]])                                    # [K + 1, 2]
    c, s_ = np.cos(yaws)[:, None], np.sin(yaws)[:, None]  # [N, 1]
    px = xs[:, None] + c * local[None, :, 0] - s_ * local[None, :, 1]  # [N, 5]
    py = ys[:, None] + s_ * local[None, :, 0] + c * local[None, :, 1]
    return shapely.polygons(np.stack([px, py], axis=-1))


def _palm_footprints(xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray, hand: Hand,
                     cfg: PlaceConfig) -> np.ndarray:
    """The palm box's horizontal footprint [N] (grown by ``cfg.palm_margin``) when the object
    is put at the N candidate poses, the hand holding it as ``hand`` says.

    :param xs, ys, yaws: shape [N] candidate object centres and headings.
    """
    c, s_ = np.cos(yaws), np.sin(yaws)
    hx_w = xs + c * hand.dx - s_ * hand.dy  # [N] palm centre in the world
    hy_w = ys + s_ * hand.dx + c * hand.dy
    return _footprints(hx_w, hy_w, yaws + hand.closing,
                       cfg.palm_half[0] + cfg.palm_margin, cfg.palm_half[1] + cfg.palm_margin)


#: small turns (rad) of the placed object about each quarter turn (a tight gap may fit turned)
YAW_JITTER = (0.0, 0.26, -0.26)


def yaw_options(current_yaw: float, jitter: Sequence[float] = YAW_JITTER) -> list[float]:
    """Object yaws a top-down regrasp-free place can reach: the current one and quarter
    turns, each also turned a little by ``jitter``."""
    return [math.remainder(current_yaw + k * math.pi / 2 + j, 2 * math.pi) for j in jitter for k in range(4)]


def freeing(world: World, obj_id: str, relation: str, target_id: str, yaws: list[float],
            candidates: Sequence[str], config: PlaceConfig | None = None, hand: Hand | None = None,
            pairs_of: int = 4) -> tuple[str, ...] | None:
    """The fewest of ``candidates`` (taken in their order) whose moving away frees a place
    ``relation`` ``target_id`` for ``obj_id``: () when a place is free already, one object,
    else a pair of the first ``pairs_of``, else the shortest prefix of ``candidates`` that
    does; None when moving them all does not help (the room is lacking for another reason:
    the support's edge, the rim, the anchor's size).

    Seed 3.5.3 plans over relations, not poses, so the symbolic plan cannot see a crowded
    spot; this what-if test over :func:`sample_place_poses` with the objects treated as
    absent is what lets the executor insert the move aside that clears it. Every what-if
    draws the same candidates (the rng rewound to its state at the call), so removing more
    objects never frees fewer spots."""
    state = world.rng.bit_generator.state

    def free(without: Sequence[str]) -> bool:
        world.rng.bit_generator.state = state
        return bool(sample_place_poses(world, obj_id, relation, target_id, yaws, config, hand, ignore=without))

    if free(()):
        return ()
    for y in candidates:
        if free((y,)):
            return (y,)
    first = list(candidates)[:pairs_of]
    for i, a in enumerate(first):
        for b in first[i + 1:]:
            if free((a, b)):
                return (a, b)
    for k in range(3, len(candidates) + 1):
        if free(tuple(candidates[:k])):
            return tuple(candidates[:k])
    return None
