"""Several robots, one KB: two ``srp map`` processes map different rooms of one building
into one SPARQL server at the same time; ``srp find`` in a third process uses both memories.

The two robots' worlds are the shipped apartment with its room list cut in two (kitchen +
living room, bedroom + office): the mapping route visits the landmarks of the listed rooms
only, so each robot observes its own half. Slow (two full mapping runs at once).
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ruamel.yaml import YAML

from srp_kb.kb import KnowledgeBase
from tests.fixtures_kb import Server

APARTMENT = Path(__file__).parent.parent / "scenes" / "building" / "apartment.yaml"
HALVES = {"a": ["kitchen", "living_room"], "b": ["bedroom", "office"]}
LANDMARKS = {"a": {"counter", "table", "coffee_table", "sofa"}, "b": {"bed", "desk"}}


def _srp(*args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen([sys.executable, "-m", "cli", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_two_robots_map_one_building_then_find(sparql_server: Server, tmp_path: Path) -> None:
    yaml = YAML()
    scene = yaml.load(APARTMENT.read_text())
    worlds = {}
    for robot, rooms in HALVES.items():
        half = copy.deepcopy(scene)
        half["rooms"] = [r for r in scene["rooms"] if r["id"] in rooms]
        worlds[robot] = tmp_path / f"apartment_{robot}.yaml"
        with open(worlds[robot], "w") as f:
            yaml.dump(half, f)
    g = ["--endpoint", sparql_server.url, "--json"]
    procs = {r: _srp(*g, "--seed", str(i), "map", "--world", str(w), "--visits", "2")
             for i, (r, w) in enumerate(worlds.items())}
    recorded = 0
    for robot, p in procs.items():
        out, err = p.communicate(timeout=1800)
        assert p.returncode == 0, f"robot {robot}: {err[-2000:]}"
        recorded += json.loads(out)["relations_recorded"]
    kb = KnowledgeBase.remote(sparql_server.url)
    assert kb.show()["observations"] == recorded > 0  # every observation of both robots is in the one KB
    mapped = {o.id for o in kb.objects()}
    assert LANDMARKS["a"] & mapped and LANDMARKS["b"] & mapped, mapped  # each robot mapped its own half
    find = _srp(*g, "find", "laptop", "--world", str(APARTMENT), "--prior", "known-dynamic")
    out, err = find.communicate(timeout=1800)
    assert find.returncode in (0, 1), err[-2000:]  # 1: searched, not found within budget
    result = json.loads(out)
    assert result["target"] and result["views"] >= 1
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import load_scene
    from srp_kb.tasks.search_setup import memory_of, tracked_ids

    targets, landmarks = tracked_ids(load_scene(APARTMENT), get_catalog(), "Laptop")
    ids = targets + landmarks
    known = {o.id for o in kb.objects() if o.id in ids}  # the object poses find reads from the KB
    assert known & LANDMARKS["a"] and known & LANDMARKS["b"], known
    memory = memory_of(kb, ids)  # and the pair memories it reads: one query over both robots' visits
    rows = kb.query("SELECT ?s ?o WHERE { ?x a srp:RelationObservation ; srp:subjectObject ?s ; srp:objectObject ?o }").rows
    prefix = "https://srp.dev/kb/object/"
    expected = sum(1 for r in rows if str(r["s"])[len(prefix):] in ids and str(r["o"])[len(prefix):] in ids)
    assert sum(sum(m.counts.values()) for m in memory.values()) == expected
