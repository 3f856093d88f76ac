"""teach and do with DIGEST perception (the CLI's default) on a one-object task: the belief
tracker closes the loop, the goal holds on ground truth, both graphs go into the KB."""

from __future__ import annotations

from pathlib import Path

import pytest

HEAD = "srp_scene: 1\nname: {name}\nkind: tabletop\nrobot: {{pose: [0.0, 0.0, 0.0]}}\nobjects:\n"
TABLE = "  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}\n"
TRAY = "  - {id: tray, class: Tray, on: table, at: [0.0, 0.22]}\n"


def _scene(tmp: Path, name: str, body: str) -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(HEAD.format(name=name) + TABLE + TRAY + body)
    return path


@pytest.mark.slow
def test_teach_and_do_with_digest_perception(cli, tmp_path: Path) -> None:
    goal = _scene(tmp_path, "d_goal", "  - {id: coke, class: Coke, on: tray, at: [0.05, 0.0]}\n")
    start = _scene(tmp_path, "d_start", "  - {id: coke, class: Coke, on: table, at: [0.3, 0.25]}\n")
    res = cli("teach", goal, "--task", "coke_tray", "--json")
    assert res.code == 0, res.err
    taught = res.json()
    assert taught["perception"] == "digest" and ["on", "coke", "tray"] in taught["goal"]
    assert taught["comparison"]["equal"], taught["comparison"]
    res = cli("do", "coke_tray", "--scene", start, "--json")
    out = res.json()
    assert res.code == 0 and out["success"], out
    assert out["perception"] == "digest" and out["full_perceptions"] == 1 and out["replans"] == 0
    assert out["perception_check"]["end"]["equal"], out["perception_check"]
    # the perceived graphs (with their likelihood) and the true ones are in the KB
    q = cli("kb", "query", "SELECT (COUNT(?g) AS ?n) WHERE { ?g srp:likelihood ?l ; srp:source \"digest\" . "
            "FILTER(CONTAINS(STR(?g), \"/perception/\")) }", "--json")
    assert q.code == 0, q.err
    assert int(q.json()["rows"][0]["n"]) >= 3          # teach, start, and one per action
    t = cli("kb", "query", "SELECT (COUNT(?g) AS ?n) WHERE { ?g srp:source \"oracle\" . "
            "FILTER(STRENDS(STR(?g), \"/truth/\")) }", "--json")
    assert int(t.json()["rows"][0]["n"]) == int(q.json()["rows"][0]["n"])
