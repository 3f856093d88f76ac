"""Fuseki on a TDB2 database bulk-loaded by ``tdb2.tdbloader`` (the 10^6 benchmark's path):
the memories it answers equal the embedded store's, loaded from the same N-Triples file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from srp_kb.bench.kb import KBBenchConfig, bulk_load_file, write_ntriples_file
from srp_kb.kb import KnowledgeBase, fuseki


@pytest.mark.slow  # two JVM starts (the loader, Fuseki): 93 s at load 19
def test_fuseki_serves_a_bulk_loaded_tdb2_database(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    why = fuseki.tools_missing()
    if why:
        pytest.skip(why)
    cfg = KBBenchConfig(n_objects=30, n_landmarks=5, bulk_chunk=300)
    nt = tmp_path / "obs.nt"
    sample = write_ntriples_file(nt, 600, cfg, np.random.default_rng(3))
    pairs = list(dict.fromkeys(sample))[:40]
    bulk_load_file(tmp_path / "embedded", nt)
    local = KnowledgeBase.embedded(tmp_path / "embedded")
    expected = local.pair_memory(pairs)
    local.close()
    assert sum(sum(m.counts.values()) for m in expected.values()) > len(pairs)  # pairs seen more than once
    fuseki.tdb2_load(tmp_path / "tdb2", nt, heap="512m")
    server = fuseki.FusekiServer(tmp_path / "fuseki", tdb2=tmp_path / "tdb2")
    for k, v in server.env.items():  # its basic-auth credentials
        monkeypatch.setenv(k, v)
    with server as url:
        kb = KnowledgeBase.remote(url)
        assert kb.pair_memory(pairs) == expected
        assert kb.backend.dialect == "jena"
        assert kb.pair_memory_from_observations(pairs) == expected
