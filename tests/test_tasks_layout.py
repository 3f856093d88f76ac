"""The demonstrated layout as a place hint: footprints carried with their reference object,
and the sampler's poses covering a hint first."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from srp_kb.kb import ObjectRecord, TaskRecord
from srp_kb.planning import Action
from srp_kb.scene.generate import generate_task
from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import ObjectState
from srp_kb.scene.loader import scene_from_dict
from srp_kb.sim.place_poses import PlaceConfig, hint_rank, sample_place_poses, yaw_options
from srp_kb.sim.world import World
from srp_kb.tasks.layout import moved_footprint, place_hints

coord = st.floats(-2.0, 2.0, allow_nan=False)
yaw = st.floats(-math.pi, math.pi, allow_nan=False)
pose = st.tuples(coord, coord, st.just(0.7), st.just(0.0), st.just(0.0), yaw)


@settings(max_examples=60, deadline=None)
@given(pose, pose, pose, st.floats(0.02, 0.3), st.floats(0.02, 0.3))
def test_moved_footprint_keeps_its_place_in_the_reference_frame(then, now, obj, sx, sy) -> None:
    """The footprint keeps its area, its distance to the reference's centre and its bearing
    relative to the reference's heading."""
    fp = footprint(obj, (sx, sy, 0.05))
    out = moved_footprint(fp, then, now)
    assert math.isclose(out.area, fp.area, rel_tol=1e-6)
    d0 = Point(then[:2]).distance(fp.centroid)
    d1 = Point(now[:2]).distance(out.centroid)
    assert math.isclose(d0, d1, abs_tol=1e-6)
    if d0 > 1e-3:
        b0 = math.atan2(fp.centroid.y - then[1], fp.centroid.x - then[0]) - then[5]
        b1 = math.atan2(out.centroid.y - now[1], out.centroid.x - now[0]) - now[5]
        assert abs(math.remainder(b0 - b1, 2 * math.pi)) < 1e-6


def _record(goal_doc: dict) -> tuple[TaskRecord, list[ObjectState]]:
    scene = scene_from_dict(goal_doc)
    with World.from_scene(scene, seed=0, settle=False) as world:
        states = world.object_states()
        rels = [r for r in world.scene_graph().relations if r[0] in ("on", "in", "near")]
    objects = [ObjectRecord(s.id, s.cls, tuple(s.pose), tuple(s.size)) for s in states]
    return TaskRecord("t", rels, objects), states


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), yaw)
def test_hints_follow_the_goal_supporter(seed: int, dx: float, dy: float, turn: float) -> None:
    """On generated goal scenes: seen where the demonstration had everything, the hint of a
    place on the goal supporter is the object's own footprint; with the supporter moved
    and turned, the hint moves with it (the same place on the supporter)."""
    goal, _ = generate_task(np.random.default_rng(seed))
    record, states = _record(goal)
    ident = {o.id: o.id for o in record.objects}
    on = [(a, b) for r, a, b in record.goal if r in ("on", "in")]
    by_id = {s.id: s for s in states}
    for a, b in on:
        name = "place_in" if any(r == "in" and x == a for r, x, _ in record.goal) else "place_on"
        hints = place_hints(record, ident, states, Action(name, (a, b)))
        assert len(hints) == 1
        own = footprint(by_id[a].pose, by_id[a].size)
        assert shapely.equals_exact(hints[0].normalize(), own.normalize(), 1e-6)
        moved = [ObjectState(s.id, s.cls, (s.pose[0] + dx, s.pose[1] + dy, s.pose[2], 0.0, 0.0, s.pose[5] + turn)
                             if s.id == b else s.pose, s.size) for s in states]
        out = place_hints(record, ident, moved, Action(name, (a, b)))[0]
        ref = by_id[b].pose
        assert math.isclose(Point(ref[:2]).distance(own.centroid),
                            Point(ref[0] + dx, ref[1] + dy).distance(out.centroid), abs_tol=1e-6)
        # a place on something that is not its goal supporter has no hint
        other = next((s.id for s in states if s.id not in (a, b)), None)
        if other is not None:
            assert place_hints(record, ident, states, Action("place_on", (a, other))) == []


def test_hint_rank_orders_by_the_first_hint_followed() -> None:
    """Shifted less than max_shift and turned alike: follows; a thin box 1 cm aside still
    does, one turned a quarter or 5 cm away does not."""
    thin = [shapely.box(0.0, 0.0, 0.2, 0.02), shapely.box(0.0, 0.01, 0.2, 0.03), shapely.box(0.09, -0.09, 0.11, 0.11),
            shapely.box(0.05, 0.0, 0.25, 0.02), shapely.box(1.0, 0.0, 1.2, 0.02)]
    fps = shapely.polygons(shapely.get_coordinates(shapely.get_exterior_ring(thin)).reshape(len(thin), -1, 2))
    hints = [shapely.box(1.0, 0.0, 1.2, 0.02), shapely.box(0.0, 0.0, 0.2, 0.02)]
    assert hint_rank(fps, hints, 0.5, 0.025).tolist() == [1, 1, 2, 2, 0]


TRAY_SCENE = {
    "srp_scene": 1, "kind": "tabletop", "name": "hint",
    "robot": {"pose": [0.0, 0.0, 0.0]},
    "objects": [
        {"id": "table", "class": "Table", "pose": [0.9, 0.0, 0.0, 0.0, 0.0, 0.0], "size": [0.8, 1.2, 0.74]},
        {"id": "tray", "class": "Tray", "on": "table", "at": [-0.15, 0.0], "size": [0.45, 0.35, 0.04]},
        {"id": "box", "class": "Cereal", "on": "tray", "at": [0.0, 0.0]},
    ],
}


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-0.12, 0.12), st.floats(-0.08, 0.08))
def test_the_first_place_pose_covers_a_free_hint(hx: float, hy: float) -> None:
    """A free demonstrated spot on the tray: the sampler's first poses (up to
    ``hint_lead`` of them) follow it."""
    with World.from_scene(scene_from_dict(TRAY_SCENE), seed=0, settle=False) as world:
        tray = world.pose_of("tray")
        size = world.sizes["box"]
        spot = (tray[0] + hx, tray[1] + hy, 0.8, 0.0, 0.0, world.pose_of("box")[5])
        hint = footprint(spot, size)
        cfg = PlaceConfig(samples=200)
        poses = sample_place_poses(world, "box", "on", "tray", yaw_options(spot[5]), cfg, hints=[hint])
        assert poses
        ranks = hint_rank(np.array([footprint(p, size) for p in poses]), [hint], cfg.hint_iou, cfg.hint_shift)
        k = min(cfg.hint_lead, int(np.sum(ranks == 0)))
        assert k >= 1 and np.all(ranks[:k] == 0)


def _states(doc: dict) -> tuple[list[ObjectState], dict, object]:
    with World.from_scene(scene_from_dict(doc), seed=0, settle=False) as world:
        return world.object_states(), dict(world.scene_graph().supporter), world.catalog


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_layouts_on_generated_tasks_keep_their_rules(seed: int) -> None:
    """Generated goal and start: a layout of a surface, when found, gives every object
    still to come a footprint of its present shape inside the surface, clear of each other
    and of what rests there, near where the goal says near."""
    from srp_kb.tasks.layout import LayoutConfig, area_polygon, plan_layout

    goal, start = generate_task(np.random.default_rng(seed))
    record, _ = _record(goal)
    seen, supporter, catalog = _states(start)
    now = {s.id: s for s in seen}
    ident = {o.id: o.id for o in record.objects if o.id in now}
    cfg = LayoutConfig()
    goal_sup = {a: b for r, a, b in record.goal if r in ("on", "in")}
    for held, surface in goal_sup.items():
        if supporter.get(held) == surface or surface not in now:
            continue
        slots = plan_layout(record, ident, seen, supporter, catalog, held, surface, np.random.default_rng(seed), cfg)
        if slots is None:
            continue
        assert held in slots
        ref = now[surface]
        rel = "in" if catalog.is_container(ref.cls) else "on"
        inner = area_polygon(catalog, ref.cls, ref.pose, ref.size, rel).buffer(-cfg.margin + 1e-6)
        resting = [footprint(now[o].pose, now[o].size) for o in now   # (what the goal moves elsewhere leaves)
                   if supporter.get(o) == surface and o not in slots and o != surface
                   and goal_sup.get(o, surface) == surface]
        for o, fp in slots.items():
            assert goal_sup[o] == surface
            assert inner.contains(fp)
            assert math.isclose(fp.area, footprint(now[o].pose, now[o].size).area, rel_tol=1e-6)
            assert all(fp.distance(q) >= cfg.clearance - 1e-6 for q in resting)
            assert all(fp.distance(q) >= cfg.clearance - 1e-6 for p, q in slots.items() if p != o)
        for r, a, b in record.goal:
            if r == "near" and a in slots and b in slots:
                assert cfg.near_gap[0] - 1e-6 <= slots[a].distance(slots[b]) <= cfg.near_gap[1] + 1e-6


def test_a_lone_object_on_an_empty_tray_gets_a_slot() -> None:
    from srp_kb.tasks.layout import plan_layout

    doc = {**TRAY_SCENE, "objects": [*TRAY_SCENE["objects"][:2],
                                     {"id": "box", "class": "Cereal", "on": "table", "at": [0.3, 0.4]}]}
    seen, supporter, catalog = _states(doc)
    record = TaskRecord("t", [("on", "box", "tray"), ("on", "tray", "table")],
                        [ObjectRecord(s.id, s.cls, tuple(s.pose), tuple(s.size)) for s in seen])
    slots = plan_layout(record, {s.id: s.id for s in seen}, seen, supporter, catalog, "box", "tray",
                        np.random.default_rng(0))
    assert slots is not None and set(slots) == {"box"}


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-0.1, 0.1), st.floats(-0.06, 0.06), st.integers(0, 2**31 - 1))
def test_an_object_the_plan_moves_is_laid_out_not_kept(bx: float, by: float, seed: int) -> None:
    """A box resting on the tray that the rest of the plan picks (``moving``) gets a slot of
    its own in the layout; not moving, it is an obstacle the others keep clear of."""
    from srp_kb.tasks.layout import LayoutConfig, plan_layout

    doc = {**TRAY_SCENE, "objects": [*TRAY_SCENE["objects"][:2],
                                     {"id": "box", "class": "Cereal", "on": "tray", "at": [bx, by]},
                                     {"id": "cup", "class": "Cup", "on": "table", "at": [0.3, 0.4]}]}
    seen, supporter, catalog = _states(doc)
    record = TaskRecord("t", [("on", "box", "tray"), ("on", "cup", "tray"), ("near", "box", "cup"),
                              ("on", "tray", "table")],
                        [ObjectRecord(s.id, s.cls, tuple(s.pose), tuple(s.size)) for s in seen])
    ident = {s.id: s.id for s in seen}
    box_now = footprint(next(s for s in seen if s.id == "box").pose, next(s for s in seen if s.id == "box").size)
    kept = plan_layout(record, ident, seen, supporter, catalog, "cup", "tray", np.random.default_rng(seed))
    assert kept is None or (set(kept) == {"cup"} and kept["cup"].distance(box_now) >= LayoutConfig().clearance - 1e-6)
    moved = plan_layout(record, ident, seen, supporter, catalog, "cup", "tray", np.random.default_rng(seed),
                        moving=["box"])
    assert moved is not None and set(moved) == {"cup", "box"}
    assert LayoutConfig().near_gap[0] - 1e-6 <= moved["cup"].distance(moved["box"]) <= LayoutConfig().near_gap[1] + 1e-6
