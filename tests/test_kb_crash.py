"""``kill -9`` of a writer in the middle of a visit leaves whole visits only, on every back end.

A writer process stores visits as the mapping task does (``srp_kb.tasks.mapping``: the
objects and relation observations of one visit in one ``kb.transaction()``; on a server
that is one SPARQL update request), printing each visit's name once it is stored. It is
killed with SIGKILL at a random moment, mostly in the middle of a write. Afterwards every
visit in the KB has all of its observations and objects, the memory index has exactly
one entry per observation (written in the same transaction), and every visit the writer
reported stored is there. The default suite kills once per back end; the slow test 20
times per back end (the issue's 20-of-20 target).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from srp_kb.kb import KnowledgeBase
from tests.fixtures_kb import Server

PER_VISIT = 300
OBJECTS = 4

WRITER = f"""
import sys
from datetime import datetime, timedelta, timezone
from srp_kb.kb import KnowledgeBase, ObjectRecord, RelationObservation
where, tag = sys.argv[1], sys.argv[2]
kb = KnowledgeBase.remote(where) if where.startswith("http") else KnowledgeBase.embedded(where)
t0 = datetime(2026, 1, 1, tzinfo=timezone.utc)
for v in range(10**6):
    visit = f"{{tag}}_v{{v}}"
    objs = [ObjectRecord(f"{{visit}}_o{{k}}", "Cup", (k, 0, 0, 0, 0, 0), (0.1, 0.1, 0.1), source=visit)
            for k in range({OBJECTS})]
    obs = [RelationObservation(f"{{visit}}_o{{i % {OBJECTS}}}", f"table_{{i}}", "On", t0 + timedelta(seconds=i), visit)
           for i in range({PER_VISIT})]
    with kb.transaction() as txn:
        kb.put_objects(objs, txn=txn)
        kb.add_observations(obs, txn=txn)
    print(visit, flush=True)
"""

#: one query, so one snapshot of the store: a killed client's last request may still be
#: committing on the server while we look, and two separate queries could straddle it
BY_VISIT = """
SELECT ?label (SUM(?a) AS ?obs) (SUM(?b) AS ?objects) (SUM(?c) AS ?visit) WHERE {
  { ?x prov:wasGeneratedBy ?v . BIND(STRAFTER(STR(?v), "https://srp.dev/kb/visit/") AS ?label)
    BIND(1 AS ?a) BIND(0 AS ?b) BIND(0 AS ?c) }
  UNION { ?o a srp:ObjectInstance ; srp:source ?label . BIND(0 AS ?a) BIND(1 AS ?b) BIND(0 AS ?c) }
  UNION { ?v a srp:Visit ; skos:prefLabel ?label . BIND(0 AS ?a) BIND(0 AS ?b) BIND(1 AS ?c) }
} GROUP BY ?label
"""


def _kill_mid_visit(where: str, tag: str, rng: random.Random) -> list[str]:
    """Run the writer until it stored 1-3 visits plus a random fraction; SIGKILL it."""
    proc = subprocess.Popen([sys.executable, "-c", WRITER, where, tag], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.stdout is not None and proc.stderr is not None
    done = []
    try:
        line = proc.stdout.readline().strip()  # one whole visit: the writer is in its loop
        if not line:
            proc.wait(timeout=30)
            pytest.fail(f"the writer stopped before its first visit: {proc.stderr.read()[-2000:]}")
        done.append(line)
        first = time.monotonic()
        done.append(proc.stdout.readline().strip())  # and a second: now we know how long a visit takes
        per_visit = time.monotonic() - first
        time.sleep(rng.uniform(0.05, 1.5) * max(per_visit, 0.05))
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    done += [ln.strip() for ln in proc.stdout.read().splitlines()]
    return [d for d in done if d]


#: observations with a pair vs memory-index entries, in one snapshot
INDEX_VS_OBS = """SELECT (SUM(?a) AS ?obs) (SUM(?b) AS ?mem) WHERE {
  { ?x srp:pair ?p BIND(1 AS ?a) BIND(0 AS ?b) }
  UNION { ?p ?seen ?x FILTER(STRSTARTS(STR(?seen), STR(srp:seen))) BIND(0 AS ?a) BIND(1 AS ?b) } }"""


def _check_whole(kb: KnowledgeBase, reported: list[str]) -> int:
    found = {str(r["label"]): (int(str(r["obs"])), int(str(r["objects"])), int(str(r["visit"])))
             for r in kb.query(BY_VISIT).rows}
    both = kb.query(INDEX_VS_OBS).rows[0]
    assert str(both["obs"]) == str(both["mem"]), f"memory index entries {both['mem']} != observations {both['obs']}"
    assert set(reported) <= set(found), "a visit reported stored is missing"
    for label, got in found.items():
        assert got == (PER_VISIT, OBJECTS, 1), f"visit {label}: (observations, objects, visit node) = {got}"
    return len(found)


def _tries(where: str, n: int, seed: int) -> None:
    rng = random.Random(seed)
    reported: list[str] = []
    for i in range(n):
        reported += _kill_mid_visit(where, f"w{i}", rng)
        if not where.startswith("http"):
            time.sleep(0.2)  # the killed process's RocksDB lock goes with it
        kb = KnowledgeBase.remote(where) if where.startswith("http") else KnowledgeBase.embedded(where)
        try:
            assert _check_whole(kb, reported) >= len(set(reported))
        finally:
            kb.close()


@pytest.mark.parametrize("tries", [pytest.param(1, id="once"), pytest.param(20, id="20x", marks=pytest.mark.slow)])
def test_kill_embedded_writer(tmp_path: Path, tries: int) -> None:
    _tries(str(tmp_path / "kb"), tries, seed=tries)


@pytest.mark.parametrize("tries", [pytest.param(1, id="once"), pytest.param(20, id="20x", marks=pytest.mark.slow)])
def test_kill_server_writer(sparql_server: Server, tries: int) -> None:
    _tries(sparql_server.url, tries, seed=tries)
