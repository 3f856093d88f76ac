"""`srp run SCRIPT.yaml` and `srp shell` (fed from a pipe)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from srp_kb.paths import scenes_dir

GOAL = scenes_dir() / "tabletop" / "goal_breakfast.yaml"


def _script(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "script.yaml"
    path.write_text(body)
    return path


def test_run_script_all_steps(cli, tmp_path: Path) -> None:
    script = _script(tmp_path, f"""
srp_script: 1
steps:
  - graph: {{scene: {GOAL}}}
  - ask: "where is the remote?"
  - "ask 'put the cup on the tray' --dry-run"
  - kb: {{query: "ASK {{ ?s ?p ?o }}"}}
""".replace('"where is the remote?"', '{text: "where is the remote?", dry_run: true}'))
    res = cli("run", script, "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["ok"] is True and len(out["steps"]) == 4
    assert out["steps"][0]["output"]["scene"] == "tray_goal_breakfast"
    assert out["steps"][1]["output"]["intent"] == "where"


def test_run_stops_at_the_first_failing_step(cli, tmp_path: Path) -> None:
    script = _script(tmp_path, f"""
steps:
  - graph: {{scene: {GOAL}}}
  - graph: {{scene: no_such_scene.yaml}}
  - graph: {{scene: {GOAL}}}
""")
    res = cli("run", script)
    assert res.code == 2
    assert "step 2 of 3 failed" in res.err
    assert "Traceback" not in res.err


@pytest.mark.parametrize("body", ["", "steps: 3", "steps: [{frobnicate: {}}]", ": : :"])
def test_bad_scripts_are_exit_2(cli, tmp_path: Path, body: str) -> None:
    res = cli("run", _script(tmp_path, body))
    assert res.code == 2 and res.err.startswith("error:")


def test_shell_reads_requests_until_quit(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("help\nfind the zqxv\n\nwhat is on the table\nquit\nhelp\n"))
    res = cli("shell")
    assert res.code == 0
    assert "find the coke" in res.out            # the help text
    assert "unknown object 'zqxv'" in res.err    # an error does not end the session
    assert res.out.count("You can ask me") == 1  # nothing after 'quit'


def test_shell_ends_on_end_of_input(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("help\n"))
    assert cli("shell").code == 0
