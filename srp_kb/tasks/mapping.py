"""``srp map``: the Fetch drives through the rooms, CT-Map maps what it sees, the KB remembers.

One run is ``visits`` visits of the world. Before every visit after the first, the objects
with hidden ``placements`` move (``resolve_placements`` with the seeded generator) and the
world is rebuilt. In a visit the robot goes room by room; in each room to a viewpoint in
front of every landmark (``navigate_to``), points the head along the landmark
(``look_at``) and streams frames (320 x 240: at 160 x 120 a bowl two metres away is a dozen pixels) into one CT-Map filter that lives across all
visits (its time runs on, so ``p_stay`` of eq. 4.3 decays between visits).

Times. Inside the filter a visit starts ``visit_interval_s`` (default 3600 s = 1 hour)
after the previous one, plus the robot's simulated clock within the visit. In the KB the
last visit is stamped "now" (UTC) and earlier visits whole intervals before it, so GOP's
short-term factor exp(-dt / mu) (mu = 12 minutes, seed 5.6.3.3) sees the last visit as
fresh and older ones as decayed.

What goes into the KB after each visit, in one transaction: the semantic map as
``ObjectRecord`` (source "ctmap": MAP class, class belief, pose, room) and one
``RelationObservation`` per relation of the scene graph of the *estimated* poses: on ->
On(a, b) + Support(b, a), in -> In + Contain, near -> Proximity both ways. Map objects are
named after the world scene's instance of their class nearest to the estimate (so that GOP
and ``srp find`` can join memories with scene ids); the inference itself never reads the
scene's poses. Estimates of a class with no free scene instance keep a ``<class>_m<k>`` id.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment
from shapely.geometry import Point, Polygon

from models.ctmap import ClassTable, CTMap, CTMapConfig, MapObject, camera_view, detections_tensors
from srp_kb.errors import InputError
from srp_kb.kb.records import ObjectRecord, RelationObservation
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.scene.loader import load_scene, resolve_placements
from srp_kb.scene.model import Scene
from srp_kb.sim.camera import Camera
from srp_kb.sim.detector import Detector
from srp_kb.sim.navigation import look_at, navigate_to
from srp_kb.sim.occupancy import OccupancyGrid
from srp_kb.sim.world import World

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class MappingConfig:
    """Route and stream settings of ``srp map``."""

    width: int = 320
    height: int = 240
    frames_per_look: int = 7
    view_sides: tuple[float, ...] = (-0.5, 0.5)   # viewpoints per landmark, radians off the room side
    standoff: float = 0.75             # metres in front of a landmark's footprint
    visit_interval_s: float = 3600.0
    max_frames_per_visit: int = 120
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


def _no_progress(stage: str, done: int, total: int) -> None:
    return None


def _rooms_of(scene: Scene) -> list[tuple[str, Polygon]]:
    if scene.rooms:
        return [(r.id, Polygon(r.polygon)) for r in scene.rooms]
    xs = [o.pose[0] for o in scene.objects]
    ys = [o.pose[1] for o in scene.objects]
    return [("scene", Polygon([(min(xs) - 3, min(ys) - 3), (max(xs) + 3, min(ys) - 3), (max(xs) + 3, max(ys) + 3), (min(xs) - 3, max(ys) + 3)]))]


def route(scene: Scene) -> list[tuple[str, str]]:
    """(room id, landmark id) in visiting order: rooms in file order, landmarks by position."""
    cat = get_catalog()
    marks = [o for o in scene.objects if cat.get(o.cls).is_landmark and cat.get(o.cls).role != "object" or o.cls == "TV"]
    out = []
    for rid, poly in _rooms_of(scene):
        inside = [o for o in marks if poly.contains(Point(o.pose[0], o.pose[1]))]
        out += [(rid, o.id) for o in sorted(inside, key=lambda o: (o.pose[0], o.pose[1]))]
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


def _observe_landmark(world: World, grid: OccupancyGrid, camera: Camera, detector: Detector, ctmap: CTMap,
                      classes: ClassTable, landmark: str, room_centre: tuple[float, float], cfg: MappingConfig,
                      t_offset: float, budget: int) -> tuple[int, float]:
    """Drive to the landmark, sweep the head along it, feed frames to CT-Map. (frames, seconds in filter)."""
    st = {s.id: s for s in world.object_states()}[landmark]
    cx, cy = st.pose[0], st.pose[1]
    half = 0.5 * math.hypot(st.size[0], st.size[1])
    yaw = st.pose[5]
    top = st.pose[2] + st.size[2]
    base = math.atan2(room_centre[1] - cy, room_centre[0] - cx)
    frames, spent = 0, 0.0
    for side in cfg.view_sides:
        toward = (cx + math.cos(base + side), cy + math.sin(base + side))
        vp = _viewpoint(grid, (cx, cy), half + cfg.standoff, toward)
        if vp is None or not navigate_to(world, vp, grid).ok:
            continue
        n = min(cfg.frames_per_look, budget - frames)
        for k in range(n):
            s = (k / max(n - 1, 1) - 0.5) * 0.6 * st.size[0]
            target = (cx + s * math.cos(yaw), cy + s * math.sin(yaw), top + 0.05)
            if not look_at(world, target).ok:
                continue
            frame = camera.capture()
            dets = detector.detect(frame, world)
            view = camera_view(frame)
            view = dataclasses.replace(view, time=view.time + t_offset)
            boxes, scores = detections_tensors(dets, len(classes.names))
            t0 = time.perf_counter()
            ctmap.step(view, boxes, scores)
            spent += time.perf_counter() - t0
            frames += 1
    return frames, spent


def name_objects(estimates: list[MapObject], scene: Scene, world_states: list[ObjectState]) -> list[str]:
    """Scene ids for map objects: same class, nearest instance (Hungarian per class)."""
    ids = [""] * len(estimates)
    by_cls: dict[str, list[int]] = {}
    for i, e in enumerate(estimates):
        by_cls.setdefault(e.cls, []).append(i)
    pos = {s.id: s.pose for s in world_states}
    for cls, idx in by_cls.items():
        cands = [o.id for o in scene.objects if o.cls == cls]
        taken: set[int] = set()
        if cands:
            cost = np.array([[math.dist(estimates[i].pose[:3], pos[c][:3]) for c in cands] for i in idx])
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                ids[idx[r]] = cands[c]
                taken.add(idx[r])
        k = 0
        for i in idx:
            if i not in taken:
                ids[i] = f"{cls.lower()}_m{k}"
                k += 1
    return ids


def relation_observations(records: list[ObjectRecord], kind: str, rooms: list, when: datetime, visit: str) -> list[RelationObservation]:
    """GOP relation observations from the scene graph of the estimated poses."""
    states = [ObjectState(id=r.id, cls=r.cls, pose=r.pose, size=r.size) for r in records]
    graph = compute_scene_graph(states, kind, rooms)
    ids = {r.id for r in records}
    out: list[RelationObservation] = []
    pairs = {"on": ("On", "Support"), "in": ("In", "Contain"), "near": ("Proximity", "Proximity")}
    for rel, a, b in graph.relations:
        if a not in ids or b not in ids:
            continue
        fwd, inv = pairs[rel]
        out.append(RelationObservation(a, b, fwd, when, visit, "ctmap"))
        out.append(RelationObservation(b, a, inv, when, visit, "ctmap"))
    return out


def map_world(kb: object, scene: Scene | str | Path, visits: int = 1, seed: int = 0,
              progress: Progress | None = None, config: MappingConfig | None = None) -> MapResult:
    """Map a building world over ``visits`` visits with CT-Map; store map and memories in ``kb``."""
    if visits < 1:
        raise InputError(f"--visits must be at least 1, got {visits}")
    cfg = config or MappingConfig()
    progress = progress or _no_progress
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    catalog = get_catalog()
    classes = ClassTable.from_catalog(catalog)
    ctmap = CTMap(classes, cfg.ctmap, seed=seed)
    rng = np.random.default_rng(seed)
    now = datetime.now(UTC).replace(microsecond=0)
    plan = route(scene)
    if not plan:
        raise InputError(f"scene '{scene.name}' has no landmarks (tables, counters, ...) to map around")
    rooms = dict(_rooms_of(scene))
    total_frames, total_spent, recorded = 0, 0.0, 0
    records: list[ObjectRecord] = []
    for v in range(visits):
        scene_v = scene if v == 0 else resolve_placements(scene, rng)
        offset = v * cfg.visit_interval_s
        frames_v = 0
        with World.from_scene(scene_v, seed=seed + v) as world:
            grid = OccupancyGrid.from_world(world)
            camera = Camera(world, cfg.width, cfg.height)
            detector = Detector(catalog=catalog, seed=seed * 1000 + v)
            for k, (rid, mark) in enumerate(plan):
                progress(f"visit {v + 1}/{visits}: {mark}", k, len(plan))
                budget = cfg.max_frames_per_visit - frames_v
                if budget <= 0:
                    break
                c = rooms[rid].centroid
                n, spent = _observe_landmark(world, grid, camera, detector, ctmap, classes, mark, (c.x, c.y), cfg, offset, budget)
                frames_v += n
                total_spent += spent
            states = world.object_states()
        total_frames += frames_v
        ctmap.end_visit()
        estimates = ctmap.estimates()
        ids = name_objects(estimates, scene_v, states)
        when = now - timedelta(seconds=(visits - 1 - v) * cfg.visit_interval_s)
        records = []
        for oid, e in zip(ids, estimates, strict=True):
            room = next((r for r, poly in rooms.items() if poly.contains(Point(e.pose[0], e.pose[1]))), None) if scene.rooms else None
            records.append(ObjectRecord(oid, e.cls, e.pose, e.size, dict(e.class_belief), room, "ctmap", e.existence))
        obs = relation_observations(records, scene.kind, list(scene.rooms or []), when, f"{scene.name}_{now:%Y%m%dT%H%M%S}_v{v}")
        with kb.transaction() as txn:  # type: ignore[attr-defined]
            kb.put_objects(records, txn=txn)  # type: ignore[attr-defined]
            recorded += kb.add_observations(obs, txn=txn)  # type: ignore[attr-defined]
        progress(f"visit {v + 1}/{visits} stored", len(plan), len(plan))
    fps = total_frames / total_spent if total_spent > 0 else 0.0
    return MapResult(records, recorded, total_frames, fps, visits, ctmap.estimates())
