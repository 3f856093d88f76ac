"""The memory index (srp_kb.kb.memory) gives the same GOP memories as the raw observations.

Hypothesis draws observation sets (odd ids, any relation, times with and without
microseconds and time zones, several writes and visits) and checks, on the embedded store
and on each real server: ``pair_memory`` (index) == ``pair_memory_from_observations``
(aggregate) == a plain Python count and max. Older KBs (observations without index
entries, no marker) are answered correctly, rebuilt when writable and left untouched when
not; ``kb import`` of such a file rebuilds the index; concurrent writers lose no entry.
"""

from __future__ import annotations

import threading
from collections import Counter
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.kb import GOP_RELATIONS, KnowledgeBase, PairMemory, RelationObservation
from srp_kb.kb import memory as M
from srp_kb.kb.records import observation_lines

SETTINGS = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
NAMES = ["coke", "box_1", "a b", "ü/ä", ".", "x%2F", "table"]
zones = st.sampled_from([UTC, timezone(timedelta(hours=5, minutes=30)), timezone(timedelta(hours=-8))])
times = st.builds(
    lambda t, us, tz: t.replace(microsecond=us, tzinfo=tz),
    st.datetimes(min_value=datetime(1990, 1, 1), max_value=datetime(2100, 1, 1)),
    st.sampled_from([0, 0, 500000, 123456, 1]), zones,
)
one_obs = st.builds(
    RelationObservation, subject=st.sampled_from(NAMES), object=st.sampled_from(NAMES),
    relation=st.sampled_from(GOP_RELATIONS), time=times, visit=st.sampled_from(["v1", "v2", "v 3"]),
    source=st.just("test"),
)
#: observations split into several writes (transactions)
writes = st.lists(st.lists(one_obs, min_size=1, max_size=8), min_size=1, max_size=4)
ALL_PAIRS = [(s, o) for s in NAMES for o in NAMES]

COUNT_BOTH = """SELECT (SUM(?a) AS ?obs) (SUM(?b) AS ?mem) WHERE {
  { ?x srp:pair ?p BIND(1 AS ?a) BIND(0 AS ?b) }
  UNION { ?p ?seen ?x FILTER(STRSTARTS(STR(?seen), STR(srp:seen))) BIND(0 AS ?a) BIND(1 AS ?b) } }"""


def reference(obs: list[RelationObservation]) -> dict[tuple[str, str], PairMemory]:
    """The memories by definition: count and latest time per relation of each pair."""
    out = {p: PairMemory() for p in ALL_PAIRS}
    for (s, o, r), n in Counter((x.subject, x.object, x.relation) for x in obs).items():
        out[(s, o)].counts[r] = n
        out[(s, o)].last_seen[r] = max(x.time for x in obs if (x.subject, x.object, x.relation) == (s, o, r)).astimezone(UTC)
    return out


def index_and_observations_agree(kb: KnowledgeBase) -> bool:
    row = kb.query(COUNT_BOTH).rows[0]
    return int(str(row.get("obs", 0))) == int(str(row.get("mem", 0)))


def write_old_style(kb: KnowledgeBase, obs: list[RelationObservation]) -> None:
    """Observations as an older srp wrote them: no index entries, no marker."""
    lines = [ln for ln in observation_lines(obs) if not any(f"<{p}>" in ln for p in M.PREDICATES)]
    kb.backend.write([], lines)


@SETTINGS
@given(batches=writes)
def test_index_equals_aggregate(kb: KnowledgeBase, batches: list[list[RelationObservation]]) -> None:
    kb.clear()
    for b in batches:
        kb.add_observations(b)
    obs = [x for b in batches for x in b]
    got = kb.pair_memory(ALL_PAIRS)
    assert got == kb.pair_memory_from_observations(ALL_PAIRS) == reference(obs)
    assert index_and_observations_agree(kb)
    s, o = obs[0].subject, obs[0].object
    assert kb.relation_counts(s, o) == got[(s, o)].counts and kb.last_seen(s, o) == got[(s, o)].last_seen
    for dialect in M.DIALECTS:  # every query form gives the same memories on every back end
        asked = ALL_PAIRS[::-1] + ALL_PAIRS[:3]  # another order, and repeated pairs
        rows = kb.backend.select_raw(M.index_query(asked, dialect))
        assert M.complete(rows)
        assert M.memories(asked, rows, dialect) == {p: reference(obs)[p] for p in asked}


def test_dialect_is_learnt_from_the_server(kb: KnowledgeBase) -> None:
    kb.clear()
    kb.pair_memory([("a", "b")])
    name = kb.location
    expected = "oxigraph" if kb.kind == "embedded" or "/ds/" not in name else "jena"
    assert kb.backend.dialect == expected


def test_empty_kb_without_marker_needs_no_rebuild(kb: KnowledgeBase) -> None:
    """No observation and no marker: every pair has empty memories and nothing is written."""
    kb.clear()
    before = kb.show()["triples"]
    assert kb.pair_memory([("coke", "box_1"), ("a b", "ü/ä")]) == {("coke", "box_1"): PairMemory(), ("a b", "ü/ä"): PairMemory()}
    assert kb.show()["triples"] == before == 0 and not kb.query(M.HAS_MARKER).boolean


@SETTINGS
@given(old=st.lists(one_obs, min_size=1, max_size=10), new=st.lists(one_obs, max_size=5))
def test_older_kb_is_answered_and_rebuilt(kb: KnowledgeBase, old: list[RelationObservation],
                                          new: list[RelationObservation]) -> None:
    kb.clear()
    write_old_style(kb, old)
    if new:  # a new writer on an old KB: its entries alone would undercount
        KnowledgeBase(kb.backend).add_observations(new)
    assert not kb.query(M.HAS_MARKER).boolean
    assert kb.pair_memory(ALL_PAIRS) == reference(old + new)
    assert kb.query(M.HAS_MARKER).boolean and index_and_observations_agree(kb)  # rebuilt on first use
    assert kb.pair_memory(ALL_PAIRS) == reference(old + new)


def test_read_only_older_kb_falls_back_without_writing(tmp_path: Path) -> None:
    kb = KnowledgeBase.embedded(tmp_path / "kb")
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    obs = [RelationObservation("coke", "box_1", r, t0 + timedelta(minutes=i)) for i, r in enumerate(["In", "In", "On"])]
    write_old_style(kb, obs)
    before = kb.show()["triples"]
    kb.backend.read_only = True  # as when another process holds the folder
    assert kb.pair_memory([("coke", "box_1")])[("coke", "box_1")] == reference(obs)[("coke", "box_1")]
    kb.backend.read_only = False
    assert kb.show()["triples"] == before and not kb.query(M.HAS_MARKER).boolean
    kb.close()


def test_import_of_an_older_export_rebuilds_the_index(kb: KnowledgeBase, tmp_path: Path) -> None:
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    obs = [RelationObservation("cup", "table", r, t0 + timedelta(seconds=i)) for i, r in enumerate(["On", "On", "Proximity"])]
    write_old_style(kb, obs)
    old = tmp_path / "old.ttl"
    kb.export(old)
    kb.clear()
    kb.add_observations([RelationObservation("cup", "table", "On", t0 - timedelta(days=1))])  # index + marker here
    kb.import_(old)
    assert index_and_observations_agree(kb)
    mem = kb.pair_memory([("cup", "table")])[("cup", "table")]
    assert mem.counts == {"On": 3, "Proximity": 1} and mem.last_seen["On"] == t0 + timedelta(seconds=1)


def test_concurrent_writers_lose_no_entry(kb: KnowledgeBase) -> None:
    """Four writers, 15 visits each, all on the same pairs: nothing lost (no shared counter)."""
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    handles = [kb if kb.kind == "embedded" else KnowledgeBase.remote(kb.location) for _ in range(4)]

    def write(k: int) -> None:
        for v in range(15):
            handles[k].add_observations([RelationObservation("coke", "box_1", GOP_RELATIONS[(k + i) % 6],
                                                             t0 + timedelta(seconds=100 * v + i), f"w{k}v{v}")
                                         for i in range(3)])

    threads = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    mem = kb.pair_memory([("coke", "box_1")])[("coke", "box_1")]
    assert mem.total == 4 * 15 * 3 and mem == kb.pair_memory_from_observations([("coke", "box_1")])[("coke", "box_1")]
