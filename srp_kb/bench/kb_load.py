"""``srp bench kb --concurrency``: many robots on one SPARQL server at once.

For each server (``oxigraph serve``, and Apache Jena Fuseki with basic auth where java and
mvn are here) the store is first warmed up (``warmup_s`` of 2 writers + 2 readers, not
measured: a long-running server's steady state, on pairs of their own so that the measured
pairs' memories do not grow), then bulk-loaded up to ``preload`` relation observations in all
(10^5; ``--quick`` 10^4: the first mix starts with that many stored, or the warm-up's count
where it wrote more, with the measured pairs then fresh ones), then ``writers``
writer threads and ``readers`` reader threads run for
``duration_s`` seconds (60 s; ``--quick`` 10 s), each with its own
:class:`~srp_kb.kb.KnowledgeBase` (its own HTTP connections):

- a writer stores one visit after another, ``visit_obs`` observations each, one
  transaction (one SPARQL update request) per visit, and counts what it wrote;
- a reader asks the long-term frequency of a random observed pair
  (``relation_counts``, the F_LT of GOP, seed 5.4.2) again and again.

Reported per server: observations written and read back afterwards (``COUNT`` of
``srp:RelationObservation`` minus the preload; lost = written - read back), write and
LT query latency (p50/p95, ms) and throughput (observations written/s, queries/s).
Targets (issue 16): 0 lost; LT p95 < 50 ms at 10^5 stored.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.bench.kb import KBBenchConfig, process_cpu_s, synthetic_observations
from srp_kb.kb import KnowledgeBase, RelationObservation, fuseki
from srp_kb.kb.auth import credentials_for
from srp_kb.kb.memory import MARKER_LINE
from srp_kb.kb.records import observation_lines
from srp_kb.kb.server import OxigraphServer, bulk_post_ntriples


@dataclass(frozen=True)
class LoadConfig:
    #: (writers, readers) mixes run one after the other on each server: the issue's 8 + 8,
    #: then 2 + 2 and one lone reader, so the share of the latency due to the 2 shared
    #: cores (not the query) is visible
    mixes: tuple[tuple[int, int], ...] = ((8, 8), (2, 2), (0, 1))
    duration_s: float = 60.0
    quick_duration_s: float = 10.0
    preload: int = 10**5
    quick_preload: int = 10**4
    visit_obs: int = 20
    #: unmeasured 2 writers + 2 readers before the first mix: a long-running server's steady
    #: state. Fuseki's JVM is still compiling after thousands of requests (its C2 compiler
    #: threads took 5-10 ms of CPU per request after 3000 requests at load 18: a method runs
    #: ~15 000 times before C2 compiles it, and most run once per request), so 60 s, not 20
    warmup_s: float = 60.0
    quick_warmup_s: float = 5.0
    #: Fuseki's JVM: heap, and the JVM's own tuning (C2 JIT; the test fixture's quick-start
    #: flags, C1 only, cost several times more server CPU per request)
    fuseki_heap: str = "2g"
    bulk_chunk: int = 50_000
    target_p95_ms: float = 50.0
    fuseki: bool = True


COUNT_OBS = "SELECT (COUNT(?x) AS ?n) WHERE { ?x a srp:RelationObservation }"


def _pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q)) if xs else float("nan")


#: the warm-up's own pairs (never read by a measured mix)
WARM_PAIRS = [(f"warm_{i}", f"warm_{i + 1}") for i in range(50)]


def _preload(name: str, bulk: Callable[[str], None], cfg: LoadConfig, preload: int, seed: int,
             progress: Progress, stored: int = 0) -> list[tuple[str, str]]:
    """Bulk-load observations (with their memory-index entries) until ``preload`` are stored
    (``stored`` already are: the warm-up's); returns sampled pairs of the loaded ones."""
    rng = np.random.default_rng(seed)
    data = KBBenchConfig()
    sample: list[tuple[str, str]] = []
    done = stored
    while done < preload:
        n = min(cfg.bulk_chunk, preload - done)
        obs = synthetic_observations(rng, n, data)
        sample.extend((o.subject, o.object) for o in obs[:: max(n // 200, 1)])
        bulk("\n".join(observation_lines(obs)))
        done += n
        progress(f"kb --concurrency {name}: preload", done, preload)
    if not sample:  # the warm-up alone wrote ``preload``: read and write pairs of one more chunk
        sample = [(o.subject, o.object) for o in synthetic_observations(rng, 200, data)]
    return sample


def _warm_then_preload(name: str, url: str, bulk: Callable[[str], None], cfg: LoadConfig, preload: int,
                       warmup: float, seed: int, progress: Progress, pid: int | None) -> list[tuple[str, str]]:
    """Warm the server up on :data:`WARM_PAIRS`, then top the store up to ``preload`` observations."""
    bulk(MARKER_LINE)  # an empty store, every bulk line with its index entry: the index is complete
    _load_server(name, url, WARM_PAIRS, 2, 2, cfg, warmup, seed + 7, progress, pid)
    stored = int(KnowledgeBase.remote(url).backend.select_raw(COUNT_OBS)[0][0] or 0)
    return _preload(name, bulk, cfg, preload, seed, progress, stored)


def _load_server(name: str, url: str, sample: list[tuple[str, str]], writers: int, readers: int,
                 cfg: LoadConfig, duration: float, seed: int, progress: Progress, server_pid: int | None = None) -> dict:
    base = KnowledgeBase.remote(url)
    stored0 = int(base.backend.select_raw(COUNT_OBS)[0][0] or 0)
    stop = threading.Event()
    lock = threading.Lock()
    written = [0] * writers
    write_ms: list[float] = []
    read_ms: list[float] = []
    errors: list[str] = []
    t0 = datetime(2026, 3, 1, tzinfo=UTC)

    def writer(k: int) -> None:
        kb = KnowledgeBase.remote(url)
        r = np.random.default_rng(seed * 100 + k)
        v = 0
        while not stop.is_set():
            pairs = [sample[i] for i in r.integers(0, len(sample), cfg.visit_obs)]
            rels = r.integers(0, 6, cfg.visit_obs)
            obs = [RelationObservation(s, o, ("In", "On", "Contain", "Support", "Proximity", "Disjoint")[int(x)],
                                       t0 + timedelta(seconds=v * 60 + i), f"load_w{k}_v{v}", "bench")
                   for i, ((s, o), x) in enumerate(zip(pairs, rels, strict=True))]
            a = time.perf_counter()
            try:
                kb.add_observations(obs)
            except Exception as exc:  # noqa: BLE001 - a failed write is counted and reported, not lost silently
                with lock:
                    errors.append(f"write: {exc}")
                continue
            with lock:
                write_ms.append((time.perf_counter() - a) * 1e3)
            written[k] += len(obs)
            v += 1

    def reader(k: int) -> None:
        kb = KnowledgeBase.remote(url)
        r = np.random.default_rng(seed * 1000 + k)
        while not stop.is_set():
            s, o = sample[int(r.integers(0, len(sample)))]
            a = time.perf_counter()
            try:
                kb.relation_counts(s, o)
            except Exception as exc:  # noqa: BLE001
                with lock:
                    errors.append(f"read: {exc}")
                continue
            with lock:
                read_ms.append((time.perf_counter() - a) * 1e3)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(writers)]
    threads += [threading.Thread(target=reader, args=(k,)) for k in range(readers)]
    start = time.perf_counter()
    cpu0, server0 = time.process_time(), process_cpu_s(server_pid)
    for t in threads:
        t.start()
    while (elapsed := time.perf_counter() - start) < duration:
        progress(f"kb --concurrency {name}: {writers} writers + {readers} readers", int(elapsed), int(duration))
        time.sleep(min(1.0, duration - elapsed))
    stop.set()
    for t in threads:
        t.join()
    wall = time.perf_counter() - start
    ops = max(len(write_ms) + len(read_ms), 1)
    client_cpu, server_cpu = (time.process_time() - cpu0) / ops * 1e3, (process_cpu_s(server_pid) - server0) / ops * 1e3
    read_back = int(base.backend.select_raw(COUNT_OBS)[0][0] or 0) - stored0
    total = sum(written)
    check = [sample[i] for i in np.random.default_rng(seed).integers(0, len(sample), 100)]
    index_ok = base.pair_memory(check) == base.pair_memory_from_observations(check)
    return {
        "backend": name, "stored_before": stored0, "writers": writers, "readers": readers,
        "duration_s": round(wall, 1), "written_obs": total, "read_back_obs": read_back, "lost": total - read_back,
        "errors": len(errors), "index_ok": index_ok,
        "write_p50_ms": _pct(write_ms, 50), "write_p95_ms": _pct(write_ms, 95),
        "lt_p50_ms": _pct(read_ms, 50), "lt_p95_ms": _pct(read_ms, 95),
        "write_obs_per_s": total / wall, "lt_queries_per_s": len(read_ms) / wall,
        "client_cpu_ms_per_op": client_cpu, "server_cpu_ms_per_op": server_cpu,
        "first_error": errors[0][:200] if errors else "",
    }


def run(options: BenchOptions, progress: Progress, config: LoadConfig | None = None) -> BenchResult:
    """Run the benchmark of the module docstring against each server."""
    cfg = config or LoadConfig()
    preload = cfg.quick_preload if options.quick else cfg.preload
    duration = cfg.quick_duration_s if options.quick else cfg.duration_s
    warmup = cfg.quick_warmup_s if options.quick else cfg.warmup_s
    work = Path(tempfile.mkdtemp(prefix="srp-bench-kb-load-"))
    rows = []
    try:
        ox_server = OxigraphServer(work / "oxigraph")
        url = ox_server.start()
        try:
            pid = ox_server.proc.pid if ox_server.proc else None
            sample = _warm_then_preload("oxigraph", url, lambda t: bulk_post_ntriples(ox_server.store_url, t), cfg,
                                        preload, warmup, options.seed, progress, pid)
            rows += [_load_server("oxigraph", url, sample, w, r, cfg, duration, options.seed, progress, pid)
                     for w, r in cfg.mixes]
        finally:
            ox_server.stop()
        if cfg.fuseki and fuseki.tools_missing() is None:
            fu = fuseki.FusekiServer(work / "fuseki", heap=cfg.fuseki_heap, jvm_flags=fuseki.COMPILE_HUGE)
            fu.start()
            try:
                url = fu.query_url.replace("://", f"://{fu.user}:{fu.password}@")
                auth = credentials_for(url)[1].header or ""
                pid = fu.proc.pid if fu.proc else None
                sample = _warm_then_preload("fuseki", url, lambda t: fuseki.bulk_post_ntriples(fu.data_url, t, auth),
                                            cfg, preload, warmup, options.seed, progress, pid)
                rows += [_load_server("fuseki", url, sample, w, r, cfg, duration, options.seed, progress, pid)
                         for w, r in cfg.mixes]
            finally:
                fu.stop()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    mixes = ", ".join(f"{w} writers + {r} readers" for w, r in cfg.mixes)
    notes = [
        f"per server, after {warmup:.0f} s of unmeasured warm-up (2 writers + 2 readers on pairs of their own) "
        f"and a bulk load up to {preload} stored observations, {mixes} (threads), {duration:.0f} s each, in that "
        f"order (the first mix starts at >= {preload} stored; stored_before says where each began); Fuseki: in-memory "
        f"dataset, basic auth, JVM -Xmx{cfg.fuseki_heap} with its default JIT; a write = one visit of {cfg.visit_obs} observations, one update request; "
        "a read = the long-term frequency query (relation_counts, from the memory index) of a random observed pair; "
        "index_ok: pair_memory of 100 sampled pairs from the index == aggregated over the observations afterwards; "
        "client/server CPU ms per op: CPU time of this process / of the server process over the mix, per request "
        "(write or read): the work a request costs, beside its wall latency, which includes waiting for a core",
    ]
    for r in rows:
        ok = r["lost"] == 0 and r["errors"] == 0 and r["index_ok"]
        notes.append(
            f"{r['backend']} {r['writers']}+{r['readers']}: written {r['written_obs']}, read back {r['read_back_obs']} "
            f"({'0 lost' if ok else 'LOST / ERRORS'}); "
            f"LT p95 {r['lt_p95_ms']:.1f} ms (< {cfg.target_p95_ms:.0f} ms: "
            f"{'met' if r['lt_p95_ms'] < cfg.target_p95_ms else 'NOT met'})"
        )
    notes.append(f"clients are Python threads in one process; machine: {os.cpu_count()} CPU cores shared with the "
                 f"servers, 1-min load average {load:.1f} at the end")
    return BenchResult(title="Knowledge base under load: many writers and readers on one server", rows=rows,
                       notes=notes)
