"""Generated tabletop tasks and the robot's stand: the default pose never overlaps a body;
a given pose overlapping one is refused (exit 2 naming it); settled worlds keep the file's
graph."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from srp_kb.errors import SceneError
from srp_kb.scene.generate import generate_task
from srp_kb.scene.graph import scene_graph
from srp_kb.scene.loader import scene_from_dict
from srp_kb.scene.robot_pose import BASE_RADIUS, robot_clashes
from srp_kb.sim.world import World

seeds = st.integers(0, 2**31 - 1)


def _task(seed: int) -> tuple[dict, dict]:
    return generate_task(np.random.default_rng(seed))


@given(seeds)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_generated_tasks_load_and_differ(seed: int) -> None:
    goal, start = _task(seed)
    g, s = scene_from_dict(goal), scene_from_dict(start)
    assert g.robot is not None and s.robot is not None
    assert sorted(o.id for o in g.objects) == sorted(o.id for o in s.objects)
    assert scene_graph(g).relations != scene_graph(s).relations
    trays = [o for o in g.objects if o.cls == "Tray"]
    assert trays and 0.02 <= trays[0].size[2] <= 0.06
    assert 4 <= len(g.objects) - 2 <= 8


@given(seeds)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_default_robot_pose_never_overlaps_a_body(seed: int) -> None:
    goal, _ = _task(seed)
    goal.pop("robot", None)
    scene = scene_from_dict(goal)
    assert scene.robot is not None
    assert robot_clashes(scene.robot, scene.objects) == []
    # it faces the table: the table centre lies ahead within 90 degrees
    table = scene.object("table")
    heading = math.atan2(table.pose[1] - scene.robot[1], table.pose[0] - scene.robot[0])
    assert abs(math.remainder(heading - scene.robot[2], 2 * math.pi)) < math.pi / 2


@given(seeds, st.sampled_from(["table", "tray"]), st.floats(0.0, 0.15))
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_robot_overlapping_a_body_is_refused(seed: int, target: str, off: float) -> None:
    goal, _ = _task(seed)
    scene = scene_from_dict(goal)
    body = scene.object(target)
    doc = copy.deepcopy(goal)
    doc["robot"] = {"pose": [body.pose[0] + off, body.pose[1], 0.0]}
    with pytest.raises(SceneError) as err:
        scene_from_dict(doc)
    assert "robot" in str(err.value) and "overlaps object" in str(err.value)


def test_robot_clash_geometry() -> None:
    goal, _ = _task(3)
    table = scene_from_dict(goal).object("table")
    objs = [table]
    # a base touching the table's edge from outside: no clash; 2 cm into it: a clash
    yaw = table.pose[5]
    edge = table.size[1] / 2
    for d, clash in ((BASE_RADIUS + 0.001, False), (BASE_RADIUS - 0.02, True)):
        x = table.pose[0] - math.sin(yaw) * -(edge + d)
        y = table.pose[1] + math.cos(yaw) * -(edge + d)
        assert bool(robot_clashes((x, y, 0.0), objs)) is clash


@pytest.mark.parametrize("seed", [11, 12])
def test_generated_scenes_settle_to_their_graph(seed: int) -> None:
    for doc in _task(seed):
        scene = scene_from_dict(doc)
        with World.from_scene(scene, seed=0) as world:
            assert world.scene_graph().relations == scene_graph(scene).relations


def test_cli_refuses_robot_inside_the_table(tmp_path: Path) -> None:
    goal, _ = _task(5)
    table = next(o for o in goal["objects"] if o["id"] == "table")
    goal["robot"] = {"pose": [table["pose"][0], table["pose"][1], 0.0]}
    path = tmp_path / "inside.yaml"
    yaml = YAML(typ="safe", pure=True)
    with path.open("w") as fh:
        yaml.dump(goal, fh)
    proc = subprocess.run([sys.executable, "-m", "cli", "--kb", str(tmp_path / "kb"), "graph", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "error:" in proc.stderr and "'table'" in proc.stderr
    assert "Traceback" not in proc.stderr
