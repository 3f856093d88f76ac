"""`srp bench digest --generated N`: rows compare the taught goal with the settled world's
graph (from teach's comparison), name the relations that differ, and count the exact ones."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.bench import digest as bench_digest
from srp_kb.bench import tray_digest
from srp_kb.bench.base import BenchOptions, no_progress
from srp_kb.scene.generate import write_task
from srp_kb.scene.graph import scene_graph
from srp_kb.scene.loader import load_scene

IDS = ("a", "b", "c", "tray", "table")
relation = st.tuples(st.sampled_from(("on", "in", "near")), st.sampled_from(IDS), st.sampled_from(IDS))


def _fake_teach(taught: set, truth: set) -> Any:
    def teach(kb: Any, goal: Path, task: str, oracle: bool = True, seed: int = 0, **_: Any) -> dict[str, Any]:
        assert oracle is False      # the measurement is of DIGEST perception
        return {"goal": [list(r) for r in sorted(taught)],
                "comparison": {"matched": [list(r) for r in sorted(taught & truth)],
                               "extra": [list(r) for r in sorted(taught - truth)],
                               "missing": [list(r) for r in sorted(truth - taught)],
                               "equal": taught == truth, "missed": []},
                "warnings": []}
    return teach


@given(st.sets(relation, max_size=6), st.sets(relation, max_size=6), st.sets(relation, max_size=6))
@settings(max_examples=60, deadline=None)
def test_row_compares_taught_goal_with_settled_graph(taught: set, truth: set, file_goal: set) -> None:
    row = tray_digest.compare_taught(_fake_teach(taught, truth)(None, Path("g"), "t", oracle=False), file_goal)
    assert row["exact"] == (taught == truth)
    assert row["file_exact"] == (taught == file_goal) and row["settled_ok"] == (truth == file_goal)
    assert row["taught_relations"] == len(taught)
    for r, a, b in taught - truth:
        assert f"{r}({a}, {b})" in row["extra"]
    for r, a, b in truth - taught:
        assert f"{r}({a}, {b})" in row["missing"]
    assert (row["extra"] == "") == (taught <= truth) and (row["missing"] == "") == (truth <= taught)


def test_teach_row_runs_digest_teach_on_the_goal_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    goal, _ = write_task(tmp_path, 0, 0)
    file_goal = {tuple(r) for r in scene_graph(load_scene(goal)).relations}
    monkeypatch.setattr("srp_kb.tasks.srp.teach", _fake_teach(file_goal, file_goal))
    row = tray_digest.teach_row(goal, 0)
    assert row["exact"] and row["file_exact"] and row["goal_relations"] == len(file_goal)


def test_bench_digest_generated_runs_the_teach_measurement(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[Path] = []

    def row(goal: Path, seed: int) -> dict[str, Any]:
        calls.append(goal)
        return {"experiment": goal.stem, "exact": len(calls) != 2, "file_exact": True, "teach_cpu_s": 1.0}

    monkeypatch.setattr(tray_digest, "teach_row", row)
    result = bench_digest.run(BenchOptions(generated=3, seed=4), no_progress)
    assert [p.stem for p in calls] == ["goal_0", "goal_1", "goal_2"]
    assert "2/3" in result.notes[0] and "67%" in result.notes[0]
