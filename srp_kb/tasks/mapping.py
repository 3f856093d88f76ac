"""``srp map``: the Fetch drives through the rooms, CT-Map maps what it sees, the KB remembers.

One run is ``visits`` visits of the world. Before every visit after the first, the objects
with hidden ``placements`` move (``resolve_placements`` with the seeded generator) and the
world is rebuilt. Nothing here reads the world's object poses or ids: the robot knows its
metric map (the occupancy grid's obstacle outlines, as a SLAM map would give them; seed 4.3
assumes localisation) and the room outlines, and nothing else.

Route. In each room the robot visits every obstacle outline of the metric map (unlabelled
footprints: it does not know what they are), from ``view_sides`` viewpoints in front of it
(``navigate_to``), sweeps the head along it at ``look_height`` (``look_at``) and streams
frames (320 x 240) (the torso per viewpoint: ``view_torso``, raised by default) from the camera (``sensor``: ``kinect`` by default, ``ideal``) and the
detector into one CT-Map filter that lives across all visits (its time runs on, so
``p_stay`` of eq. 4.3 decays between visits; ``end_visit`` updates phi_ins).

Identities come from the filter: a track keeps its id for as long as it lives, across
visits; ids are the class in lower case, ``_2``, ``_3``, ... for further instances. Objects
mapped by earlier runs (source "ctmap" in the KB, inside this building's rooms) start the
filter as prior tracks under their ids (the instance-level map across runs). Published are
the tracks detected at least ``min_hits`` times with an existence of ``min_existence``;
of two same-class tracks overlapping, the better supported one.

Times. Inside the filter a visit starts ``visit_interval_s`` (default 3600 s = 1 hour)
after the previous one, plus the robot's simulated clock within the visit. In the KB the
last visit is stamped "now" (UTC) and earlier visits whole intervals before it, so GOP's
short-term factor exp(-dt / mu) (mu = 12 minutes, seed 5.6.3.3) sees the last visit as
fresh and older ones as decayed.

What goes into the KB after each visit, in one transaction: the semantic map as
``ObjectRecord`` (source "ctmap": MAP class, class belief, pose, room) and one
``RelationObservation`` per relation the map shows (:func:`map_relations`, tolerant of
the estimates' noise): In(a, c) + Contain for a inside a container, On(a, b) + Support for a
standing on b (and On(a, b) for a in a container standing on b, as 5.6.3.3 reads it),
Proximity both ways for neighbours on the same support.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import torch
from shapely.geometry import Point, Polygon

from models.ctmap import ClassTable, CTMap, CTMapConfig, MapObject, camera_view, detections_tensors
from models.ctmap_context import kb_co_occurrences, learnt_affinity
from srp_kb.errors import InputError
from srp_kb.kb.records import ObjectRecord
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.loader import load_scene, resolve_placements
from srp_kb.scene.model import Scene
from srp_kb.sim.camera import Camera, check_sensor
from srp_kb.sim.detector import Detector, DetectorConfig
from srp_kb.sim.navigation import look_at, navigate_to
from srp_kb.sim.occupancy import OccupancyGrid
from srp_kb.sim.world import World
from srp_kb.tasks.map_publish import inner_floors, map_relations, publish, rests_in, seen_there
from srp_kb.tasks.search_env import SEARCH_TORSO

__all__ = ["MapResult", "MappingConfig", "Names", "inner_floors", "map_relations", "map_world", "publish", "rests_in",
           "route", "seen_there"]

Progress = Callable[[str, int, int], None]
#: called with (frame, world) for every captured frame: for scoring (benchmarks, tests) only
FrameHook = Callable[[object, object], None]


@dataclass(frozen=True)
class MappingConfig:
    """Route, stream, sensor and publication settings of ``srp map``."""

    width: int = 320
    height: int = 240
    frames_per_look: int = 7
    view_sides: tuple[float, ...] = (-0.5, 0.5)   # viewpoints per obstacle, radians off the room side
    standoff: float = 0.75             # metres in front of an obstacle's footprint
    look_height: float = 0.75          # the head sweeps at this height (furniture tops)
    #: torso lift per viewpoint of ``view_sides`` (m; cycled; empty: as the robot stands, 0.0). Default: raised to the
    #: search's posture (``SEARCH_TORSO``, head camera at 1.43 m instead of 1.10) at every viewpoint: it looks into an
    #: open box on a 0.9 m counter (a coke in it: 14-21 % visible, P_TP <= 0.11 at 1.10 m; 35-56 %, P_TP 0.3-0.7 at
    #: 1.43 m) and sees less of a cabinet's inside under its top slab, which the existence's occlusion-aware in-view
    #: count (models.ctmap_existence.in_view_weight) does not count as misses (docs/benchmarks.md, Round 10 (14))
    view_torso: tuple[float, ...] = (SEARCH_TORSO,)
    torso_speed: float = 0.1           # m/s (reference/fetch_kinematics.md)
    visit_interval_s: float = 3600.0
    max_frames_per_visit: int = 120
    sensor: str = "kinect"             # "kinect" or "ideal" (camera and detector)
    min_hits: int = 3                  # detections before a track is published
    min_existence: float = 0.3         # detected / in-view frames (smoothed) of a published track
    min_hits_inside: int = 2           # ... of a track inside a published container (seen over its walls)
    rim_tol: float = 0.03              # ... whose top reaches within this of the container's rim (m)
    seen_tol: float = 0.15             # an estimate is published within this (+ a quarter of its size) of where it was seen
    on_tol: float = 0.06               # |bottom - top| of On, metres (the estimates' noise)
    in_margin: float = 0.03            # footprint margin of In, metres
    near_gap: float = 0.25             # footprint gap of Proximity, metres
    #: the free disc about each place the robot's base stood this visit (m; the Fetch base's radius, 0.28, less a
    #: margin): no track standing on the floor (bottom below ``stand_height``) whose footprint reaches into it is
    #: published (map_publish.publish); 0: off
    stand_radius: float = 0.2
    stand_height: float = 0.3
    ctmap: CTMapConfig = field(default_factory=CTMapConfig)


@dataclass
class MapResult:
    """The map after the last visit, what was recorded, and the filter's speed."""

    objects: list[ObjectRecord]
    relations_recorded: int
    frames: int
    fps: float
    visits: int
    estimates: list[MapObject] = field(default_factory=list)

    def to_json(self) -> dict:
        return {
            "objects": [{"id": o.id, "class": o.cls, "class_belief": o.class_belief, "pose": list(o.pose)} for o in self.objects],
            "relations_recorded": self.relations_recorded,
            "frames": self.frames,
            "fps": round(self.fps, 2),
        }


@dataclass(frozen=True)
class Outline:
    """An obstacle of the metric map: centre, half diagonal, long-axis yaw, long side (m)."""

    x: float
    y: float
    half: float
    yaw: float
    length: float


def _no_progress(stage: str, done: int, total: int) -> None:
    return None


def _rooms_of(scene: Scene) -> list[tuple[str, Polygon]]:
    if scene.rooms:
        return [(r.id, Polygon(r.polygon)) for r in scene.rooms]
    xs = [o.pose[0] for o in scene.objects]
    ys = [o.pose[1] for o in scene.objects]
    return [("scene", Polygon([(min(xs) - 3, min(ys) - 3), (max(xs) + 3, min(ys) - 3), (max(xs) + 3, max(ys) + 3), (min(xs) - 3, max(ys) + 3)]))]


def route(scene: Scene, grid: OccupancyGrid) -> list[tuple[str, Outline]]:
    """(room id, obstacle outline) in visiting order: rooms in file order, outlines by
    position. The outlines are the metric map's obstacles that are not walls."""
    outlines = []
    for poly in grid.obstacles[len(scene.walls):]:
        rect = poly.minimum_rotated_rectangle
        xs, ys = rect.exterior.coords.xy
        e0 = math.hypot(xs[1] - xs[0], ys[1] - ys[0])
        e1 = math.hypot(xs[2] - xs[1], ys[2] - ys[1])
        k = 0 if e0 >= e1 else 1
        yaw = math.atan2(ys[k + 1] - ys[k], xs[k + 1] - xs[k])
        c = poly.centroid
        outlines.append(Outline(c.x, c.y, 0.5 * math.hypot(e0, e1), yaw, max(e0, e1)))
    out = []
    for rid, room in _rooms_of(scene):
        inside = [o for o in outlines if room.contains(Point(o.x, o.y))]
        out += [(rid, o) for o in sorted(inside, key=lambda o: (round(o.x, 3), round(o.y, 3)))]
    return out


def _viewpoint(grid: OccupancyGrid, centre: tuple[float, float], reach: float, toward: tuple[float, float]) -> tuple[float, float, float] | None:
    """A free base pose ``reach`` from ``centre``, as close as possible to the ``toward`` side."""
    base = math.atan2(toward[1] - centre[1], toward[0] - centre[0])
    for k in range(16):
        a = base + (k + 1) // 2 * (math.pi / 8) * (1 if k % 2 else -1)
        x, y = centre[0] + reach * math.cos(a), centre[1] + reach * math.sin(a)
        if grid.free(x, y):
            return (x, y, math.atan2(centre[1] - y, centre[0] - x))
    return None


def _observe(world: World, grid: OccupancyGrid, camera: Camera, detector: Detector, ctmap: CTMap,
             classes: ClassTable, outline: Outline, room_centre: tuple[float, float], cfg: MappingConfig,
             t_offset: float, budget: int, on_frame: FrameHook | None = None,
             stands: list[tuple[float, float]] | None = None) -> tuple[int, float]:
    """Drive to an obstacle, sweep the head along it, feed frames to CT-Map. (frames, seconds in
    filter). ``stands`` collects where the base stood (its own odometry, as the camera's pose)."""
    cx, cy = outline.x, outline.y
    base = math.atan2(room_centre[1] - cy, room_centre[0] - cx)
    frames, spent = 0, 0.0
    for k_side, side in enumerate(cfg.view_sides):
        toward = (cx + math.cos(base + side), cy + math.sin(base + side))
        vp = _viewpoint(grid, (cx, cy), outline.half + cfg.standoff, toward)
        if vp is None or not navigate_to(world, vp, grid).ok:
            continue
        if stands is not None:
            stands.append(world.robot.base_pose()[:2])
        if cfg.view_torso:
            _set_lift(world, cfg.view_torso[k_side % len(cfg.view_torso)], cfg.torso_speed)
        n = min(cfg.frames_per_look, budget - frames)
        for k in range(n):
            s = (k / max(n - 1, 1) - 0.5) * 0.6 * outline.length
            target = (cx + s * math.cos(outline.yaw), cy + s * math.sin(outline.yaw), cfg.look_height)
            if not look_at(world, target).ok:
                continue
            frame = camera.capture()
            if on_frame is not None:
                on_frame(frame, world)
            dets = detector.detect(frame, world)
            view = camera_view(frame)
            view = dataclasses.replace(view, time=view.time + t_offset)
            boxes, scores = detections_tensors(dets, len(classes.names))
            t0 = time.perf_counter()
            ctmap.step(view, boxes, scores)
            spent += time.perf_counter() - t0
            frames += 1
    return frames, spent


def _set_lift(world: World, lift: float, speed: float) -> None:
    """Raise or lower the torso to ``lift`` (m), advancing the clock by the motion."""
    now = float(world.robot.joint_positions(["torso_lift_joint"])[0])
    world.robot.reset_joints({"torso_lift_joint": lift})
    world.clock.advance(abs(lift - now) / speed, "torso")


class Names:
    """Ids of tracks: the class in lower case, then ``_2``, ``_3``, ...; kept for a track's life."""

    def __init__(self) -> None:
        self.of_track: dict[str, str] = {}

    def name(self, track: str, cls: str) -> str:
        if track not in self.of_track:
            used = set(self.of_track.values())
            base, k = cls.lower(), 1
            cand = base
            while cand in used:
                k += 1
                cand = f"{base}_{k}"
            self.of_track[track] = cand
        return self.of_track[track]


def _prior_tracks(kb: object, ctmap: CTMap, classes: ClassTable, rooms: dict[str, Polygon], names: Names) -> None:
    """Objects earlier runs mapped in these rooms start the filter under their ids."""
    try:
        stored = [r for r in kb.objects() if r.source == "ctmap"]  # type: ignore[attr-defined]
    except Exception:  # an empty or foreign KB has no map to start from
        return
    for r in sorted(stored, key=lambda r: r.id):
        if r.cls not in classes.names or not any(p.contains(Point(r.pose[0], r.pose[1])) for p in rooms.values()):
            continue
        track = ctmap.add_object(classes.index(r.cls), torch.tensor(r.pose, dtype=torch.float32), 0.0, spread=0.02)
        names.of_track[track] = r.id


def map_world(kb: object, scene: Scene | str | Path, visits: int = 1, seed: int = 0,
              progress: Progress | None = None, config: MappingConfig | None = None,
              on_frame: FrameHook | None = None, rooms: Sequence[str] | None = None) -> MapResult:
    """Map a building world over ``visits`` visits with CT-Map; store map and memories in ``kb``.

    ``on_frame(frame, world)`` sees every frame (a scorer's hook; the mapping never reads
    what it computes). ``rooms`` restricts the route to those room ids (``explore``)."""
    if visits < 1:
        raise InputError(f"--visits must be at least 1, got {visits}")
    cfg = config or MappingConfig()
    try:
        check_sensor(cfg.sensor)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    progress = progress or _no_progress
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    catalog = get_catalog()
    classes = ClassTable.from_catalog(catalog)
    # phi_cat from the co-occurrences of the KB's past visits, the ontology's as the prior
    classes = dataclasses.replace(classes, affinity=learnt_affinity(classes.names, classes.affinity, kb_co_occurrences(kb)))
    ctmap = CTMap(classes, cfg.ctmap, seed=seed)
    if scene.rooms:
        ctmap.set_rooms([list(map(tuple, r.polygon)) for r in scene.rooms])
    rng = np.random.default_rng(seed)
    now = datetime.now(UTC).replace(microsecond=0)
    if rooms is not None:
        unknown = sorted(set(rooms) - {r for r, _ in _rooms_of(scene)})
        if unknown:
            raise InputError(f"scene '{scene.name}' has no room {', '.join(unknown)}")
    outlines = dict(_rooms_of(scene))
    names = Names()
    _prior_tracks(kb, ctmap, classes, outlines, names)
    containers = {c for c in classes.names if catalog.get(c).role == "container"}
    floors = inner_floors(containers)
    total_frames, total_spent, recorded = 0, 0.0, 0
    records: list[ObjectRecord] = []
    for v in range(visits):
        scene_v = scene if v == 0 else resolve_placements(scene, rng)
        offset = v * cfg.visit_interval_s
        frames_v = 0
        stands: list[tuple[float, float]] = []
        with World.from_scene(scene_v, seed=seed + v) as world:
            grid = OccupancyGrid.from_world(world)
            plan = [(rid, o) for rid, o in route(scene_v, grid) if rooms is None or rid in rooms]
            if not plan:
                raise InputError(f"scene '{scene.name}' has no furniture (tables, counters, ...) to map around")
            camera = Camera(world, cfg.width, cfg.height, sensor=cfg.sensor, seed=seed * 1000 + v)
            detector = Detector(DetectorConfig(sensor=cfg.sensor), catalog=catalog, seed=seed * 1000 + v)
            for k, (rid, outline) in enumerate(plan):
                progress(f"visit {v + 1}/{visits}: {rid} {k + 1}", k, len(plan))
                budget = cfg.max_frames_per_visit - frames_v
                if budget <= 0:
                    break
                c = outlines[rid].centroid
                n, spent = _observe(world, grid, camera, detector, ctmap, classes, outline, (c.x, c.y), cfg, offset, budget,
                                    on_frame, stands)
                frames_v += n
                total_spent += spent
        total_frames += frames_v
        ctmap.end_visit()
        estimates = ctmap.estimates()
        hits = [float(h) for h in ctmap.hits]
        when = now - timedelta(seconds=(visits - 1 - v) * cfg.visit_interval_s)
        records = []
        for i in publish(estimates, hits, cfg, frozenset(containers), floors, stands):
            e = estimates[i]
            room = next((r for r, poly in outlines.items() if poly.contains(Point(e.pose[0], e.pose[1]))), None) if scene.rooms else None
            if scene.rooms and room is None:
                continue  # outside every room: the KB keeps the track's last in-building pose
            oid = names.name(e.track, e.cls)
            records.append(ObjectRecord(oid, e.cls, e.pose, e.size, dict(e.class_belief), room, "ctmap", e.existence))
        obs = map_relations(records, containers, cfg, when, f"{scene.name}_{now:%Y%m%dT%H%M%S}_v{v}", floors)
        with kb.transaction() as txn:  # type: ignore[attr-defined]
            kb.put_objects(records, txn=txn)  # type: ignore[attr-defined]
            recorded += kb.add_observations(obs, txn=txn)  # type: ignore[attr-defined]
        progress(f"visit {v + 1}/{visits} stored", len(plan), len(plan))
    fps = total_frames / total_spent if total_spent > 0 else 0.0
    return MapResult(records, recorded, total_frames, fps, visits, ctmap.estimates())
