"""Collision-free transit (srp_kb.sim.carry): a carried footprint's route around the taller
neighbours, and joint-space moves of the empty hand checked along the way.

Regression of the shipped cereal_a run: the cereal box, carried at the capped transit height,
swept straight through the milk box beside it; and the stow's joint move from a top-down
pose over the milk dipped the fingers into its top (the next approach then swept it off)."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.affinity import rotate
from shapely.geometry import box

from srp_kb.paths import scenes_dir
from srp_kb.scene.loader import load_scene
from srp_kb.sim.arm import CHAIN, HIGH, ik_of, top_down
from srp_kb.sim.carry import carry_route, joint_path_clear, obstacles, segments_clear
from srp_kb.sim.world import World


def _swept(held_rel: np.ndarray, a: np.ndarray, b: np.ndarray) -> shapely.Polygon:
    """The region a translating footprint sweeps from gripper point a to b."""
    return shapely.MultiPoint(np.concatenate([held_rel + a, held_rel + b])).convex_hull


def _route_clear(route: list[np.ndarray], start: np.ndarray, held_rel: np.ndarray, obs: list) -> bool:
    pts = [start, *route]
    return all(not _swept(held_rel, pts[k], pts[k + 1]).intersects(o) for k in range(len(pts) - 1) for o in obs)


def test_cereal_box_goes_around_the_milk_box() -> None:
    """The shipped cereal_a carry: a 19 x 7 cm box from beside the milk to the far side of
    the tray; the straight line crosses the milk, the route passes it and stays clear."""
    milk = box(0.495, 0.245, 0.565, 0.315)
    held_rel = np.array([[-0.035, -0.095], [0.035, -0.095], [0.035, 0.095], [-0.035, 0.095]])
    start, goal = np.array([0.58, 0.43]), np.array([0.62, -0.134])
    obs = [milk.buffer(0.012, join_style="mitre")]
    assert not _route_clear([goal], start, held_rel, obs)
    route = carry_route(start, goal, held_rel, obs, base_xy=np.zeros(2))
    assert route is not None and len(route) >= 2
    assert np.allclose(route[-1], goal)
    assert _route_clear(route, start, held_rel, obs)


def test_a_free_line_is_taken_as_it_is() -> None:
    held_rel = np.array([[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]])
    route = carry_route(np.array([0.5, 0.3]), np.array([0.5, -0.3]), held_rel, [box(0.8, -0.1, 0.9, 0.1)])
    assert route is not None and len(route) == 1


@st.composite
def _scenes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    n = draw(st.integers(1, 6))
    obs = []
    for _ in range(n):
        cx, cy = draw(st.floats(0.35, 0.8)), draw(st.floats(-0.45, 0.45))
        w, h = draw(st.floats(0.03, 0.2)), draw(st.floats(0.03, 0.2))
        yaw = draw(st.floats(-3.1, 3.1))
        obs.append(rotate(box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), yaw, use_radians=True))
    hw, hh = draw(st.floats(0.01, 0.1)), draw(st.floats(0.01, 0.1))
    held_rel = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    start = np.array([draw(st.floats(0.35, 0.8)), draw(st.floats(-0.5, 0.5))])
    goal = np.array([draw(st.floats(0.35, 0.8)), draw(st.floats(-0.5, 0.5))])
    return start, goal, held_rel, obs


@settings(max_examples=40, deadline=None)
@given(_scenes())
def test_routes_keep_the_carried_footprint_clear(case: tuple) -> None:
    """Any route returned keeps the swept footprint off every obstacle that it did not
    already overlap at the start or the goal, ends at the goal, and a route is found
    whenever the straight line is free."""
    start, goal, held_rel, obs = case
    poly = shapely.Polygon(held_rel)
    avoid = [o for o in obs if not shapely.intersects(o, shapely.affinity.translate(poly, *start))
             and not shapely.intersects(o, shapely.affinity.translate(poly, *goal))]
    route = carry_route(start, goal, held_rel, obs)
    straight_free = _route_clear([goal], start, held_rel, avoid)
    if straight_free:
        assert route is not None
    if route is not None:
        assert np.allclose(route[-1], goal)
        assert _route_clear(route, start, held_rel, avoid)


def test_segments_clear_is_vectorised() -> None:
    a = np.array([[0.0, 0.0], [0.0, 1.0]])
    b = np.array([[1.0, 0.0], [1.0, 1.0]])
    ok = segments_clear(a, b, [box(0.4, -0.1, 0.6, 0.1)])
    assert ok.tolist() == [False, True]


def test_joint_move_into_a_box_top_is_caught() -> None:
    """A configuration with the fingers inside the milk box of start_cereal_a is never clear,
    and the joint move to the raised pose HIGH from well above the box is."""
    scene = load_scene(scenes_dir() / "tabletop" / "start_cereal_a.yaml")
    with World.from_scene(scene, seed=0) as world:
        x, y, _ = world.pose_of("milk")[:3]
        top = world.sizes["milk"][2] + world.pose_of("milk")[2]
        ik = ik_of(world)
        high = ik.solve(np.array([x, y, top + 0.3]), top_down(0.0), current=world.robot.joint_positions(CHAIN))
        assert high is not None
        world.robot.reset_joints(dict(zip(CHAIN, high.tolist(), strict=True)))
        assert joint_path_clear(world, [np.array(HIGH)], opening=0.1)
        # the check itself: a configuration inside the box is never clear
        inside = ik.solve(np.array([x, y, top - 0.05]), top_down(0.0), current=high)
        assert inside is not None
        assert not joint_path_clear(world, [inside], opening=0.1)


def test_obstacles_are_the_objects_taller_than_the_carried_bottom() -> None:
    scene = load_scene(scenes_dir() / "tabletop" / "start_cereal_a.yaml")
    with World.from_scene(scene, seed=0) as world:
        tall = obstacles(world, 0.90, {"cereal"})   # milk 0.94 top; bowl, spoon, tray low
        assert len(tall) == 1 and tall[0].contains(shapely.Point(*world.pose_of("milk")[:2]))
        assert len(obstacles(world, 0.70, {"cereal"})) == len(world.scene.objects) - 1
