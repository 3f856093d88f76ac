"""``srp bench kb`` on a tiny configuration (the real sizes live behind `srp bench kb`)."""

from __future__ import annotations

from pathlib import Path

from srp_kb.bench.base import BenchOptions, no_progress
from srp_kb.bench.kb import KBBenchConfig, run, synthetic_observations


def test_bench_kb_tiny(tmp_path: Path) -> None:
    cfg = KBBenchConfig(levels=(300, 900), quick_levels=(300, 900), batch=200, bulk_chunk=250, n_queries=5,
                        n_objects=40, n_landmarks=5, fuseki=False)
    result = run(BenchOptions(quick=True, seed=3, out_dir=tmp_path), no_progress, cfg)
    assert [(r["backend"], r["stored"]) for r in result.rows] == [
        ("embedded", 300), ("embedded", 900), ("server", 300), ("server", 900)]
    for r in result.rows:
        assert r["insert_obs_per_s"] > 0 and r["lt_median_ms"] > 0 and r["st_median_ms"] > 0
        assert r["pair_memory_100_ms"] > 0 and r["aggregate_100_ms"] > 0
    assert result.rows[0]["bulk_obs_per_s"] is not None  # 300 = 100 bulk + 200 measured
    assert all(p.is_file() for p in result.plots)


def test_synthetic_observations_seeded() -> None:
    import numpy as np

    cfg = KBBenchConfig()
    a = synthetic_observations(np.random.default_rng(1), 100, cfg)
    b = synthetic_observations(np.random.default_rng(1), 100, cfg)
    assert a == b
    assert all(o.subject != o.object for o in a)
    share = sum(int(o.object.split("_")[1]) < cfg.n_landmarks for o in a) / len(a)
    assert 0.35 < share < 0.75


def test_bench_kb_concurrency_tiny(tmp_path: Path) -> None:
    """Writers and readers at once on both servers: nothing lost, latencies measured."""
    from srp_kb.bench.kb_load import LoadConfig
    from srp_kb.bench.kb_load import run as run_load
    from srp_kb.kb import fuseki

    cfg = LoadConfig(mixes=((2, 2),), quick_duration_s=1.5, quick_preload=400, visit_obs=5, quick_warmup_s=0.5)
    result = run_load(BenchOptions(quick=True, seed=2, out_dir=tmp_path, concurrency=True), no_progress, cfg)
    names = [r["backend"] for r in result.rows]
    assert names == (["oxigraph"] if fuseki.tools_missing() else ["oxigraph", "fuseki"])
    for r in result.rows:
        assert r["stored_before"] >= 400 and r["errors"] == 0, r["first_error"]  # preload + warm-up
        assert r["index_ok"] and (r["writers"], r["readers"]) == (2, 2)
        assert r["client_cpu_ms_per_op"] > 0 and r["server_cpu_ms_per_op"] >= 0
        assert r["written_obs"] > 0 and r["lost"] == 0 and r["read_back_obs"] == r["written_obs"]
        assert r["lt_p50_ms"] > 0 and r["lt_p95_ms"] >= r["lt_p50_ms"] and r["lt_queries_per_s"] > 0


def test_pair_memory_at_tiny(tmp_path: Path) -> None:
    """The 10^6 measurement's path (one file, one bulk load, optimize; embedded and oxigraph
    serve on one folder) on a tiny store, twice: the second call reuses the kept store."""
    from srp_kb.bench.kb import pair_memory_at

    cfg = KBBenchConfig(n_objects=40, n_landmarks=5, bulk_chunk=1000)
    for _ in range(2):
        rows = pair_memory_at(2500, tmp_path / "pm", repeats=2, cfg=cfg)  # checks index == aggregate itself
        assert [(r["backend"], r["query"]) for r in rows] == [
            ("embedded", "index"), ("embedded", "aggregate"), ("oxigraph serve", "index"), ("oxigraph serve", "aggregate")]
        assert all(r["stored"] == 2500 and r["wall_median_ms"] > 0 for r in rows)
        assert rows[2]["server_cpu_mean_ms"] >= 0 and rows[0]["server_cpu_mean_ms"] is None
