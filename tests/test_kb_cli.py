"""``srp kb ...`` through the CLI, against both back ends."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

from srp_kb.kb import KnowledgeBase, ObjectRecord, RelationObservation, TaskRecord
from tests.fixtures_kb import kb_cli_args

T0 = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)


def _fill(kb: KnowledgeBase) -> None:
    cup = ObjectRecord("cup", "Cup", (0.9, 0.1, 0.74, 0, 0, 0), (0.08, 0.08, 0.1), {"Cup": 1.0})
    kb.put_objects([cup])
    kb.add_observations([RelationObservation("cup", "table", "On", T0, "visit_1")])
    kb.save_task(TaskRecord("tray", [("on", "cup", "tray")], [cup], created=T0, scene="goal_tray"))


def test_query_json(kb: KnowledgeBase, cli) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    res = cli(*g, "kb", "query", "SELECT ?id WHERE { ?x srp:objectId ?id . FILTER(STRSTARTS(STR(?x), STR(kb:))) }",
              "--json")
    assert res.code == 0, res.err
    assert res.json()["vars"] == ["id"]
    assert sorted(r["id"] for r in res.json()["rows"]) == ["cup", "cup"]  # world object + task object
    assert cli(*g, "--json", "kb", "query", "ASK { ?x a srp:Task }").json() == {"boolean": True}
    res = cli(*g, "kb", "query", "CONSTRUCT { ?t a srp:Task } WHERE { ?t a srp:Task }", "--json")
    assert res.json()["triples"][0][0] == "https://srp.dev/kb/task/tray"
    res = cli(*g, "kb", "query", "SELECT ?s WHERE { ?s a srp:Task }")
    assert res.code == 0 and "kb:task/tray" in res.out


def test_query_refuses_updates(kb: KnowledgeBase, cli) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    before = kb.show()["triples"]
    for text in ["DELETE WHERE { ?s ?p ?o }", "DROP ALL", "INSERT DATA { <urn:a> <urn:b> <urn:c> }"]:
        res = cli(*g, "kb", "query", text)
        assert res.code == 2
        assert res.err.startswith("error: refused") and "Traceback" not in res.err
    assert kb.show()["triples"] == before
    res = cli(*g, "kb", "query", "SELECT ?x WHERE { ?x")
    assert res.code == 2 and "SPARQL syntax error" in res.err and "Traceback" not in res.err


def test_show_and_tasks(kb: KnowledgeBase, cli) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    res = cli(*g, "kb", "show", "--json")
    assert res.code == 0
    keys = ("objects", "world_objects", "task_objects", "observations", "tasks", "visits")
    assert {k: res.json()[k] for k in keys} == {  # the world cup and the task's goal-scene cup
        "objects": 2, "world_objects": 1, "task_objects": 1, "observations": 1, "tasks": 1, "visits": 1}
    res = cli(*g, "kb", "show", "cup", "--json")
    assert res.json()["properties"]["srp:objectId"] == ["cup"]
    res = cli(*g, "kb", "show", "cupp")
    assert res.code == 2 and "did you mean 'cup'" in res.err
    res = cli(*g, "kb", "tasks", "--json")
    assert res.json()["tasks"][0]["name"] == "tray"
    assert res.json()["tasks"][0]["goal"] == [["on", "cup", "tray"]]
    assert cli(*g, "kb", "tasks").code == 0
    assert cli(*g, "kb", "show").code == 0


def test_export_import(kb: KnowledgeBase, cli, tmp_path: Path) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    out = tmp_path / "kb.ttl"
    res = cli(*g, "kb", "export", str(out), "--json")
    assert res.code == 0 and out.is_file()
    n = res.json()["triples"]
    kb.clear()
    res = cli(*g, "kb", "import", str(out), "--json")
    assert res.code == 0 and res.json()["triples"] == n
    assert kb.task("tray").goal == [("on", "cup", "tray")]
    assert kb.relation_counts("cup", "table") == {"On": 1}


def test_bad_import_changes_nothing(kb: KnowledgeBase, cli, tmp_path: Path) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    before = kb.show()
    bad = tmp_path / "bad.ttl"
    good_lines = "".join(f"<urn:s{i}> <urn:p> <urn:o> .\n" for i in range(50))
    bad.write_text(good_lines + "<urn:s> <urn:p> .\n" + good_lines)
    res = cli(*g, "kb", "import", str(bad))
    assert res.code == 2 and "bad.ttl" in res.err and "Traceback" not in res.err
    assert kb.show() == before
    res = cli(*g, "kb", "import", str(tmp_path / "missing.ttl"))
    assert res.code == 2 and "no such file" in res.err
    assert kb.show() == before


def test_unreachable_endpoint_cli(cli) -> None:
    res = cli("--endpoint", "http://127.0.0.1:9/query", "kb", "show")
    assert res.code == 2
    assert res.err.startswith("error: cannot reach the SPARQL server") and "Traceback" not in res.err


BNODES_TTL = """@prefix ex: <http://example.org/> .
ex:robot ex:calibration [ ex:offset "0.1" ; ex:axis [ ex:name "x" ] ] ;
         ex:calibration [ ex:offset "0.2" ; ex:axis [ ex:name "y" ] ] .
( 1 2 3 ) ex:listOf ex:robot .
"""


def test_import_twice_is_idempotent(kb: KnowledgeBase, cli, tmp_path: Path) -> None:
    _fill(kb)
    g = kb_cli_args(kb)
    ttl = tmp_path / "bnodes.ttl"
    ttl.write_text(BNODES_TTL)
    assert cli(*g, "kb", "import", str(ttl)).code == 0
    once = kb.show()
    assert cli(*g, "kb", "import", str(ttl)).code == 0
    assert kb.show() == once
    ttl.write_text(BNODES_TTL.replace("[ ex:name", "[ ex:name").replace("( 1 2 3 )", "( 1 2 3 )"))
    exported = tmp_path / "all.ttl"
    assert cli(*g, "kb", "export", str(exported)).code == 0
    assert cli(*g, "kb", "import", str(exported)).code == 0  # a round trip of our own export adds nothing
    assert kb.show() == once
    res = cli(*g, "kb", "query", "SELECT (COUNT(*) AS ?n) WHERE { ?c <http://example.org/offset> ?o }", "--json")
    assert res.json()["rows"] == [{"n": "2"}]
