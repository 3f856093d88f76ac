"""``srp bench kb`` on a tiny configuration (the real sizes live behind `srp bench kb`)."""

from __future__ import annotations

from pathlib import Path

from srp_kb.bench.base import BenchOptions, no_progress
from srp_kb.bench.kb import KBBenchConfig, run, synthetic_observations


def test_bench_kb_tiny(tmp_path: Path) -> None:
    cfg = KBBenchConfig(levels=(300, 900), quick_levels=(300, 900), batch=200, bulk_chunk=250, n_queries=5,
                        n_objects=40, n_landmarks=5)
    result = run(BenchOptions(quick=True, seed=3, out_dir=tmp_path), no_progress, cfg)
    assert [(r["backend"], r["stored"]) for r in result.rows] == [
        ("embedded", 300), ("embedded", 900), ("server", 300), ("server", 900)]
    for r in result.rows:
        assert r["insert_obs_per_s"] > 0 and r["lt_median_ms"] > 0 and r["st_median_ms"] > 0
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
