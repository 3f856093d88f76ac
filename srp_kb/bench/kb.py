"""``srp bench kb``: insert rate and GOP memory query times at 10^4..10^6 observations.

For each back end (the embedded Oxigraph store, and a local ``oxigraph serve`` reached
over HTTP) the store is grown to each level N of stored relation observations. The
last ``batch`` observations of every level are written through the public API
(``KnowledgeBase.add_observations``, one all-or-nothing transaction) and give the
*insert rate*; the rest of the growth goes through the bulk path, one N-Triples file per
level (embedded: ``pyoxigraph.Store.bulk_load`` of the file, then ``optimize``; servers:
the graph store endpoint, ``POST /store?default&no_transaction`` on Oxigraph), reported
as the *bulk rate*. Generating the
records and their N-Triples text is excluded from both rates.

At each level the long-term (``relation_counts``, LT) and last-seen
(``last_seen``, ST) queries of seed 5.4.2 are timed for ``n_queries`` pairs that have
observations (median and 95th percentile), and one batched ``pair_memory`` call for 100
pairs from the memory index (``pair_memory``), beside the same 100 pairs aggregated over
the raw observations (``pair_memory_from_observations``, the pre-index query) and checked
equal. Goals: LT and ST medians under 50 ms at 10^6 on the embedded store (issue 2);
pair_memory(100) under 50 ms embedded and under 100 ms on a loopback server (issue 16).

Data: ``n_objects`` objects of which ``n_landmarks`` are landmarks; each observation's
object is a landmark with probability ``landmark_share`` (else any object), the subject
any other object, the relation uniform over the six GOP relations, the time uniform
over ``days`` days, the visit one of ``n_visits``.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from functools import partial
from pathlib import Path
from typing import TextIO

import numpy as np

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.kb import GOP_RELATIONS, KnowledgeBase, RelationObservation, fuseki
from srp_kb.kb.auth import credentials_for
from srp_kb.kb.embedded import EmbeddedBackend
from srp_kb.kb.memory import MARKER_LINE
from srp_kb.kb.records import observation_lines
from srp_kb.kb.remote import RemoteBackend
from srp_kb.kb.server import OxigraphServer, bulk_post_ntriples


@dataclass(frozen=True)
class KBBenchConfig:
    levels: tuple[int, ...] = (10**4, 10**5, 10**6)
    quick_levels: tuple[int, ...] = (10**4, 10**5)
    n_objects: int = 1000
    n_landmarks: int = 50
    landmark_share: float = 0.5
    n_visits: int = 100
    days: int = 30
    batch: int = 10_000        # observations in the measured transaction of each level
    bulk_chunk: int = 50_000   # observations per bulk-load request
    n_queries: int = 50
    target_ms: float = 50.0
    #: also run against Apache Jena Fuseki (when java and mvn, or its cached jar, are here)
    fuseki: bool = True


def synthetic_observations(rng: np.random.Generator, n: int, cfg: KBBenchConfig) -> list[RelationObservation]:
    """``n`` random relation observations (the data of the module docstring)."""
    subj = rng.integers(0, cfg.n_objects, n)
    obj = np.where(rng.random(n) < cfg.landmark_share, rng.integers(0, cfg.n_landmarks, n),
                   rng.integers(0, cfg.n_objects, n))
    obj = np.where(obj == subj, (obj + 1) % cfg.n_objects, obj)
    rel = rng.integers(0, len(GOP_RELATIONS), n)
    secs = rng.integers(0, cfg.days * 86400, n)
    visit = rng.integers(0, cfg.n_visits, n)
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    names = [f"obj_{i}" for i in range(cfg.n_objects)]
    return [
        RelationObservation(names[a], names[b], GOP_RELATIONS[r], t0 + timedelta(seconds=int(s)), f"visit_{v}", "bench")
        for a, b, r, s, v in zip(subj, obj, rel, secs, visit, strict=True)
    ]


def process_cpu_s(pid: int | None) -> float:
    """User + system CPU seconds of process ``pid`` so far (Linux /proc; nan elsewhere or without a pid)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


def _timed(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def _percentile(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q))


def _bench_backend(
    name: str, kb: KnowledgeBase, bulk: Callable[[Path], None], levels: tuple[int, ...], cfg: KBBenchConfig,
    rng: np.random.Generator, progress: Progress, work: Path,
) -> list[dict]:
    rows = []
    stored = 0
    sample: list[tuple[str, str]] = []
    for level in levels:
        to_bulk = max(level - stored - cfg.batch, 0)
        bulk_s = 0.0
        path = work / f"bulk-{name}.nt"
        with open(path, "w", encoding="utf-8") as f:
            # the store starts empty and every bulk line carries its index entry: the index is complete
            sample.extend(_write_observations(f, to_bulk, cfg, rng, 20, stored == 0, lambda done, lv=level, st=stored: progress(
                f"kb {name}: N-Triples to {lv:.0e}", st + done, lv)))
        bulk_s = _timed(partial(bulk, path))  # one bulk load of the level's file
        path.unlink()
        stored += to_bulk
        n = level - stored
        obs = synthetic_observations(rng, n, cfg)
        sample.extend((o.subject, o.object) for o in obs[:: max(n // 20, 1)])
        insert_s = _timed(partial(kb.add_observations, obs))
        stored += n
        progress(f"kb {name}: queries at {level:.0e}", level, level)
        pairs = [sample[i] for i in rng.choice(len(sample), size=min(cfg.n_queries, len(sample)), replace=False)]
        kb.relation_counts(*pairs[0])  # warm up
        lt = [_timed(partial(kb.relation_counts, *p)) * 1e3 for p in pairs]
        st = [_timed(partial(kb.last_seen, *p)) * 1e3 for p in pairs]
        hundred = [sample[i] for i in rng.choice(len(sample), size=min(100, len(sample)), replace=False)]
        mem_ms = _timed(partial(kb.pair_memory, hundred)) * 1e3
        agg_ms = _timed(partial(kb.pair_memory_from_observations, hundred)) * 1e3
        assert kb.relation_counts(*pairs[0]), "a sampled pair has no observations"
        assert kb.pair_memory(hundred) == kb.pair_memory_from_observations(hundred), "index != observations"
        rows.append({
            "backend": name, "stored": level,
            "insert_obs_per_s": n / insert_s,
            "bulk_obs_per_s": (to_bulk / bulk_s) if bulk_s else None,
            "lt_median_ms": statistics.median(lt), "lt_p95_ms": _percentile(lt, 95),
            "st_median_ms": statistics.median(st), "st_p95_ms": _percentile(st, 95),
            "pair_memory_100_ms": mem_ms, "aggregate_100_ms": agg_ms,
        })
    return rows


def _bench_fuseki(work: Path, levels: tuple[int, ...], cfg: KBBenchConfig, rng: np.random.Generator,
                  progress: Progress) -> list[dict]:
    """The same levels against Fuseki (in-memory dataset, basic auth; credentials in the URL)."""
    server = fuseki.FusekiServer(work / "fuseki", heap="4g", jvm_flags=fuseki.COMPILE_HUGE)  # the JVM's own tuning (C2)
    server.start()
    try:
        url = server.query_url.replace("://", f"://{server.user}:{server.password}@")
        kb = KnowledgeBase(RemoteBackend(url, timeout_s=900.0))  # 10^4-observation inserts: minutes here
        auth = credentials_for(url)[1].header or ""
        return _bench_backend(
            "fuseki", kb, lambda path: _post_file(path, lambda t: fuseki.bulk_post_ntriples(server.data_url, t, auth)),
            levels, cfg, rng, progress, work,
        )
    finally:
        server.stop()


def _plot(rows: list[dict], out: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    for backend in sorted({r["backend"] for r in rows}):
        rs = [r for r in rows if r["backend"] == backend]
        xs = [r["stored"] for r in rs]
        ax.plot(xs, [r["lt_median_ms"] for r in rs], "o-", label=f"{backend} LT")
        ax.plot(xs, [r["st_median_ms"] for r in rs], "s--", label=f"{backend} last seen")
    ax.axhline(50, color="grey", lw=0.8, ls=":", label="50 ms goal")
    ax.set_xscale("log")
    ax.set_xlabel("stored relation observations")
    ax.set_ylabel("median query time (ms)")
    ax.set_title("GOP memory queries")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def run(options: BenchOptions, progress: Progress, config: KBBenchConfig | None = None) -> BenchResult:
    """Run the benchmark of the module docstring on both back ends."""
    if options.concurrency:
        from srp_kb.bench.kb_load import run as run_load

        return run_load(options, progress)
    cfg = config or KBBenchConfig()
    levels = cfg.quick_levels if options.quick else cfg.levels
    rng = np.random.default_rng(options.seed)
    rows: list[dict] = []
    work = Path(tempfile.mkdtemp(prefix="srp-bench-kb-"))
    try:
        kb = KnowledgeBase.embedded(work / "embedded")
        backend = kb.backend
        assert isinstance(backend, EmbeddedBackend)
        try:
            rows += _bench_backend("embedded", kb, backend.bulk_load_file, levels, cfg, rng, progress, work)
        finally:
            kb.close()
        server = OxigraphServer(work / "server")
        url = server.start()
        try:
            kb = KnowledgeBase.remote(url)
            rows += _bench_backend(
                "server", kb, lambda path: _post_file(path, lambda t: bulk_post_ntriples(server.store_url, t)), levels,
                cfg, rng, progress, work
            )
        finally:
            server.stop()
        if cfg.fuseki and fuseki.tools_missing() is None:
            rows += _bench_fuseki(work, levels, cfg, rng, progress)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    top = max(levels)
    emb = next(r for r in rows if r["backend"] == "embedded" and r["stored"] == top)
    met = emb["lt_median_ms"] < cfg.target_ms and emb["st_median_ms"] < cfg.target_ms
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes = [
        f"insert: one add_observations transaction of {cfg.batch} observations per level; bulk: "
        "one N-Triples file per level: pyoxigraph bulk_load of the file + optimize (embedded), POSTs of 500 000 lines "
        "(server: /store?default&no_transaction; Fuseki: /ds/data?default)",
        f"data: {cfg.n_objects} objects ({cfg.n_landmarks} landmarks, object a landmark with p="
        f"{cfg.landmark_share}), 6 relations, {cfg.days} days, {cfg.n_visits} visits, seed {options.seed}",
        f"queries: {cfg.n_queries} observed pairs per level; pair_memory: one query (one round trip) for 100 pairs "
        "from the memory index; aggregate: the same 100 pairs aggregated over the raw observations (checked equal)",
        f"goal at {top:.0e} embedded: LT {emb['lt_median_ms']:.2f} ms, last seen {emb['st_median_ms']:.2f} ms "
        f"(< {cfg.target_ms:.0f} ms: {'met' if met else 'NOT met'})",
        f"machine: {os.cpu_count()} CPU cores, 1-min load average {load:.1f} at the end (shared)",
    ]
    for r in (r for r in rows if r["stored"] == top):
        goal = cfg.target_ms if r["backend"] == "embedded" else 2 * cfg.target_ms
        notes.append(f"pair_memory(100 pairs) at {top:.0e} on {r['backend']}: {r['pair_memory_100_ms']:.1f} ms "
                     f"(< {goal:.0f} ms: {'met' if r['pair_memory_100_ms'] < goal else 'NOT met'})")
    plot = _plot(rows, options.out_dir / "bench_kb.png")
    return BenchResult(
        title="Knowledge base: insert rate and GOP memory queries", rows=rows,
        plots=[plot] if plot else [], notes=notes,
    )


def write_ntriples_file(path: Path, level: int, cfg: KBBenchConfig, rng: np.random.Generator,
                        progress: Progress | None = None) -> list[tuple[str, str]]:
    """Write ``level`` synthetic observations (with their index entries and the index marker)
    as one N-Triples file for a bulk load; returns sampled observed pairs."""
    with open(path, "w", encoding="utf-8") as f:
        return _write_observations(f, level, cfg, rng, 500, True, None if progress is None else (
            lambda done: progress(f"kb: N-Triples for {level:.0e}", done, level)))


def _write_observations(f: TextIO, count: int, cfg: KBBenchConfig, rng: np.random.Generator, per_chunk: int,
                        marker: bool, report: Callable[[int], None] | None) -> list[tuple[str, str]]:
    """Write ``count`` synthetic observations (N-Triples, index entries included; the index
    marker first when ``marker``) to ``f`` in chunks; returns about ``per_chunk`` sampled
    observed pairs per chunk."""
    if marker:
        f.write(MARKER_LINE + "\n")
    sample: list[tuple[str, str]] = []
    done = 0
    while done < count:
        n = min(cfg.bulk_chunk, count - done)
        obs = synthetic_observations(rng, n, cfg)
        sample.extend((o.subject, o.object) for o in obs[:: max(n // per_chunk, 1)])
        f.write("\n".join(observation_lines(obs)) + "\n")
        done += n
        if report:
            report(done)
    return sample


def bulk_load_file(folder: Path, path: Path) -> None:
    """Load an N-Triples file into a new embedded store with pyoxigraph's bulk loader (one
    pass, not transactional), then compact it (``Store.optimize``): 10^6 observations in
    ~10 min at load 15 here, where 20 chunked ``bulk_load`` calls took 37 min at load 25
    and left many uncompacted files (range scans 3x slower until optimised)."""
    import pyoxigraph as ox

    store = ox.Store(str(folder))
    store.bulk_load(path=str(path), format=ox.RdfFormat.N_TRIPLES, to_graph=ox.DefaultGraph(), lenient=True)
    store.optimize()
    del store


def _post_file(path: Path, post: Callable[[str], None], lines_per_post: int = 500_000) -> None:
    buf: list[str] = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            buf.append(line)
            if len(buf) >= lines_per_post:
                post("".join(buf))
                buf = []
    if buf:
        post("".join(buf))


def pair_memory_at(level: int, folder: Path, *, repeats: int = 20, seed: int = 0, fuseki_heap: str | None = None,
                   fuseki_tdb2: bool = False, cfg: KBBenchConfig | None = None,
                   progress: Progress | None = None) -> list[dict]:
    """pair_memory of 100 random observed pairs at ``level`` stored observations: on the
    embedded store, on ``oxigraph serve`` on the same store folder, and (``fuseki_heap``
    given, e.g. ``"8g"``, and java here) on Fuseki loaded with the same triples: median and
    max wall ms and mean client and server CPU ms (/proc: 10 ms ticks) of ``repeats`` calls, each on a fresh sample,
    index vs the raw aggregate (checked equal).

    The store is built by :func:`bulk_load_file` from ``folder/obs.nt`` (both kept: a second
    call with the same folder and level reuses them). ``fuseki_tdb2``: Fuseki serves a TDB2
    database ``folder/tdb2`` bulk-loaded from the same file by ``tdb2.tdbloader`` (kept
    too) instead of an in-memory dataset loaded over HTTP (11 M triples at 10^6).
    """
    cfg = cfg or KBBenchConfig()
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    nt, store_dir = folder / "obs.nt", folder / "store"
    if not nt.is_file() or not store_dir.is_dir():
        sample = write_ntriples_file(nt, level, cfg, rng, progress)
        shutil.rmtree(store_dir, ignore_errors=True)
        bulk_load_file(store_dir, nt)
    else:  # the same seed gives the same first observations: the sample of the kept store
        n = min(cfg.bulk_chunk, level)
        sample = [(o.subject, o.object) for o in synthetic_observations(rng, n, cfg)[:: max(n // 500, 1)]]
    rows = []

    def measure(name: str, base: KnowledgeBase, pid: int | None) -> None:
        base.pair_memory(sample[:100])  # warm up (and learn the server's dialect)
        for label, fn in (("index", base.pair_memory), ("aggregate", base.pair_memory_from_observations)):
            wall = []
            c, s = time.process_time(), process_cpu_s(pid)
            for _ in range(repeats):
                hundred = [sample[i] for i in rng.choice(len(sample), size=100, replace=False)]
                t = time.perf_counter()
                fn(hundred)
                wall.append((time.perf_counter() - t) * 1e3)
            cpu, server = (time.process_time() - c) / repeats * 1e3, (process_cpu_s(pid) - s) / repeats * 1e3
            rows.append({"backend": name, "stored": stored, "query": label, "wall_median_ms": statistics.median(wall),
                         "wall_max_ms": max(wall), "client_cpu_mean_ms": cpu,
                         "server_cpu_mean_ms": server if pid else None})
        check = [sample[i] for i in rng.choice(len(sample), size=100, replace=False)]
        assert base.pair_memory(check) == base.pair_memory_from_observations(check), "index != observations"

    kb = KnowledgeBase.embedded(store_dir)
    stored = int(kb.backend.select_raw("SELECT (COUNT(*) AS ?n) WHERE { ?x a srp:RelationObservation }")[0][0] or 0)
    measure("embedded", kb, None)
    kb.close()
    server = OxigraphServer(store_dir)
    url = server.start()
    try:
        measure("oxigraph serve", KnowledgeBase.remote(url), server.proc.pid if server.proc else None)
    finally:
        server.stop()
    if fuseki_heap and fuseki.tools_missing() is None:
        tdb2 = folder / "tdb2" if fuseki_tdb2 else None
        if tdb2 is not None and not (tdb2 / ".loaded").is_file():  # the marker: a whole load
            shutil.rmtree(tdb2, ignore_errors=True)
            fuseki.tdb2_load(tdb2, nt, heap=fuseki_heap)
            (tdb2 / ".loaded").touch()
        fu = fuseki.FusekiServer(folder / "fuseki", heap=fuseki_heap, jvm_flags=fuseki.COMPILE_HUGE, tdb2=tdb2)
        fu.start()
        try:
            url = fu.query_url.replace("://", f"://{fu.user}:{fu.password}@")
            auth = credentials_for(url)[1].header or ""
            if tdb2 is None:
                _post_file(nt, lambda text: fuseki.bulk_post_ntriples(fu.data_url, text, auth))
            measure("fuseki tdb2" if tdb2 else "fuseki", KnowledgeBase(RemoteBackend(url, timeout_s=900.0)),
                    fu.proc.pid if fu.proc else None)
        finally:
            fu.stop()
    return rows
