"""Scenes that do not rest as written are reported; teach refuses them unless told; a
success without actions only where the start already holds the goal."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from srp_kb.errors import InputError
from srp_kb.kb import KnowledgeBase
from srp_kb.scene.generate import generate_task
from srp_kb.scene.loader import load_scene
from srp_kb.sim.world import World
from srp_kb.tasks.srp import do, teach

FLOATING = """srp_scene: 1
name: floating_cup
kind: tabletop
objects:
  - {id: table, class: Table, pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: tray, class: Tray, on: table, size: [0.45, 0.35, 0.04]}
  - {id: cup, class: Cup, pose: [0.0, 0.0, 0.78, 0.0, 0.0, 0.0]}
"""

AT_ORIGIN = """srp_scene: 1
name: no_robot
kind: tabletop
objects:
  - {id: table, class: Table, pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: tray, class: Tray, on: table, at: [0.0, -0.2], size: [0.45, 0.35, 0.04]}
  - {id: plate, class: Plate, on: tray, at: [-0.08, 0.0]}
  - {id: cup, class: Cup, on: plate}
  - {id: bowl, class: Bowl, on: tray, at: [0.12, 0.02]}
  - {id: spoon, class: Spoon, in: bowl}
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def test_settling_is_named(tmp_path: Path) -> None:
    scene = load_scene(_write(tmp_path, "floating", FLOATING))
    with World.from_scene(scene) as world:
        assert world.settled_differs()
        assert any("'cup'" in w and "moved" in w for w in world.settle_warnings)
        assert any("on(cup, tray)" in w for w in world.settle_warnings)


def test_teach_refuses_an_unsettled_scene(tmp_path: Path) -> None:
    path = _write(tmp_path, "floating", FLOATING)
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        with pytest.raises(InputError) as err:
            teach(kb, path, "floating", oracle=True)
        assert "--accept-settled" in str(err.value)
        assert "floating" not in kb.tasks()
        out = teach(kb, path, "floating", oracle=True, accept_settled=True)
    assert ["on", "cup", "tray"] in out["goal"]
    assert out["warnings"]


def test_cli_teach_exit_2_without_accept_settled(tmp_path: Path) -> None:
    path = _write(tmp_path, "floating", FLOATING)
    proc = subprocess.run([sys.executable, "-m", "cli", "--kb", str(tmp_path / "kb"), "teach", str(path),
                           "--task", "floating", "--oracle"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "error:" in proc.stderr and "Traceback" not in proc.stderr


def test_no_robot_teaches_every_relation_and_do_from_goal_needs_no_action(tmp_path: Path) -> None:
    path = _write(tmp_path, "origin", AT_ORIGIN)
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        out = teach(kb, path, "origin", oracle=True)
        assert out["warnings"] == []
        assert {("on", "tray", "table"), ("on", "plate", "tray"), ("on", "cup", "plate"), ("on", "bowl", "tray"),
                ("in", "spoon", "bowl")} <= {tuple(g) for g in out["goal"]}
        done = do(kb, "origin", path, oracle=True)
    assert done["success"] and done["executed"] == 0


@pytest.mark.parametrize("seed", [21])
def test_generated_teach_stores_the_settled_graph(tmp_path: Path, seed: int) -> None:
    goal, _ = generate_task(np.random.default_rng(seed))
    path = tmp_path / "goal.yaml"
    with path.open("w") as fh:
        YAML(typ="safe", pure=True).dump(goal, fh)
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        out = teach(kb, path, "gen", oracle=True)
    assert out["warnings"] == []
    from srp_kb.scene.graph import scene_graph

    expected = [list(r) for r in scene_graph(load_scene(path)).relations]
    assert out["goal"] == expected
