"""Occupancy grid, A* and the differential-drive base: never through a wall, never a hang."""

from __future__ import annotations

import math
import time

import numpy as np
import pybullet as p
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from srp_kb.sim.navigation import navigate_to
from srp_kb.sim.occupancy import GridConfig, OccupancyGrid, path_length

WALLS = [((0, 0), (6, 0)), ((6, 0), (6, 4)), ((6, 4), (0, 4)), ((0, 4), (0, 0)),
         # a dividing wall at x = 3 with a 1 m door between y = 1.5 and y = 2.5
         ((3, 0), (3, 1.5)), ((3, 2.5), (3, 4))]


def _apartment(world):
    for a, b in WALLS:
        world.add_wall(a, b)
    world.add_box("table", "Table", (1.5, 2.0, 0.0), (0.8, 1.2, 0.75))
    world.add_box("sofa", "Sofa", (4.5, 3.2, 0.0), (2.0, 0.8, 0.8))
    world.robot.set_base_pose(0.8, 0.8, 0.0)
    # the exact obstacle geometry, independent of the grid
    walls = [LineString([a, b]).buffer(0.05, cap_style="square") for a, b in WALLS]
    return walls + [box(1.1, 1.4, 1.9, 2.6), box(3.5, 2.8, 5.5, 3.6)]


def test_grid_inflates_walls_and_furniture(box_world) -> None:
    obstacles = _apartment(box_world)
    grid = OccupancyGrid.from_world(box_world)
    assert grid.resolution == 0.05 and grid.robot_radius == 0.30
    assert not grid.free(1.5, 2.0)             # in the table
    assert not grid.free(1.5, 1.15)            # 0.25 m from the table's edge
    assert grid.free(1.5, 0.95)                # 0.45 m from it
    assert not grid.free(3.0, 0.7) and grid.free(3.0, 2.0)   # wall / door
    # every free cell centre is at least the robot radius from the true geometry
    H, W = grid.shape
    ii, jj = np.nonzero(grid.free_mask)
    pts = [grid.centre(i, j) for i, j in zip(ii[::37], jj[::37], strict=True)]
    assert min(min(o.distance(Point(q)) for o in obstacles) for q in pts) >= 0.30 - 1e-6


def test_route_through_the_door_never_touches_anything(box_world) -> None:
    obstacles = _apartment(box_world)
    grid = OccupancyGrid.from_world(box_world)
    t0 = box_world.clock.t
    res = navigate_to(box_world, (5.0, 1.0, math.pi / 2), grid)
    assert res.ok, res.reason
    x, y, yaw = box_world.robot.base_pose()
    assert (x, y) == pytest.approx((5.0, 1.0), abs=1e-6) and yaw == pytest.approx(math.pi / 2, abs=1e-6)
    assert len(res.poses) > 50
    # the robot passed the door
    assert any(abs(px - 3.0) < 0.1 and 1.5 < py < 2.5 for px, py, _ in res.poses)
    for px, py, _ in res.poses:
        assert min(o.distance(Point(px, py)) for o in obstacles) >= 0.30 - 1e-6
    # and pybullet agrees: the robot's own bodies never touch a wall or the furniture
    cid = box_world.client.id
    others = [u for u in range(p.getNumBodies(physicsClientId=cid)) if u not in (0, box_world.robot.body)]
    for px, py, pyaw in res.poses[::3]:
        box_world.robot.set_base_pose(px, py, pyaw)
        for u in others:
            assert not p.getClosestPoints(box_world.robot.body, u, 0.0, physicsClientId=cid), (px, py, u)
    # distance and time: at least the straight line, time within the speed limits
    assert res.path_m >= math.dist((0.8, 0.8), (5.0, 1.0))
    assert res.path_m == pytest.approx(path_length(res.waypoints))
    assert res.duration == pytest.approx(res.path_m / 1.0 + res.turned_rad / 1.7)
    assert box_world.clock.t - t0 == pytest.approx(res.duration)
    steps = np.diff(np.array([q[:2] for q in res.poses]), axis=0)
    assert np.hypot(*steps.T).max() <= 0.05 + 1e-9


def test_unreachable_goals_fail_fast_with_a_reason(box_world) -> None:
    _apartment(box_world)
    # a closed cupboard: walls all around a 1 x 1 m cell in the right room
    for a, b in [((4.0, 0.5), (5.5, 0.5)), ((5.5, 0.5), (5.5, 2.0)), ((5.5, 2.0), (4.0, 2.0)), ((4.0, 2.0), (4.0, 0.5))]:
        box_world.add_wall(a, b)
    grid = OccupancyGrid.from_world(box_world)
    before = box_world.robot.base_pose()
    t = time.perf_counter()
    res = navigate_to(box_world, (4.75, 1.25, 0.0), grid)
    assert time.perf_counter() - t < 2.0
    assert not res.ok and "not reachable" in res.reason
    assert box_world.robot.base_pose() == pytest.approx(before)   # did not move
    res = navigate_to(box_world, (1.5, 2.0, 0.0), grid)            # inside the table
    assert not res.ok and "inside an obstacle" in res.reason and "nearest free" in res.reason
    res = navigate_to(box_world, (50.0, 50.0, 0.0), grid)          # off the map
    assert not res.ok
    res = navigate_to(box_world, (float("nan"), 0.0, 0.0), grid)
    assert not res.ok and "finite" in res.reason
    assert grid.astar((0.8, 0.8), (4.75, 1.25)) is None


def test_astar_is_shortest_on_an_open_floor(box_world) -> None:
    box_world.add_box("post", "Table", (2.0, 0.0, 0.0), (0.2, 0.2, 1.0))
    grid = OccupancyGrid.from_world(box_world)
    path = grid.astar((0.0, 0.0), (4.0, 0.0))
    assert path is not None and path[0] == (0.0, 0.0) and path[-1] == (4.0, 0.0)
    smooth = grid.smooth(path)
    assert all(grid.line_free(a, b) for a, b in zip(smooth, smooth[1:], strict=False))
    # around a 0.2 m post inflated to 0.4 m radius: a little longer than 4 m, far shorter than a detour
    assert 4.0 < path_length(smooth) < 4.3
    assert path_length(path) >= path_length(smooth) - 1e-9
    assert path_length([(0, 0), (3, 4)]) == pytest.approx(5.0) and path_length(None) == 0.0


FLAT = """\
srp_scene: 1
name: nav_flat
kind: building
objects:
  - {id: table, class: Table, pose: [1.5, 2.6, 0.0, 0.0, 0.0, 0.0]}
  - {id: cup, class: Cup, on: table}
  - {id: sofa, class: Sofa, pose: [4.6, 3.3, 0.0, 0.0, 0.0, 0.0]}
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [3, 0], [3, 4], [0, 4]]}
  - {id: lounge, class: Lounge, polygon: [[3, 0], [6, 0], [6, 4], [3, 4]]}
walls:
  - {from: [0, 0], to: [6, 0]}
  - {from: [6, 0], to: [6, 4]}
  - {from: [6, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
  - {from: [3, 0], to: [3, 1.5]}
  - {from: [3, 2.5], to: [3, 4]}
robot: {pose: [0.8, 0.8, 0.0]}
"""


def test_real_world_route_and_a_held_object_rides_along(tmp_path) -> None:
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.world import World

    path = tmp_path / "flat.yaml"
    path.write_text(FLAT)
    with World.from_scene(load_scene(path), seed=1) as world:
        cid = world.client.id
        solid = list(world.walls) + [world.bodies["table"], world.bodies["sofa"]]
        grid = OccupancyGrid.from_world(world)
        world.held = "cup"       # as if grasped: the cup must keep its place relative to the gripper
        grip0 = np.array(world.robot.link_pose("gripper_link")[0])
        cup0 = np.array(p.getBasePositionAndOrientation(world.bodies["cup"], physicsClientId=cid)[0])
        res = navigate_to(world, (5.0, 1.0, 0.0), grid)
        assert res.ok, res.reason
        for px, py, pyaw in res.poses[::4]:
            world.robot.set_base_pose(px, py, pyaw)
            for u in solid:
                assert not p.getClosestPoints(world.robot.body, u, 0.0, physicsClientId=cid), (px, py, u)
        world.robot.set_base_pose(*res.poses[-1])
        grip1 = np.array(world.robot.link_pose("gripper_link")[0])
        cup1 = np.array(p.getBasePositionAndOrientation(world.bodies["cup"], physicsClientId=cid)[0])
        assert np.linalg.norm(cup1 - grip1) == pytest.approx(np.linalg.norm(cup0 - grip0), abs=1e-6)
        assert cup1[0] > 3.0                      # it came through the door with the robot
        assert world.clock.spent["travel"] == pytest.approx(res.path_m / 1.0)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(0.5, 5.5), st.floats(0.5, 3.5), st.floats(0.1, 1.2), st.floats(0.1, 1.2)),
                min_size=0, max_size=6))
def test_astar_paths_stay_free_whatever_the_clutter(boxes) -> None:
    obstacles = [box(x - w / 2, y - h / 2, x + w / 2, y + h / 2) for x, y, w, h in boxes]
    grid = OccupancyGrid.from_obstacles(obstacles, GridConfig(margin=0.5), extra_points=[(0, 0), (6, 4)])
    start, goal = (0.0, 0.0), (6.0, 4.0)
    path = grid.astar(start, goal)
    if not (grid.free(*start) and grid.free(*goal)):
        assert path is None
        return
    assert (path is not None) == grid.reachable(start, goal)
    if path is None:
        return
    smooth = grid.smooth(path)
    for a, b in zip(smooth, smooth[1:], strict=False):
        assert grid.line_free(a, b)
        for t in np.linspace(0, 1, 20):
            q = Point(a[0] * (1 - t) + b[0] * t, a[1] * (1 - t) + b[1] * t)
            assert all(o.distance(q) >= 0.30 - 1e-6 for o in obstacles)
    assert path_length(smooth) >= math.dist(start, goal) - 1e-9
