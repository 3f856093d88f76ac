"""One surface for every command (issue 12): scene/world names or paths relative to the current
folder, choices listed on a wrong one, flags shown as flags, defaults documented, KB safety
(--replace, the demo's own KB, "new KB created"), bench figures into runs/ unless --docs."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.paths import resolve_scene, scenes_dir, shipped_scenes

GOAL = scenes_dir() / "tabletop" / "goal_breakfast.yaml"


# -- scene and world arguments -------------------------------------------------------------
def test_shipped_names_resolve_to_their_files() -> None:
    assert resolve_scene("lounge", "building") == scenes_dir() / "building" / "lounge.yaml"
    assert resolve_scene("apartment") == scenes_dir() / "building" / "apartment.yaml"
    assert resolve_scene("goal_breakfast", "tabletop") == GOAL
    assert resolve_scene("tabletop/goal_breakfast") == GOAL
    assert resolve_scene("goal_breakfast.yaml") == GOAL
    assert resolve_scene("scenes/tabletop/goal_breakfast.yaml").resolve() == GOAL.resolve()


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(sorted(shipped_scenes())))
def test_every_shipped_name_resolves(name: str) -> None:
    assert resolve_scene(name).stem == name


def test_relative_paths_are_taken_from_the_current_folder(cli, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "sub").mkdir()
    shutil.copyfile(GOAL, tmp_path / "sub" / "mine.yaml")
    monkeypatch.chdir(tmp_path)
    res = cli("graph", "sub/mine.yaml", "--json")
    assert res.code == 0, res.err
    assert res.json()["scene"] == "tray_goal_breakfast"
    # a repository-relative path also works away from the checkout
    assert cli("graph", "scenes/building/lounge.yaml", "--json").code == 0
    assert cli("graph", "lounge", "--json").json()["scene"] == "lounge"


def test_a_wrong_world_lists_the_shipped_ones(cli) -> None:
    res = cli("find", "coke", "--world", "kitchen")
    assert res.code == 2 and "apartment" in res.err and "lounge" in res.err


@pytest.mark.parametrize("argv, words", [
    (["find", "coke", "--world", "lounge", "--strategy", "best"], ["ihs", "ids", "uds", "direct"]),
    (["find", "coke", "--world", "lounge", "--prior", "x"], ["known-static", "known-dynamic", "unknown"]),
    (["plan", "start_breakfast_a", "goal_breakfast", "--planner", "best"], ["fast-downward-opt", "bfs"]),
    (["do", "t", "--scene", "start_breakfast_a", "--planner", "best"], ["auto", "pyperplan"]),
])
def test_a_wrong_choice_lists_the_valid_ones(cli, argv: list[str], words: list[str]) -> None:
    res = cli(*argv)
    assert res.code == 2
    for w in words:
        assert w in res.err


def _capture(monkeypatch: pytest.MonkeyPatch, target: str, result: object) -> list:
    calls: list = []

    def fake(*args: object, **kwargs: object) -> object:
        calls.append((args, kwargs))
        return result

    monkeypatch.setattr(target, fake)
    return calls


def test_teach_do_find_map_take_shipped_names(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    """The commands hand the resolved file on (the expensive work is replaced here)."""
    teach = _capture(monkeypatch, "srp_kb.tasks.srp.teach", {"task": "t", "goal": [], "objects": [],
                                                               "perception": "oracle"})
    assert cli("teach", "goal_breakfast", "--task", "t", "--oracle", "--json").code == 0
    assert Path(teach[0][0][1]) == GOAL

    from srp_kb.kb import KnowledgeBase, TaskRecord
    from srp_kb.paths import default_kb_path

    with KnowledgeBase.embedded(default_kb_path()) as kb:
        kb.save_task(TaskRecord("t", [("on", "cup", "tray")]))
    do = _capture(monkeypatch, "srp_kb.tasks.srp.do", {"success": True, "satisfied": [], "goal": [], "violated": [],
                                                        "executed": 0, "replans": 0, "sim_time_s": 0.0,
                                                        "perception": "oracle"})
    assert cli("do", "t", "--scene", "start_breakfast_a", "--oracle", "--json").code == 0
    assert Path(do[0][0][2]).stem == "start_breakfast_a"
    assert do[0][1]["config"].optimal_up_to > 0            # --planner auto: optimal first

    assert cli("do", "t", "--scene", "start_breakfast_a", "--planner", "fast-downward", "--json").code == 0
    assert do[1][1]["config"].planner == "fast-downward" and do[1][1]["config"].optimal_up_to == 0


def test_ask_takes_world_names(cli) -> None:
    res = cli("ask", "where is the coke", "--world", "apartment", "--dry-run", "--json")
    assert res.code == 0, res.err


# -- help ----------------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [[], ["teach"], ["do"], ["find"], ["map"], ["ask"], ["shell"], ["run"],
                                  ["graph"], ["plan"], ["demo"], ["bench", "kb"], ["kb", "query"]])
def test_help_shows_flags_as_flags(cli, argv: list[str]) -> None:
    res = cli(*argv, "--help")
    assert res.code == 0
    assert "<bool>" not in res.out and "BOOLEAN" not in res.out


def test_help_names_the_real_options_and_defaults(cli) -> None:
    assert "--task NAME" in cli("teach", "--help").out
    out = "".join(cli("do", "--help").out.split())
    assert "auto(thedefault):fast-downward-optforupto10movableobjects,elsefast-downward" in out
    assert "[default: fast-downward-opt]" in " ".join(cli("plan", "--help").out.split())
    assert "[required]" in cli("map", "--help").out


def test_cli_choice_lists_match_the_library() -> None:
    from cli.commands import find, plan
    from srp_kb.planning import PLANNERS
    from srp_kb.tasks.search_setup import PRIORS, STRATEGIES

    assert tuple(PLANNERS) == plan.PLANNER_NAMES
    assert STRATEGIES == find.STRATEGIES and PRIORS == find.PRIORS


# -- KB safety -----------------------------------------------------------------------------
def test_reteach_needs_replace(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    from srp_kb.kb import KnowledgeBase, TaskRecord
    from srp_kb.paths import default_kb_path

    with KnowledgeBase.embedded(default_kb_path()) as kb:
        kb.save_task(TaskRecord("breakfast", [("on", "cup", "tray")]))
    res = cli("teach", "goal_breakfast", "--task", "breakfast", "--oracle")
    assert res.code == 2 and "--replace" in res.err and "exists" in res.err
    calls = _capture(monkeypatch, "srp_kb.tasks.srp.teach", {"task": "breakfast", "goal": [], "objects": [],
                                                               "perception": "oracle"})
    assert cli("teach", "goal_breakfast", "--task", "breakfast", "--oracle", "--replace", "--json").code == 0
    assert len(calls) == 1


def test_a_new_kb_folder_is_announced_once(cli, tmp_path: Path) -> None:
    first = cli("--kb", tmp_path / "typo_kb", "kb", "tasks")
    assert first.code == 0 and f"new KB created at {tmp_path / 'typo_kb'}" in first.err
    again = cli("--kb", tmp_path / "typo_kb", "kb", "tasks")
    assert "new KB created" not in again.err


def test_demo_keeps_its_own_kb(cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from srp_kb.paths import default_kb_path
    from srp_kb.tasks.demo import DemoResult

    seen: list = []

    def fake_demo(kb: object, out_dir: Path, **kwargs: object) -> DemoResult:
        kb.save_task(__import__("srp_kb.kb", fromlist=["TaskRecord"]).TaskRecord("breakfast", []))  # type: ignore[attr-defined]
        seen.append(kwargs)
        return DemoResult(teach={"task": "breakfast"}, do={"success": True}, find={"found": True})

    monkeypatch.setattr("srp_kb.tasks.demo.run_demo", fake_demo)
    res = cli("demo", "--json")
    assert res.code == 0, res.err
    assert not default_kb_path().exists()                         # the user's KB untouched
    assert (Path(tmp_path / "runs") / "demo_kb").is_dir()
    assert seen[0]["oracle"] is False                             # DIGEST for teach and do
    assert cli("demo", "--json").code == 0                        # its own KB is emptied each run
    # with --kb, a task of the same name needs --replace
    assert cli("--kb", tmp_path / "mine", "demo", "--json").code == 0
    res = cli("--kb", tmp_path / "mine", "demo", "--json")
    assert res.code == 2 and "--replace" in res.err
    assert cli("--kb", tmp_path / "mine", "demo", "--replace", "--json").code == 0


# -- bench figures -------------------------------------------------------------------------
def _fake_bench(monkeypatch: pytest.MonkeyPatch) -> None:
    from srp_kb.bench.base import BenchResult

    monkeypatch.setattr("srp_kb.bench.cli.run",
                        lambda options, progress: BenchResult("srp bench cli: command start-up", [{"a": 1.0}]))


def test_bench_writes_into_runs_unless_docs(cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _fake_bench(monkeypatch)
    checkout = tmp_path / "checkout"
    (checkout / "docs").mkdir(parents=True)
    monkeypatch.setattr("srp_kb.paths.checkout_root", lambda: checkout)
    monkeypatch.chdir(tmp_path)
    assert cli("bench", "cli", "--json").code == 0
    assert "srp bench cli" in (tmp_path / "runs" / "benchmarks.md").read_text()
    assert not (checkout / "docs" / "benchmarks.md").exists() and not (tmp_path / "docs").exists()
    assert cli("bench", "cli", "--docs", "--json").code == 0
    assert "srp bench cli" in (checkout / "docs" / "benchmarks.md").read_text()
    monkeypatch.setattr("srp_kb.paths.checkout_root", lambda: None)
    res = cli("bench", "cli", "--docs")
    assert res.code == 2 and "checkout" in res.err


# -- shell on a pipe -----------------------------------------------------------------------
def test_shell_json_on_a_pipe_is_json_lines(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("help\nfind the zqxv\nhelp\n"))
    res = cli("--json", "shell")
    assert res.code == 0
    lines = res.out.strip().splitlines()
    assert len(lines) == 3
    objs = [json.loads(line) for line in lines]                  # no prompt, no banner
    assert objs[0]["intent"] == "help" and "error" in objs[1] and objs[2]["intent"] == "help"
    assert "srp>" not in res.out + res.err


def test_shell_on_a_pipe_prints_no_prompt(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("help\n"))
    res = cli("shell")
    assert "srp>" not in res.out and "srp shell:" not in res.out


# -- progress lines ------------------------------------------------------------------------
def test_progress_line_draws_on_a_terminal_only(monkeypatch: pytest.MonkeyPatch) -> None:
    from rich.console import Console

    from cli import output

    buf = io.StringIO()
    monkeypatch.setattr(output, "err_console", Console(file=buf, force_terminal=True, width=100))
    with output.progress_line(True, "teaching") as bar:
        bar.update("stage two", 1, 2)
        bar.log("perceived 6 objects")
    assert "perceived 6 objects" in buf.getvalue()
    quiet = io.StringIO()
    monkeypatch.setattr(output, "err_console", Console(file=quiet, force_terminal=True))
    with output.progress_line(False, "json mode") as bar:
        bar.log("hidden")
    assert quiet.getvalue() == ""


def test_json_runs_print_no_progress(cli) -> None:
    res = cli("--json", "plan", "start_breakfast_a", "goal_breakfast")
    assert res.code == 0 and res.err.strip() == ""
    assert res.json()["planner"] == "fast-downward-opt"


def test_ask_does_not_overwrite_a_taught_task(cli) -> None:
    from srp_kb.kb import KnowledgeBase, TaskRecord
    from srp_kb.paths import default_kb_path

    with KnowledgeBase.embedded(default_kb_path()) as kb:
        kb.save_task(TaskRecord("breakfast", [("on", "cup", "tray")]))
    res = cli("ask", "remember this as breakfast", "--scene", "goal_breakfast", "--oracle")
    assert res.code == 2 and "--replace" in res.err
    with KnowledgeBase.embedded(default_kb_path()) as kb:
        assert kb.task("breakfast").goal == [("on", "cup", "tray")]


def test_run_oracle_reaches_teach_do_and_ask_steps(cli, tmp_path: Path) -> None:
    script = tmp_path / "s.yaml"
    script.write_text('steps:\n  - ask: {text: "find the coke", dry_run: true}\n  - graph: {scene: goal_breakfast}\n')
    res = cli("run", script, "--oracle", "--json")
    assert res.code == 0, res.err
    steps = res.json()["steps"]
    assert "--oracle" in steps[0]["argv"] and "--oracle" not in steps[1]["argv"]
    assert steps[1]["output"]["scene"] == "tray_goal_breakfast"
