"""``kill -9`` of a writer in the middle of a visit leaves whole visits only, on every back end.

A writer process stores visits as the mapping task does (``srp_kb.tasks.mapping``: the
objects and relation observations of one visit in one ``kb.transaction()``; on a server
that is one SPARQL update request), printing each visit's name once it is stored. It is
killed with SIGKILL at a random moment, mostly in the middle of a write. Afterwards every
visit in the KB has all of its observations and objects, and every visit the writer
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

VISITS = """
SELECT ?label (COUNT(?x) AS ?n) WHERE {
  ?v a srp:Visit ; skos:prefLabel ?label . OPTIONAL { ?x prov:wasGeneratedBy ?v } } GROUP BY ?label
"""
OBJECTS_BY_VISIT = "SELECT ?src (COUNT(?o) AS ?n) WHERE { ?o a srp:ObjectInstance ; srp:source ?src } GROUP BY ?src"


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


def _check_whole(kb: KnowledgeBase, reported: list[str]) -> int:
    visits = {str(r["label"]): int(str(r["n"])) for r in kb.query(VISITS).rows}
    objects = {str(r["src"]): int(str(r["n"])) for r in kb.query(OBJECTS_BY_VISIT).rows}
    assert set(reported) <= set(visits), "a visit reported stored is missing"
    for label, n in visits.items():
        assert n == PER_VISIT, f"visit {label} holds {n} of {PER_VISIT} observations"
        assert objects.get(label) == OBJECTS, f"visit {label} holds {objects.get(label)} of {OBJECTS} objects"
    assert set(objects) <= set(visits), "objects of a visit whose observations are missing"
    return len(visits)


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
