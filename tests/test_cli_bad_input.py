"""Every command, given bad input, ends in `error:` lines on stderr and exit 2 (never a
traceback); with --json the error is also one JSON object on stdout (CONTRACT section 5)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

BAD_YAML = "srp_scene: 1\nname: x\nkind: tabletop\nobjects: [{id: a, class: Frobnicator, pose: [0,0,0,0,0,0]}]\n"


def _files(tmp: Path) -> dict[str, str]:
    (tmp / "bad.yaml").write_text(BAD_YAML)
    (tmp / "notyaml.yaml").write_text(": : :\n\t-")
    (tmp / "bad.ttl").write_text("@prefix x: <y> . x:a x:b")
    (tmp / "script.yaml").write_text("steps: [{frobnicate: {}}]\n")
    (tmp / "folder").mkdir(exist_ok=True)
    return {k: str(tmp / k) for k in ("bad.yaml", "notyaml.yaml", "bad.ttl", "script.yaml", "folder")}


CASES = [
    ["no-such-command"],
    ["--seed", "-1", "graph", "lounge", "--sample"],
    ["--seed", "abc", "graph", "lounge"],
    ["graph", "kitchen"],
    ["graph", "{bad.yaml}"],
    ["graph", "{notyaml.yaml}"],
    ["graph", "{folder}"],
    ["graph", "no/such/file.yaml"],
    ["plan", "start_breakfast_a", "nosuch"],
    ["plan", "start_breakfast_a", "goal_breakfast", "--planner", "best"],
    ["plan", "start_breakfast_a", "goal_breakfast", "--timeout", "0"],
    ["teach", "nosuch", "--task", "t"],
    ["teach", "lounge", "--task", "t"],
    ["teach", "goal_breakfast"],
    ["do", "breakfast", "--scene", "nosuch"],
    ["do", "never-taught", "--scene", "start_breakfast_a"],
    ["do", "breakfast", "--scene", "start_breakfast_a", "--planner", "best"],
    ["do", "breakfast", "--scene", "lounge"],
    ["--seed", "-5", "find", "coke", "--world", "lounge"],
    ["find", "coke", "--world", "kitchen"],
    ["find", "coke", "--world", "lounge", "--strategy", "best"],
    ["find", "coke", "--world", "lounge", "--prior", "psychic"],
    ["find", "coke", "--world", "lounge", "--env", "moon"],
    ["find", "coke", "--world", "lounge", "--budget", "0"],
    ["find", "coke", "--world", "goal_breakfast"],
    ["find", "zqxv", "--world", "lounge"],
    ["map"],
    ["map", "--world", "kitchen"],
    ["map", "--world", "lounge", "--visits", "0"],
    ["map", "--world", "goal_breakfast"],
    ["--json", "map", "--visits", "x", "--world", "lounge"],
    ["ask", ""],
    ["ask", "frobnicate the wug"],
    ["ask", "find the coke", "--world", "kitchen"],
    ["ask", "put the cup on the tray", "--scene", "nosuch"],
    ["ask", "x" * 400],
    ["shell", "--world", "kitchen"],
    ["run", "nosuch.yaml"],
    ["run", "{script.yaml}"],
    ["kb", "query", "INSERT DATA { <a:a> <a:b> <a:c> }"],
    ["kb", "query", "SELECT garbage"],
    ["kb", "show", "nosuch_thing"],
    ["kb", "import", "nosuch.ttl"],
    ["kb", "import", "{bad.ttl}"],
    ["kb", "frobnicate"],
    ["bench", "nosuch"],
    ["bench", "kb", "--env", "moon"],
    ["bench", "kb", "--sensor", "x-ray"],
    ["sim", "show", "nosuch", "--out", "x.png"],
    ["demo", "--bogus"],
]


@pytest.mark.parametrize("argv", CASES, ids=[" ".join(c)[:50] for c in CASES])
def test_bad_input_is_one_error_and_exit_2(cli, tmp_path: Path, argv: list[str]) -> None:
    files = _files(tmp_path)
    args = [files[a[1:-1]] if a.startswith("{") and a.endswith("}") and a[1:-1] in files else a for a in argv]
    res = cli("--json", *args)           # (the plain run differs only in leaving stdout empty)
    assert res.code == 2, (res.code, res.err)
    assert res.err.strip().splitlines()[-1].startswith("error:"), res.err
    assert all(line.startswith(("error:", "new KB created")) for line in res.err.strip().splitlines()), res.err
    assert "Traceback" not in res.err + res.out
    payload = json.loads(res.out.strip().splitlines()[-1])
    assert payload["exit_code"] == 2 and payload["error"]
    assert payload["error"].splitlines()[0] in res.err


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(word=st.text(min_size=1, max_size=30).filter(lambda w: w.strip() and "\x00" not in w))
def test_any_unknown_scene_word_is_exit_2(cli, word: str) -> None:
    """A world or scene argument that names no file and no shipped scene: exit 2, never a traceback."""
    from srp_kb.paths import resolve_scene

    try:
        resolve_scene(word)
        return                      # (a word that happens to name a file or a shipped scene)
    except Exception:  # noqa: BLE001
        pass
    res = cli("graph", "--", word) if word.startswith("-") else cli("graph", word)
    assert res.code == 2 and "Traceback" not in res.err
    assert res.err.startswith("error:")


def test_plain_errors_leave_stdout_empty(cli) -> None:
    res = cli("graph", "kitchen")
    assert res.code == 2 and res.out == "" and res.err.startswith("error: unknown scene 'kitchen'")
