"""What a search knows before it starts: the map, the tracked objects, B(R_ij), the priors.

- the metric map (rooms, walls, furniture footprints: "an occupancy-grid map is given", 5.6.1);
- the tracked objects: the target plus the landmarks (the world's landmark classes and every
  object a hidden placement puts things in or on), each with its detection range by size class;
- GOP marginals over them (:func:`models.gop.gop_marginals`) from the ontology's common sense
  and the KB's memories (LT counts and ST last-seen times of every ordered pair);
- landmark priors (Table 5.1): ``known-static`` (a noisy prior, pinned), ``known-dynamic`` (the
  same noisy prior, tracked and free to move), ``unknown`` (uniform over the rooms).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
import torch

from models.gop import GopBeliefs, GopConfig, GopObject, PairMemory, gop_marginals
from models.search_map import FreeSpace, MapObstacle, MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject
from srp_kb.errors import UnknownNameError
from srp_kb.scene.catalog import Catalog
from srp_kb.scene.model import Scene

STRATEGIES = ("ihs", "ids", "uds", "direct")
PRIORS = ("known-static", "known-dynamic", "unknown")
PRIOR_NOISE = 0.6  # m, standard deviation of the noisy landmark prior (per axis)
PRIOR_SIGMA = 0.4
#: the effective observation region's depth as a share of the detector's range: beyond it the
#: detector's true-positive rate has fallen below ~0.6 (srp_kb.sim.detector)
EFFECTIVE_SHARE = 0.6  # m, spread of known-dynamic landmark particles around the prior
#: A small target that an open container among the landmarks may hold is seen into the box
#: only from close by. Measured on the pybullet Fetch (search posture, head camera 1.43 m; a
#: coke in the box on the lounge's counter and on its table, twelve bearings): its visible
#: fraction falls from 0.6-1.0 at 0.7 m to 0.4-0.5 at 1.1 m and 0.3-0.4 at 1.5 m, so the
#: detector's P_TP (tp_max x range factor x occlusion factor) from ~0.8 to ~0.55 and ~0.3.
#: CONTAINER_E (m) is the depth inside which a check view sees into the box (P_TP >= ~0.55);
#: SLiM's E of eq. 5.2 for a particle in a located box uses the same depth (``SlimConfig``).
CONTAINER_E = SlimConfig.container_depth
#: SLiM's E into a located open container (``SlimObject.hides``, round 5): a boxed target's
#: particles take P_FN only from views within CONTAINER_E. Off by default: measured on the
#: pybullet Fetch it cost the lounge find seeds 1 and 10 (9/11 against main's 19/20) and gave the
#: familiar building no gain (docs/benchmarks.md, "Round 5"); ``prepare(..., container_e=True)``.
CONTAINER_VIEWS = False
#: the target's misses beyond E out to the detector's range count as graded negative evidence
#: (``SlimObject.far_m``, ``SlimConfig.p_fn_far``; the search's refreshed posterior)
FAR_MISSES = True


#: the share of a room's prior mass of a small object that lies on the room's mapped
#: furniture (tables, counters, cabinets: the support surfaces and containers the ontology's
#: In / On relations name; the floor is none of them); the rest is spread over the room
SURFACE_SHARE = 0.8
#: m, how far beyond a furniture footprint its surface's prior reaches (an object at the edge)
SURFACE_MARGIN = 0.1


def surface_prior(scene: Scene, catalog: Catalog, smap: SearchMap, classes: list[str]) -> torch.Tensor | None:
    """A factor ``[N, H, W]`` on each map cell's share of an object's room mass (SLiM's initial
    particles and its reinvigoration from rooms, 5.4.1): for a small object, the cells of the
    mapped furniture footprints (the given map, 5.6.1) hold SURFACE_SHARE of each room's mass;
    every room keeps its own mass (the room prior). None when no object is small."""
    small = [catalog.get(c).size_class == "small" for c in classes]
    if not any(small):
        return None
    h, w = smap.shape
    on = furniture_cells(scene, catalog, smap)
    room = smap.room
    ok = (room >= 0) & ~smap.walls
    factor = torch.ones(h, w)
    for k in range(len(smap.rooms)):
        cells = ok & (room == k)
        n_all, n_on = int(cells.sum()), int((cells & on).sum())
        if n_on == 0 or n_on == n_all:
            continue
        # mean 1 over the room's cells: SURFACE_SHARE on the furniture, the rest elsewhere
        factor[cells & on] = SURFACE_SHARE * n_all / n_on
        factor[cells & ~on] = (1 - SURFACE_SHARE) * n_all / (n_all - n_on)
    out = torch.ones(len(classes), h, w)
    out[torch.tensor(small)] = factor
    return out


def furniture_cells(scene: Scene, catalog: Catalog, smap: SearchMap) -> torch.Tensor:
    """bool ``[H, W]``: the map cells within SURFACE_MARGIN of a mapped furniture footprint (the given map, 5.6.1)."""
    h, w = smap.shape
    rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    xy = smap.cell_centres(rows, cols)  # [H, W, 2]
    on = torch.zeros(h, w, dtype=torch.bool)
    for o in mapped_obstacles(scene, catalog):
        c, s_ = math.cos(o.pose[5]), math.sin(o.pose[5])
        dx, dy = xy[..., 0] - o.pose[0], xy[..., 1] - o.pose[1]
        u, v = c * dx + s_ * dy, -s_ * dx + c * dy
        on |= (u.abs() <= o.size[0] / 2 + SURFACE_MARGIN) & (v.abs() <= o.size[1] / 2 + SURFACE_MARGIN)
    return on


def check_choice(kind: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise UnknownNameError(kind, value, choices)
    return value


def mapped_obstacles(scene: Scene, catalog: Catalog) -> list:
    """The furniture the given map holds: objects standing on the floor that are landmarks or
    taller than 0.3 m, and not among the hidden movers (``scene.placements``)."""
    out = []
    for o in scene.objects:
        info = catalog.get(o.cls)
        if o.id in scene.placements:
            continue
        if o.on is None and o.in_ is None and o.pose[2] < 0.05 and (info.is_landmark or o.size[2] > 0.3):
            out.append(o)
    return out


def build_map(scene: Scene, catalog: Catalog, resolution: float = 0.1) -> SearchMap:
    """The occupancy map of a building scene: walls and the footprints of furniture on the floor."""
    rooms = [MapRoom(r.id, r.cls, tuple((float(x), float(y)) for x, y in r.polygon)) for r in scene.rooms]
    walls = [((float(w.start[0]), float(w.start[1])), (float(w.end[0]), float(w.end[1]))) for w in scene.walls]
    obstacles = [MapObstacle((o.pose[0], o.pose[1]), (o.size[0], o.size[1]), o.pose[5])
                 for o in mapped_obstacles(scene, catalog)]
    return SearchMap.build(rooms, walls, obstacles, resolution=resolution)


def free_space_grid(scene: Scene, catalog: Catalog) -> Any:
    """The one free-space model of a search world: the navigator's occupancy grid (0.05 m cells,
    0.30 m robot radius + a cell diagonal) over the walls and the mapped furniture. Built once
    per world; the search env navigates on it and view selection chooses poses on it."""
    from srp_kb.sim.occupancy import GridConfig, OccupancyGrid

    boxes = [(o.pose, o.size) for o in mapped_obstacles(scene, catalog)]
    start = [(float(scene.robot[0]), float(scene.robot[1]))] if scene.robot else []
    return OccupancyGrid.from_boxes(scene, boxes, GridConfig(margin=0.5), start)


def free_space_of(grid: Any) -> FreeSpace:
    """An occupancy grid as the search map's :class:`FreeSpace` (the same arrays)."""
    return FreeSpace(grid.origin, grid.resolution, grid.free_mask, grid.labels)


def attach_free_space(setup: SearchSetup, grid: Any) -> SearchSetup:
    """``setup`` whose map answers free / d_nav on the navigator's ``grid`` (idempotent)."""
    if setup.map.nav is not None and setup.map.nav.free is grid.free_mask:
        return setup
    return dataclasses.replace(setup, map=setup.map.with_free_space(free_space_of(grid)))


@dataclass
class SearchSetup:
    """Everything the loop needs: ``objects[0]`` is the target; ``truth`` maps ids to world xy."""

    scene: Scene
    map: SearchMap
    objects: list[SlimObject]
    target_cls: str
    target_ids: list[str]
    beliefs: GopBeliefs | None
    room_weights: torch.Tensor  # [N, R]
    truth: dict[str, tuple[float, float]]
    #: the target is small and may lie in an open container (checked from within CONTAINER_E)
    boxed: bool = False
    #: ``[N, H, W]`` factor on each map cell's prior mass (:func:`surface_prior`), or None
    cell_prior: torch.Tensor | None = None
    #: GOP's B(R_ij) with no memories (the ontology's), when memories informed ``beliefs``: the floor
    #: under the target's remembered prior (:mod:`models.slim_floor`); None without memories
    floor_beliefs: GopBeliefs | None = None
    #: bool ``[H, W]`` the mapped furniture's cells (:func:`furniture_cells`): where an unlocated open container
    #: stands (:mod:`models.slim_unlocated`); None: anywhere
    support: torch.Tensor | None = None


def tracked_ids(scene: Scene, catalog: Catalog, target_cls: str) -> tuple[list[str], list[str]]:
    """(target instance ids, landmark ids) of a world."""
    targets = [o.id for o in scene.objects if o.cls == target_cls]
    anchors = {p.on or p.in_ for ps in scene.placements.values() for p in ps} - {None}
    moving = set(scene.placements)
    landmarks = []
    for o in scene.objects:
        if o.cls == target_cls or o.id in moving and o.id not in anchors:
            continue
        if catalog.get(o.cls).is_landmark or o.id in anchors:
            landmarks.append(o.id)
    return targets, landmarks


def memory_of(kb: object | None, ids: list[str]) -> Mapping[tuple[str, str], PairMemory]:
    """LT / ST memories of every ordered pair of ``ids`` from the KB (one batched query)."""
    if kb is None:
        return {}
    pairs = [(a, b) for a in ids for b in ids if a != b]
    raw = kb.pair_memory(pairs)  # type: ignore[attr-defined]
    return {k: PairMemory(dict(v.counts), dict(v.last_seen)) for k, v in raw.items() if v.counts or v.last_seen}


def mapped_ids(kb: object | None, ids: list[str]) -> set[str]:
    """Which of ``ids`` the KB holds an object record of (what its map saw); none for an unreadable KB."""
    if kb is None:
        return set()
    want = set(ids)
    try:
        return {r.id for r in kb.objects() if r.id in want}  # type: ignore[attr-defined]
    except Exception:  # noqa: BLE001 - an unreadable KB only loses the implied Disjoint
        return set()


def room_prior(catalog: Catalog, cls: str, smap: SearchMap, informed: bool) -> torch.Tensor:
    """Per-room mass for reinvigoration ``[R]``: area-proportional; if informed, each room
    class gets (F_CS(In(cls, class)) / max)^2 of the mass and its rooms share it by area (the
    ontology's affinity is one of a room class, not of each room: two conference rooms do not
    make a coke twice as likely to be in a conference room)."""
    area = torch.bincount(smap.room[smap.room >= 0].reshape(-1), minlength=len(smap.rooms)).float()
    if not informed:
        return area
    cs = torch.tensor([catalog.commonsense(cls, "In", r.cls) if r.cls in catalog else 0.0 for r in smap.rooms])
    if float(cs.sum()) <= 0 or float(cs.max() - cs.min()) < 1e-9:
        return area
    kinds = [r.cls for r in smap.rooms]
    same = torch.tensor([[float(a == b) for b in kinds] for a in kinds])  # [R, R]
    class_area = same @ area  # the area of all rooms of each room's class
    return (cs / cs.max()).clamp_min(0.05) ** 2 * area / class_area.clamp_min(1.0) * area.sum()


def prepare(
    scene: Scene,
    catalog: Catalog,
    target_cls: str,
    strategy: str,
    kb: object | None = None,
    now: datetime | None = None,
    gop: GopConfig | None = None,
    container_e: bool = CONTAINER_VIEWS,
) -> SearchSetup:
    """Tracked objects, map, GOP beliefs and room priors of one search (``scene`` already resolved);
    ``container_e``: a boxed target's E into a located container (:data:`CONTAINER_VIEWS`)."""
    smap = build_map(scene, catalog)
    targets, landmarks = tracked_ids(scene, catalog, target_cls)
    # the map's landmarks include an open container (a box): a small target may lie in one
    in_boxes = any(catalog.get(scene.object(i).cls).shape == "open_box" for i in landmarks)
    if strategy == "uds":
        landmarks = []
    target_id = targets[0] if targets else target_cls.lower()
    ids = [target_id] + landmarks
    classes = [target_cls] + [scene.object(i).cls for i in landmarks]
    small_boxed = in_boxes and catalog.get(target_cls).size_class == "small"
    objects = []
    for k, (oid, cls) in enumerate(zip(ids, classes, strict=True)):
        info = catalog.get(cls)
        size = scene.object(oid).size if oid in scene.ids() else info.size
        rng = float(info.detection_range) * EFFECTIVE_SHARE
        # the target may lie in an open container: seen there only by views into it (eq. 5.2's E)
        objects.append(SlimObject(oid, cls, tuple(float(s) for s in size), rng,
                                  hides=container_e and small_boxed and k == 0,
                                  container=k > 0 and info.shape == "open_box",
                                  far_m=float(info.detection_range) if k == 0 and FAR_MISSES else 0.0,
                                  may_box=small_boxed and k == 0))
    beliefs = floor = None
    if strategy != "uds" and len(objects) > 1:
        memory = memory_of(kb, ids)
        gop = gop or GopConfig()
        held = mapped_ids(kb, ids) if memory else set()  # the map's objects: their unrecorded pairs imply Disjoint
        nodes = [GopObject(i, c, catalog.get(c).shape == "open_box", i in held) for i, c in zip(ids, classes, strict=True)]
        when = now or datetime.now().astimezone()
        beliefs = gop_marginals(nodes, catalog.commonsense, memory, when, gop)
        if memory and (gop.w_lt > 0 or gop.w_st > 0):  # the memories moved B(R): the ontology's B under it
            floor = gop_marginals(nodes, catalog.commonsense, {}, when, gop)
    informed = strategy != "uds"
    weights = torch.stack([room_prior(catalog, c, smap, informed) for c in classes])
    truth = {o.id: (float(o.pose[0]), float(o.pose[1])) for o in scene.objects}
    cell_prior = surface_prior(scene, catalog, smap, classes) if informed else None
    support = furniture_cells(scene, catalog, smap) if small_boxed else None
    return SearchSetup(scene, smap, objects, target_cls, targets, beliefs, weights, truth, small_boxed, cell_prior, floor,
                       support)


#: a room named in a request ("find the coke in the kitchen") keeps this share of the target's
#: room prior in every other room: a hint, not a certainty
ROOM_HINT_ELSEWHERE = 0.05


def hint_room(setup: SearchSetup, room_cls: str, elsewhere: float = ROOM_HINT_ELSEWHERE) -> None:
    """Weight the target's room prior (``room_weights[0]``) towards the rooms of class ``room_cls``;
    :class:`UnknownNameError` (exit 2) when the world has no such room."""
    from srp_kb.errors import UnknownNameError

    rooms = setup.map.rooms
    if not any(r.cls == room_cls for r in rooms):
        raise UnknownNameError("room", room_cls, sorted({r.cls for r in rooms}))
    mask = torch.tensor([1.0 if r.cls == room_cls else elsewhere for r in rooms])
    setup.room_weights[0] = setup.room_weights[0] * mask


def make_filter(
    setup: SearchSetup,
    strategy: str,
    prior: str,
    seed: int,
    kb_poses: Mapping[str, tuple[float, float]] | None = None,
    config: SlimConfig | None = None,
) -> SlimFilter:
    """The SLiM filter of a strategy and landmark prior (Table 5.1)."""
    rng = np.random.default_rng(seed + 104729)
    cfg = config or SlimConfig()
    objs = list(setup.objects)
    if prior == "known-static":
        objs = [objs[0]] + [dataclasses.replace(o, pinned=True) for o in objs[1:]]
    if strategy in ("uds", "direct"):
        cfg = SlimConfig(**{**cfg.__dict__, "context": False})
    relations = setup.beliefs.matrix() if setup.beliefs is not None else None
    filt = SlimFilter(objs, setup.map, relations, setup.room_weights, cfg, seed, setup.cell_prior)
    filt.support = setup.support  # where an unlocated container stands (models.slim_unlocated)
    if setup.floor_beliefs is not None and cfg.memory_floor > 0:
        filt.set_floor(setup.floor_beliefs.matrix(), cfg.memory_floor)  # models.slim_floor
    if prior in ("known-static", "known-dynamic") or strategy == "direct":
        for k, o in enumerate(objs[1:], start=1):
            xy = kb_poses[o.id] if kb_poses and o.id in kb_poses else _noisy_prior(setup, o.id, rng)
            filt.set_prior(k, xy, 0.02 if prior == "known-static" else PRIOR_SIGMA)
    if strategy in ("ids", "ihs"):
        # the target's prior over relations to the located landmarks (GOP's B(R)): particles at
        # the remembered supporters, not only room samples reweighted (unknown landmarks: no change)
        filt.draw_prior(0)
    if strategy == "direct":
        # the target's metric prior from the remembered scene structure, sampled once
        m = cfg.num_particles
        parts = _related_samples(filt, setup, m)
        filt.particles[0] = parts
        filt.weights[0] = 1.0 / m
    return filt


def _noisy_prior(setup: SearchSetup, obj_id: str, rng: np.random.Generator) -> tuple[float, float]:
    """The landmark's position with N(0, PRIOR_NOISE) noise, kept inside the room it is in."""
    tx, ty = setup.truth[obj_id]
    room = int(setup.map.room_of(torch.tensor([[tx, ty]]))[0])
    for _ in range(50):
        xy = (tx + float(rng.normal(0, PRIOR_NOISE)), ty + float(rng.normal(0, PRIOR_NOISE)))
        if int(setup.map.room_of(torch.tensor([xy]))[0]) == room:
            return xy
    return tx, ty


def _related_samples(filt: SlimFilter, setup: SearchSetup, m: int) -> torch.Tensor:
    """Target particles ``[M, 2]`` drawn around the landmarks by B(R_target,j) (the direct prior)."""
    if setup.beliefs is None:
        return filt.particles[0]
    edges = filt.edges.clone()
    filt.edges = (filt.cooccur > filt.config.edge_threshold)
    try:
        return filt._sample_related(m)[0]
    finally:
        filt.edges = edges


def oracle_path(setup: SearchSetup, start: tuple[float, float], target_id: str, hfov: float = math.radians(60)) -> float:
    """The shortest travel (m) from ``start`` to any pose that sees ``target_id`` (for SPL)."""
    from models.search_views import visible_pairs

    smap = setup.map
    if target_id not in setup.truth:
        return float("inf")
    tx, ty = setup.truth[target_id]
    rng = next((o.range_m for o in setup.objects if o.id == target_id), 2.5)
    field = smap.distance_field(start)
    r = torch.linspace(0.3, rng * 0.95, 12)
    a = torch.arange(36) * (2 * math.pi / 36)
    ring = torch.stack([r.reshape(-1, 1) * torch.cos(a), r.reshape(-1, 1) * torch.sin(a)], -1).reshape(-1, 2)
    xy = torch.tensor([tx, ty]) + ring
    ok = smap.free(xy)
    if not bool(ok.any()):
        return float("inf")
    xy = xy[ok]
    d = torch.tensor([tx, ty]) - xy
    seen = visible_pairs(smap, xy, torch.atan2(d[:, 1], d[:, 0]), hfov, torch.tensor([[tx, ty]]).expand_as(xy),
                         torch.full((xy.shape[0],), rng), diagonal=True)
    if not bool(seen.any()):
        return float("inf")
    return float(smap.lookup(field, xy[seen]).min())
