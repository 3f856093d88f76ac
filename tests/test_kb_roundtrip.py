"""Hypothesis: records round trip; Turtle export then import gives an isomorphic graph."""

from __future__ import annotations

from collections import Counter
from datetime import UTC, datetime, timedelta
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from rdflib import Graph
from rdflib.compare import isomorphic

from srp_kb.kb import GOP_RELATIONS, KnowledgeBase, ObjectRecord, RelationObservation, TaskRecord

SETTINGS = settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink],
)
CLASSES = ["Cup", "Mug", "Coke", "Table", "Tray", "Box"]
ids = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
num = st.floats(allow_nan=False, allow_infinity=False, width=64)
text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
times = st.datetimes(min_value=datetime(2000, 1, 1), max_value=datetime(2100, 1, 1)).map(
    lambda t: t.replace(tzinfo=UTC)
)


@st.composite
def objects(draw: st.DrawFn, unique_ids: list[str] | None = None) -> list[ObjectRecord]:
    names = draw(st.lists(ids, min_size=1, max_size=4, unique=True)) if unique_ids is None else unique_ids
    out = []
    for name in names:
        out.append(ObjectRecord(
            id=name, cls=draw(st.sampled_from(CLASSES)),
            pose=tuple(draw(st.lists(num, min_size=6, max_size=6))),  # type: ignore[arg-type]
            size=tuple(draw(st.lists(num, min_size=3, max_size=3))),  # type: ignore[arg-type]
            class_belief=draw(st.dictionaries(st.sampled_from(CLASSES), st.floats(0, 1), max_size=3)),
            room=draw(st.none() | ids), source=draw(text),
            likelihood=draw(st.none() | num),
        ))
    return sorted(out, key=lambda o: o.id)


observations = st.lists(
    st.builds(RelationObservation, subject=st.sampled_from(["coke", "cup"]),
              object=st.sampled_from(["box_1", "table"]), relation=st.sampled_from(GOP_RELATIONS),
              time=times, visit=st.sampled_from(["v1", "v2"]), source=text),
    max_size=15,
)


@SETTINGS
@given(objs=objects(), obs=observations)
def test_records_round_trip(kb: KnowledgeBase, objs: list[ObjectRecord], obs: list[RelationObservation]) -> None:
    kb.clear()
    kb.put_objects(objs)
    kb.add_observations(obs)
    assert kb.objects() == objs
    pairs = [(s, o) for s in ("coke", "cup") for o in ("box_1", "table")]
    mem = kb.pair_memory(pairs)
    for s, o in pairs:
        mine = [x for x in obs if (x.subject, x.object) == (s, o)]
        counts = dict(Counter(x.relation for x in mine))
        last = {r: max(x.time for x in mine if x.relation == r) for r in counts}
        assert kb.relation_counts(s, o) == counts == mem[(s, o)].counts
        assert kb.last_seen(s, o) == last == mem[(s, o)].last_seen


@SETTINGS
@given(name=text.filter(bool), goal=st.lists(st.tuples(st.sampled_from(["on", "in", "near"]), ids, ids),
                                             max_size=4),
       created=times, perception=st.sampled_from(["oracle", "digest"]), scene=text, data=st.data())
def test_task_round_trip(kb: KnowledgeBase, name: str, goal: list, created: datetime, perception: str,
                         scene: str, data: st.DataObject) -> None:
    kb.clear()
    object_ids = sorted({x for _, a, b in goal for x in (a, b)})
    objs = data.draw(objects(object_ids)) if object_ids else []
    task = TaskRecord(name, goal, objs, created=created, perception=perception, scene=scene)
    kb.save_task(task)
    assert kb.tasks() == [name]
    assert kb.task(name) == task


@SETTINGS
@given(objs=objects(), obs=observations, tshift=st.integers(0, 10**6))
def test_export_import_isomorphic(kb: KnowledgeBase, tmp_path: Path, objs: list[ObjectRecord],
                                  obs: list[RelationObservation], tshift: int) -> None:
    kb.clear()
    kb.put_objects(objs)
    kb.add_observations(obs)
    kb.save_task(TaskRecord("t", [("on", objs[0].id, objs[0].id)], objs[:1],
                            created=datetime(2026, 1, 1, tzinfo=UTC) + timedelta(seconds=tshift)))
    first, second = tmp_path / "a.ttl", tmp_path / "b.ttl"
    kb.export(first)
    kb.clear()
    kb.import_(first)
    kb.export(second)
    g1, g2 = Graph().parse(first, format="turtle"), Graph().parse(second, format="turtle")
    assert len(g1) > 0
    assert isomorphic(g1, g2)
    assert kb.objects() == objs
