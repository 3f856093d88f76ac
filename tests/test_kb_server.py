"""Concurrency and locking: two writers on one server; a store held by another process."""

from __future__ import annotations

import subprocess
import sys
from datetime import datetime
from pathlib import Path

import pytest

from srp_kb.errors import KBError
from srp_kb.kb import KnowledgeBase, RelationObservation
from tests.fixtures_kb import Server

WRITER = """
import sys
from datetime import datetime, timedelta, timezone
from srp_kb.kb import KnowledgeBase, RelationObservation
from tests.fixtures_kb import Server
url, who, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
kb = KnowledgeBase.remote(url)
t0 = datetime(2026, 1, 1, tzinfo=timezone.utc)
for i in range(n):  # one transaction per observation: many interleaved requests
    kb.add_observations([RelationObservation(who, "table", "On", t0 + timedelta(seconds=i), f"{who}_visit")])
"""

HOLDER = """
import sys, time
import pyoxigraph as ox
store = ox.Store(sys.argv[1])
print("ready", flush=True)
sys.stdin.readline()
"""


def test_two_processes_write_to_one_server(sparql_server: Server) -> None:
    kb = KnowledgeBase.remote(sparql_server.url)
    n = 60
    procs = [
        subprocess.Popen([sys.executable, "-c", WRITER, sparql_server.url, who, str(n)])
        for who in ("robot_a", "robot_b")
    ]
    for p in procs:
        assert p.wait(timeout=120) == 0
    assert kb.relation_counts("robot_a", "table") == {"On": n}
    assert kb.relation_counts("robot_b", "table") == {"On": n}
    assert kb.show()["observations"] == 2 * n


def test_server_update_request_is_atomic(sparql_server: Server) -> None:
    """A failing operation in one update request leaves the earlier ones unapplied."""
    kb = KnowledgeBase.remote(sparql_server.url)
    with pytest.raises(KBError):
        kb.backend.write(["LOAD <http://127.0.0.1:9/missing.ttl>"], ["<urn:a> <urn:b> <urn:c> ."])
    assert kb.show()["triples"] == 0


def test_store_held_by_another_process(tmp_path: Path) -> None:
    path = tmp_path / "held"
    first = KnowledgeBase.embedded(path)
    first.add_observations([RelationObservation("a", "b", "On", datetime(2026, 1, 1))])
    first.close()  # the last handle in this process: the lock is released
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(path)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "ready"
        kb = KnowledgeBase.embedded(path)  # another process holds the lock: read-only
        assert kb.backend.read_only
        assert kb.relation_counts("a", "b") == {"On": 1}
        with pytest.raises(KBError, match="in use by another process"):
            kb.add_observations([RelationObservation("a", "b", "On", datetime(2026, 1, 2))])
        kb.close()
    finally:
        assert holder.stdin is not None
        holder.stdin.write("\n")
        holder.stdin.flush()
        holder.wait(timeout=30)


def test_same_folder_twice_in_one_process(tmp_path: Path) -> None:
    a = KnowledgeBase.embedded(tmp_path / "kb")
    b = KnowledgeBase.embedded(tmp_path / "kb")  # shares the open store, no lock error
    a.add_observations([RelationObservation("x", "y", "In", datetime(2026, 1, 1))])
    assert b.relation_counts("x", "y") == {"In": 1}
    a.close()
    assert b.relation_counts("x", "y") == {"In": 1}
    del b  # dropped without close(): released, so another process could open it
    out = subprocess.run([sys.executable, "-c", HOLDER, str(tmp_path / "kb")], input="\n", text=True,
                         capture_output=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ready", out.stderr
