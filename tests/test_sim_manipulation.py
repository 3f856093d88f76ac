"""Pick and place with the simulated Fetch, checked against the ground-truth scene graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from srp_kb.errors import InputError
from srp_kb.paths import scenes_dir
from srp_kb.scene.loader import load_scene
from srp_kb.sim import arm, manipulation
from srp_kb.sim.faults import FaultInjection, after_primitive, should_slip
from srp_kb.sim.grasps import grasp_frame
from srp_kb.sim.world import World

BREAKFAST = scenes_dir() / "tabletop" / "start_breakfast_a.yaml"
BOX_SCENE = """\
srp_scene: 1
name: coke_and_box
kind: tabletop
robot: {pose: [0.0, 0.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}
  - {id: box, class: Box, on: table, at: [0.05, 0.2]}
  - {id: coke, class: Coke, on: table, at: [-0.3, 0.3]}
"""


def _world(path: Path = BREAKFAST, **kw) -> World:
    return World.from_scene(load_scene(path), seed=3, **kw)


def _position(world: World, oid: str) -> np.ndarray:
    return np.array(world.pose_of(oid)[:3])


def test_cup_from_table_onto_tray() -> None:
    with _world() as world:
        assert world.scene_graph().holds("on", "cup", "table")
        t0 = world.clock.t
        picked = manipulation.pick(world, "cup")
        assert picked.ok, picked.reason
        assert world.held == "cup"
        assert _position(world, "cup")[2] > 0.74 + 0.1  # lifted off the table
        placed = manipulation.place(world, "cup", "on", "tray")
        assert placed.ok, placed.reason
        graph = world.scene_graph()
        assert graph.holds("on", "cup", "tray")
        assert graph.holds("on", "tray", "table")  # the tray was not disturbed
        assert world.held is None
        assert world.clock.t - t0 == pytest.approx(picked.duration + placed.duration, abs=1e-6)
        assert world.clock.spent["arm"] > 2.0
        assert world.primitives_done == 2


def test_coke_into_box(tmp_path: Path) -> None:
    path = tmp_path / "box.yaml"
    path.write_text(BOX_SCENE)
    with _world(path) as world:
        assert manipulation.pick(world, "coke").ok
        placed = manipulation.place(world, "coke", "in", "box")
        assert placed.ok, placed.reason
        assert world.scene_graph().holds("in", "coke", "box")


def test_object_does_not_move_with_the_gripper_before_the_grasp() -> None:
    """The gripper goes down around the cup and up again without closing: the cup stays."""
    with _world() as world:
        cup0 = _position(world, "cup")
        frame = grasp_frame(world, "cup")
        arm.unstow(world)
        cfg = manipulation.GraspConfig()
        top = cup0[2] + world.sizes["cup"][2]
        plan = manipulation._plan_grasp(world, frame, top - cfg.below_top, cfg, obj_id="cup")
        assert plan is not None
        path, quat, opening = plan
        arm.move_gripper(world, opening)
        assert manipulation._run(world, path)
        grip, _ = world.robot.link_pose("gripper_link")
        assert np.linalg.norm(grip[:2] - cup0[:2]) < 0.01  # the pads are around the cup
        manipulation._retreat(world, quat, grip[2] + 0.15)
        world.step(60)
        up, _ = world.robot.link_pose("gripper_link")
        assert up[2] > grip[2] + 0.1
        cup = _position(world, "cup")
        assert abs(cup[2] - cup0[2]) < 0.002  # not lifted ...
        assert np.linalg.norm(cup[:2] - cup0[:2]) < 0.01  # ... nor dragged (a brush at most)
        assert world.held is None and world.grasp_constraint is None


def test_expected_failures_do_not_raise() -> None:
    with _world() as world:
        res = manipulation.pick(world, "table")
        assert not res.ok and "furniture" in res.reason
        res = manipulation.pick(world, "tray")
        assert not res.ok and "wider" in res.reason
        res = manipulation.place(world, "cup", "on", "tray")
        assert not res.ok and "not holding" in res.reason
        assert manipulation.pick(world, "spoon").ok
        res = manipulation.pick(world, "cup")
        assert not res.ok and "already holding" in res.reason
        res = manipulation.place(world, "spoon", "in", "tray")
        assert not res.ok and "not a container" in res.reason
        with pytest.raises(InputError):
            manipulation.place(world, "spoon", "under", "tray")
        with pytest.raises(InputError, match="did you mean"):
            manipulation.pick(world, "cupp")


def test_slip_fault_drops_the_first_grasp() -> None:
    with _world(faults=FaultInjection(slip_first_grasp=True)) as world:
        first = manipulation.pick(world, "cup")
        assert not first.ok and "slipped" in first.reason
        assert world.held is None
        assert world.scene_graph().supporter["cup"] == "table"  # fell back onto the table
        assert world.grasps == 1 and world.primitives_done == 0  # a failed pick does not count
        world.grasps = 2  # as during the next grasp: only the first one slips
        assert not should_slip(world)


def test_knock_off_is_a_physical_push_after_the_nth_primitive() -> None:
    with _world(scenes_dir() / "tabletop" / "goal_breakfast.yaml",
                faults=FaultInjection(knock_off_after_action=2)) as world:
        before = {s.id: s.pose for s in world.object_states()}
        on_tray = sorted(a for rel, a, b in world.scene_graph().relations if b == "tray")
        assert on_tray
        assert after_primitive(world) is None  # the first completed primitive: nothing yet
        victim = after_primitive(world)         # the second: one object goes off the tray
        assert victim in on_tray
        graph = world.scene_graph()
        assert graph.supporter[victim] != "tray"
        assert after_primitive(world) is None  # once only
        moved = np.linalg.norm(np.subtract(world.pose_of(victim)[:2], before[victim][:2]))
        assert moved > 0.05


@pytest.mark.slow
def test_knock_off_fault_pushes_an_object_off_the_tray() -> None:
    with _world(faults=FaultInjection(knock_off_after_action=2)) as world:
        assert manipulation.pick(world, "cup").ok
        placed = manipulation.place(world, "cup", "on", "tray")
        assert placed.ok  # the place itself succeeded ...
        graph = world.scene_graph()
        assert not graph.holds("on", "cup", "tray")  # ... then the cup was pushed off
        assert graph.holds("on", "tray", "table")


@pytest.mark.slow
@pytest.mark.parametrize("task", ["breakfast", "cereal", "coffee", "dinner", "snack"])
def test_tray_tasks_by_direct_pick_and_place(task: str) -> None:
    """Each shipped start scene, goal relations done one by one (supporters first): most hold.

    Measured: 42 of 44 goal on/in relations over the ten starts (the misses are spoons boxed
    in by taller neighbours, where the palm has no room; the planner's order avoids them)."""
    from srp_kb.scene.graph import scene_graph

    goal = scene_graph(load_scene(scenes_dir() / "tabletop" / f"goal_{task}.yaml"))

    def depth(a: str) -> int:
        s = goal.supporter.get(a)
        return 0 if s in (None, "table", "tray") else 1 + depth(s)

    held = total = 0
    for variant in "ab":
        with _world(scenes_dir() / "tabletop" / f"start_{task}_{variant}.yaml") as world:
            todo = sorted(((r, a, b) for r, a, b in goal.relations if r in ("on", "in")),
                          key=lambda rel: depth(rel[1]))
            for r, a, b in todo:
                if world.scene_graph().holds(r, a, b):
                    continue
                if world.held is None and manipulation.pick(world, a).ok:
                    manipulation.place(world, a, r, b)
            final = world.scene_graph()
            held += sum(final.holds(*rel) for rel in todo)
            total += len(todo)
    assert held >= total - 1


LONG_TABLE = """\
srp_scene: 1
name: long_table
kind: tabletop
robot: {pose: [0.0, -0.6, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963], size: [1.8, 0.8, 0.74]}
  - {id: cup, class: Cup, on: table, at: [0.75, 0.28]}
  - {id: tray, class: Tray, on: table, at: [-0.6, 0.22], size: [0.4, 0.3, 0.05]}
"""


def test_base_drives_along_the_table_to_reach(tmp_path: Path) -> None:
    """The cup lies 1.35 m along the table from the robot: pick drives the base to it (along
    a path, the clock charging travel), place drives back to the tray."""
    path = tmp_path / "long.yaml"
    path.write_text(LONG_TABLE)
    with _world(path) as world:
        start = np.array(world.robot.base_pose()[:2])
        travel0 = world.clock.spent["travel"]
        res = manipulation.pick(world, "cup")
        assert res.ok, res.reason
        moved = np.array(world.robot.base_pose()[:2])
        assert np.linalg.norm(moved - start) > 0.5
        assert np.linalg.norm(moved - _position(world, "cup")[:2]) < 0.9
        assert world.clock.spent["travel"] > travel0 + 0.5   # driven at 1 m/s
        res = manipulation.place(world, "cup", "on", "tray")
        assert res.ok, res.reason
        assert world.scene_graph().holds("on", "cup", "tray")

