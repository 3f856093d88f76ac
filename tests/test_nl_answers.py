"""Answers are sentences with the belief behind them (language issue, section 3)."""

from __future__ import annotations

import re
from pathlib import Path

from srp_kb.kb import KnowledgeBase
from srp_kb.paths import scenes_dir
from srp_kb.tasks.demo import WORLD, remember_visits


def test_where_answers_with_probabilities(cli, tmp_path: Path) -> None:
    kb_path = tmp_path / "kb"
    kb = KnowledgeBase.embedded(kb_path)
    try:
        remember_visits(kb, scenes_dir() / WORLD, seed=1)
    finally:
        kb.close()
    res = cli("--kb", kb_path, "ask", "where's the coke?", "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["intent"] == "where" and out["args"] == {"object": "Coke"}
    assert re.match(r"The coke is most likely (in|on|next to) the .+ \(p = 0\.\d\d\)", out["reply"])
    ps = [p for *_, p in out["result"]["places"]]
    assert ps == sorted(ps, reverse=True) and 0 < sum(ps) <= 1.0 + 1e-6


def test_what_is_on_with_an_empty_kb_is_a_clear_error(cli) -> None:
    res = cli("ask", "what is on the table")
    assert res.code == 2 and "unknown object 'table'" in res.err


def test_put_needs_a_scene(cli) -> None:
    res = cli("ask", "put the cup on the tray")
    assert res.code == 2 and "--scene" in res.err
