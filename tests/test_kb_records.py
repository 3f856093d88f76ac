"""KnowledgeBase records, memories, tasks and transactions, on both back ends."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from srp_kb.errors import InputError, KBError, UnknownNameError
from srp_kb.kb import KnowledgeBase, ObjectRecord, PairMemory, RelationObservation, TaskRecord

T0 = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)


def _cup(**kw: object) -> ObjectRecord:
    base = dict(
        id="cup", cls="Cup", pose=(0.9, 0.1, 0.74, 0.0, 0.0, 1.5), size=(0.08, 0.08, 0.1),
        class_belief={"Cup": 0.8, "Mug": 0.2}, room="kitchen", source="digest", likelihood=0.75,
    )
    base.update(kw)
    return ObjectRecord(**base)  # type: ignore[arg-type]


def test_objects_round_trip_and_replace(kb: KnowledgeBase) -> None:
    table = ObjectRecord("table", "Table", (0.9, 0, 0, 0, 0, 0), (1.2, 0.8, 0.74))
    kb.put_objects([_cup(), table])
    assert kb.objects() == [_cup(), table]
    moved = _cup(pose=(1.0, 0.0, 0.74, 0.0, 0.0, 0.0), class_belief={"Cup": 1.0}, room=None, likelihood=None)
    kb.put_objects([moved])
    assert kb.objects() == [moved, table]  # replaced, old beliefs and room gone


def test_bad_record_is_input_error_and_writes_nothing(kb: KnowledgeBase) -> None:
    with pytest.raises(InputError, match="pose"):
        kb.put_objects([_cup(id="ok"), _cup(id="bad", pose=(1.0, 2.0))])
    assert kb.objects() == []


def test_memories_count_and_last_seen(kb: KnowledgeBase) -> None:
    obs = [RelationObservation("coke", "box_1", "In", T0 + timedelta(minutes=i), f"visit_{i}") for i in range(4)]
    obs += [RelationObservation("coke", "counter", "On", T0 + timedelta(minutes=10), "visit_9")]
    obs += [RelationObservation("coke", "box_1", "Proximity", T0 + timedelta(minutes=2), "visit_2")]
    obs += [RelationObservation("box_1", "coke", "Contain", T0, "visit_0")]
    assert kb.add_observations(obs) == len(obs)
    assert kb.relation_counts("coke", "box_1") == {"In": 4, "Proximity": 1}
    assert kb.last_seen("coke", "box_1") == {"In": T0 + timedelta(minutes=3), "Proximity": T0 + timedelta(minutes=2)}
    assert kb.relation_counts("coke", "nothing") == {}
    mem = kb.pair_memory([("coke", "box_1"), ("coke", "counter"), ("box_1", "coke"), ("a", "b")])
    assert set(mem) == {("coke", "box_1"), ("coke", "counter"), ("box_1", "coke"), ("a", "b")}
    assert mem[("coke", "box_1")].counts == kb.relation_counts("coke", "box_1")
    assert mem[("coke", "box_1")].last_seen == kb.last_seen("coke", "box_1")
    assert mem[("coke", "counter")] == PairMemory({"On": 1}, {"On": T0 + timedelta(minutes=10)})
    assert mem[("box_1", "coke")].counts == {"Contain": 1}
    assert mem[("a", "b")] == PairMemory()
    assert mem[("coke", "box_1")].frequency("In") == pytest.approx(0.8)
    assert mem[("coke", "box_1")].age("In", T0 + timedelta(minutes=5)) == pytest.approx(120.0)
    assert kb.show()["visits"] == 5


def test_naive_times_are_utc(kb: KnowledgeBase) -> None:
    kb.add_observations([RelationObservation("a", "b", "On", datetime(2026, 1, 1, 12, 0))])
    assert kb.last_seen("a", "b") == {"On": datetime(2026, 1, 1, 12, 0, tzinfo=UTC)}


def test_unknown_relation_refused(kb: KnowledgeBase) -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'On'"):
        kb.add_observations([RelationObservation("a", "b", "Onn", T0)])


def test_time_must_be_datetime(kb: KnowledgeBase) -> None:
    with pytest.raises(InputError, match="time must be a datetime"):
        kb.add_observations([RelationObservation("a", "b", "On", 12.5)])  # type: ignore[arg-type]


def test_tasks(kb: KnowledgeBase) -> None:
    objs = [_cup(), ObjectRecord("tray", "Tray", (0.9, 0, 0.74, 0, 0, 0), (0.45, 0.35, 0.04))]
    task = TaskRecord("breakfast", [("on", "cup", "tray"), ("near", "cup", "tray")], objs,
                      created=T0, perception="digest", scene="goal_breakfast")
    kb.save_task(task)
    assert kb.tasks() == ["breakfast"]
    assert kb.task("breakfast") == task
    assert kb.objects() == []  # goal-scene objects are not world objects
    again = TaskRecord("breakfast", [("in", "cup", "tray")], objs[:1], created=T0, scene="other")
    kb.save_task(again)
    assert kb.task("breakfast") == again
    with pytest.raises(UnknownNameError, match="did you mean 'breakfast'"):
        kb.task("brekfast")


def test_transaction_is_all_or_nothing(kb: KnowledgeBase) -> None:
    with pytest.raises(RuntimeError), kb.transaction() as txn:
        kb.put_objects([_cup()], txn=txn)
        kb.add_observations([RelationObservation("cup", "table", "On", T0)])  # joins the open txn
        kb.save_task(TaskRecord("t", [("on", "cup", "table")], [_cup()]))
        raise RuntimeError("interrupted")
    assert kb.show()["triples"] == 0
    with kb.transaction() as txn:
        kb.put_objects([_cup()], txn=txn)
        with kb.transaction():  # nested: one outer commit
            kb.add_observations([RelationObservation("cup", "table", "On", T0)])
        assert kb.objects() == []  # nothing written before the block ends
    assert kb.objects() == [_cup()]
    assert kb.relation_counts("cup", "table") == {"On": 1}


def test_query_forms(kb: KnowledgeBase) -> None:
    kb.put_objects([_cup()])
    res = kb.query("SELECT ?id ?p WHERE { ?x srp:objectId ?id ; srp:classBelief ?b . ?b srp:p ?p } ORDER BY ?p")
    assert res.to_json() == {"vars": ["id", "p"], "rows": [{"id": "cup", "p": "0.2"}, {"id": "cup", "p": "0.8"}]}
    assert kb.query("ASK { ?x a srp:Cup }").to_json() == {"boolean": True}
    assert kb.query("ASK { ?x a srp:Mug }").to_json() == {"boolean": False}
    triples = kb.query("CONSTRUCT { ?x a srp:Cup } WHERE { ?x a srp:Cup }").to_json()["triples"]
    assert triples == [["https://srp.dev/kb/object/cup", "http://www.w3.org/1999/02/22-rdf-syntax-ns#type",
                        "https://srp.dev/ontology#Cup"]]
    described = kb.query("DESCRIBE <https://srp.dev/kb/object/cup>").to_json()["triples"]
    assert ["https://srp.dev/kb/object/cup", "https://srp.dev/ontology#objectId", "cup"] in described


UPDATES = [
    "INSERT DATA { <urn:a> <urn:b> <urn:c> }",
    "DELETE DATA { <urn:a> <urn:b> <urn:c> }",
    "DELETE WHERE { ?s ?p ?o }",
    "PREFIX x: <urn:x#> INSERT { ?s x:p 1 } WHERE { ?s ?p ?o }",
    "WITH <urn:g> DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }",
    "LOAD <http://127.0.0.1:9/x.ttl>",
    "CLEAR ALL", "clear default", "DROP GRAPH <urn:g>", "CREATE GRAPH <urn:g>",
    "ADD DEFAULT TO <urn:g>", "MOVE <urn:a> TO <urn:b>", "COPY DEFAULT TO <urn:g>",
    "  # a comment first\n  insert data { <urn:a> <urn:b> 'x' }",
]


@pytest.mark.parametrize("update", UPDATES)
def test_updates_refused(kb: KnowledgeBase, update: str) -> None:
    kb.put_objects([_cup()])
    before = kb.show()["triples"]
    with pytest.raises(KBError, match="refused: this is a SPARQL update"):
        kb.query(update)
    assert kb.show()["triples"] == before


@pytest.mark.parametrize("bad", ["SELEC ?x WHERE {}", "SELECT ?x WHERE { ?x ", "", "PREFIX a: <urn:a>"])
def test_bad_queries(kb: KnowledgeBase, bad: str) -> None:
    with pytest.raises(KBError) as err:
        kb.query(bad)
    assert "SPARQL syntax error" in str(err.value) or "query" in str(err.value)


def test_show_one(kb: KnowledgeBase) -> None:
    kb.put_objects([_cup()])
    desc = kb.show("cup")
    assert desc["iri"] == "https://srp.dev/kb/object/cup"
    assert desc["properties"]["srp:pose"] == ["0.9 0.1 0.74 0.0 0.0 1.5"]
    with pytest.raises(UnknownNameError, match="did you mean 'cup'"):
        kb.show("cupp")


def test_unreachable_endpoint() -> None:
    kb = KnowledgeBase.remote("http://127.0.0.1:9/query")
    with pytest.raises(KBError, match="cannot reach the SPARQL server at http://127.0.0.1:9/query"):
        kb.objects()
    with pytest.raises(KBError, match="bad SPARQL endpoint URL"):
        KnowledgeBase.remote("localhost:7878")


def test_rdflib_graph_view(kb: KnowledgeBase) -> None:
    from rdflib import URIRef

    kb.put_objects([_cup()])
    g = kb.graph()
    assert len(g) == kb.show()["triples"]
    assert (URIRef("https://srp.dev/kb/object/cup"), None, None) in g


def test_default_update_url() -> None:
    from srp_kb.kb.remote import default_update_url

    assert default_update_url("http://127.0.0.1:7878/query") == "http://127.0.0.1:7878/update"
    assert default_update_url("http://h:3030/ds/sparql") == "http://h:3030/ds/update"
    assert default_update_url("http://h:3030/ds/query/") == "http://h:3030/ds/update"


def test_query_evaluation_error_is_kberror(kb: KnowledgeBase) -> None:
    with pytest.raises(KBError):
        kb.query("SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }")
