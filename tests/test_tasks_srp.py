"""srp plan / teach / do through the CLI: errors, PDDL output, one closed-loop run in pybullet."""

from __future__ import annotations

from pathlib import Path

import pytest

HEAD = "srp_scene: 1\nname: {name}\nkind: tabletop\nrobot: {{pose: [0.0, 0.0, 0.0]}}\nobjects:\n"
TABLE = "  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}\n"
TRAY = "  - {id: tray, class: Tray, on: table, at: [0.0, 0.22]}\n"


def _scene(tmp: Path, name: str, body: str) -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(HEAD.format(name=name) + body)
    return path


@pytest.fixture
def tray_scenes(tmp_path: Path) -> dict[str, Path]:
    return {
        "goal": _scene(tmp_path, "t_goal", TABLE + TRAY + "  - {id: coke, class: Coke, on: tray, at: [0.05, 0.0]}\n"),
        "start": _scene(tmp_path, "t_start", TABLE + TRAY + "  - {id: coke, class: Coke, on: table, at: [0.3, 0.25]}\n"),
        "spoon_goal": _scene(tmp_path, "t_spoon", TABLE + TRAY + "  - {id: spoon, class: Spoon, on: tray}\n"),
        "stacked": _scene(tmp_path, "t_stacked", "  - {id: counter, class: Counter, pose: [1.5, 0, 0, 0, 0, 0]}\n"
                          "  - {id: table, class: Table, on: counter, size: [0.5, 0.4, 0.3]}\n"),
        "apart": _scene(tmp_path, "t_apart", "  - {id: counter, class: Counter, pose: [1.5, 0, 0, 0, 0, 0]}\n"
                        "  - {id: table, class: Table, pose: [4, 0, 0, 0, 0, 0], size: [0.5, 0.4, 0.3]}\n"),
    }


def test_plan_solves_and_writes_pddl(cli, tray_scenes, tmp_path: Path) -> None:
    res = cli("plan", tray_scenes["start"], tray_scenes["goal"], "--pddl-out", tmp_path / "pddl", "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["status"] == "solved" and out["planner"] == "fast-downward-opt"   # plan's default: optimal (docs/cli.md)
    assert out["plan"] == [{"action": "pick", "args": ["coke", "table"]},
                           {"action": "place_on", "args": ["coke", "tray"]}]
    assert (tmp_path / "pddl" / "domain.pddl").is_file() and (tmp_path / "pddl" / "problem.pddl").is_file()


def test_plan_missing_object_exits_2_naming_it(cli, tray_scenes) -> None:
    res = cli("plan", tray_scenes["start"], tray_scenes["spoon_goal"], "--json")
    assert res.code == 2
    assert "error:" in res.err and "Spoon" in res.err and "Traceback" not in res.err


def test_plan_unsolvable_exits_1(cli, tray_scenes) -> None:
    res = cli("plan", tray_scenes["apart"], tray_scenes["stacked"], "--json")
    assert res.code == 1
    assert res.json()["status"] == "unsolvable" and res.json()["plan"] == []


def test_plan_unknown_planner_exits_2(cli, tray_scenes) -> None:
    res = cli("plan", tray_scenes["start"], tray_scenes["goal"], "--planner", "fastdownward")
    assert res.code == 2 and "fast-downward" in res.err and "bfs" in res.err


def test_do_unknown_task_exits_2(cli, tray_scenes) -> None:
    res = cli("do", "nosuchtask", "--scene", tray_scenes["start"], "--oracle", "--json")
    assert res.code == 2 and "unknown task 'nosuchtask'" in res.err


def test_teach_then_do_closed_loop(cli, tray_scenes) -> None:
    res = cli("teach", tray_scenes["goal"], "--task", "coke_tray", "--oracle", "--json")
    assert res.code == 0, res.err
    taught = res.json()
    assert taught["perception"] == "oracle"
    assert ["on", "coke", "tray"] in taught["goal"]
    res = cli("do", "coke_tray", "--scene", tray_scenes["start"], "--oracle", "--json")
    out = res.json()
    assert res.code == (0 if out["success"] else 1)
    assert out["success"], out
    assert ["on", "coke", "tray"] in out["satisfied"] and out["violated"] == []
    assert out["executed"] >= 2 and out["sim_time_s"] > 0
    assert set(out) >= {"task", "success", "goal", "satisfied", "violated", "plan", "executed", "replans",
                        "perception", "sim_time_s"}
    # the memories filled up: teach and every observation step of do recorded relations
    kb_out = cli("kb", "tasks", "--json")
    assert "coke_tray" in kb_out.out
    from srp_kb.kb import KnowledgeBase
    from srp_kb.paths import default_kb_path

    with KnowledgeBase.embedded(default_kb_path()) as kb:
        counts = kb.relation_counts("coke", "tray")
        assert counts.get("On", 0) >= 2          # goal scene, and after the place in do
        assert kb.relation_counts("tray", "coke").get("Support", 0) >= 2
