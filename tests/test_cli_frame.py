from __future__ import annotations

from cli.argv import normalize_global_options


def test_global_options_move_to_front() -> None:
    argv = ["graph", "a.yaml", "--json", "--seed", "3", "--kb=/tmp/x"]
    assert normalize_global_options(argv) == ["--json", "--seed", "3", "--kb=/tmp/x", "graph", "a.yaml"]


def test_unknown_command_is_exit_2(cli) -> None:
    res = cli("no-such-command")
    assert res.code == 2
    assert res.err.startswith("error:")
    assert "Traceback" not in res.err


def test_help_exits_0(cli) -> None:
    assert cli("--help").code == 0
