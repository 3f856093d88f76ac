"""``srp bench gop``: GOP as one Pyro program (seed 5.4.2, issue 15).

1. Loopy BP over the factors traced from :func:`models.gop_model.gop_model` against exact
   marginals of the same model (variable elimination over every traced table; the tests check
   it equals Pyro's ``TraceEnum_ELBO.compute_marginals``) on small random graphs: complete
   graphs (every triplet) of 3-5 objects of random ontology classes with F_CS from the
   ontology, alone or with the memories (LT counts, ST times) of visits to random worlds;
   and two harder families: random memories that may contradict each other, and
   uniform-random F_CS tables (every relation plausible for every pair, which the ontology
   never gives). Target: max marginal error <= 0.05.
   Each graph is solved by each of ``methods``: loopy BP, fractional BP (``rho``), and BP
   conditioned on ``clamp`` pair variables (:mod:`models.gop_clamp`), and by the production
   inference (:func:`models.gop.production_marginals`: blocked Gibbs over the same traced
   factors up to ``GopConfig.gibbs_objects`` objects, :mod:`models.gop_gibbs`).
2. GOP time (the path ``srp where`` / ``srp find`` run, :func:`models.gop.gop_marginals` with the
   production :class:`models.gop.GopConfig`) for 10, 20, 50 and 100 objects: tables, trace, BP
   (the production call samples at 10 objects, column ``inference``);
   iterations to the production tolerance; wall and CPU seconds, and the growth exponent.
"""

from __future__ import annotations

import math
import os
import random
import time
from dataclasses import dataclass
from datetime import datetime, timedelta

from srp_kb.bench.base import BenchOptions, BenchResult, Progress

FAMILIES = ("ontology F_CS", "ontology F_CS + memories of random worlds",
            "ontology F_CS + random memories", "uniform-random F_CS")


@dataclass(frozen=True)
class GopBenchConfig:
    small: tuple[tuple[int, int], ...] = ((3, 20), (4, 20), (5, 6))  # (objects, graphs)
    sizes: tuple[int, ...] = (10, 20, 50, 100)
    memories: int = 4  # remembered pairs per graph of the random-memory family
    visits: int = 3  # past visits per graph of the world-memory family
    target_error: float = 0.05
    # (rho, clamp) of the BP variants compared: loopy BP, fractional BP, BP conditioned on clamped pairs
    methods: tuple[tuple[float, int], ...] = ((1.0, 0), (0.85, 0), (0.75, 0), (1.0, 3), (0.85, 3), (0.75, 3))
    timed_clamps: tuple[tuple[float, int], ...] = ((1.0, 0),)  # other variants timed at every size (loopy BP)


def _objects(rng: random.Random, n: int, classes: list[str]):
    from models.gop import GopObject

    return [GopObject(f"o{i}", rng.choice(classes)) for i in range(n)]


def _random_memory(rng: random.Random, objs, count: int, now: datetime):
    """``count`` remembered pairs with a random relation each (may contradict each other)."""
    from models.gop import RELATIONS, PairMemory

    memory = {}
    for _ in range(count):
        a, b = rng.sample(range(len(objs)), 2)
        rel = rng.choice(RELATIONS)
        memory[(objs[a].id, objs[b].id)] = PairMemory({rel: rng.randint(1, 20)},
                                                      {rel: now - timedelta(minutes=rng.uniform(0, 600))})
    return memory


def world_memory(rng: random.Random, objs, visits: int, now: datetime, p_held: float = 0.6,
                 p_near: float = 0.3):
    """What ``visits`` looks at random worlds leave: each visit a random support forest (an object
    in / on an earlier one with ``p_held``), every pair's relation read as
    :func:`srp_kb.tasks.memories.pair_relations` reads a scene (In / On through the chain, the
    link into that ancestor deciding which), Proximity with ``p_near`` otherwise, else Disjoint."""
    from models.gop import PairMemory

    n = len(objs)
    counts: dict[tuple[str, str], dict[str, int]] = {}
    seen: dict[tuple[str, str], dict[str, datetime]] = {}
    for _ in range(visits):
        order = rng.sample(range(n), n)
        parent, kind = {}, {}
        for k, i in enumerate(order):
            if k and rng.random() < p_held:
                parent[i], kind[i] = rng.choice(order[:k]), rng.choice(("In", "On"))
        near = {(a, b) for a in range(n) for b in range(a + 1, n) if rng.random() < p_near}
        when = now - timedelta(minutes=rng.uniform(0, 600))
        for a in range(n):
            above, c = {}, a
            while c in parent:
                above[parent[c]] = kind[c]
                c = parent[c]
            for b in range(n):
                if b == a:
                    continue
                rel = above.get(b)
                if rel is None:
                    c, held = b, False
                    while c in parent and not held:
                        held, c = parent[c] == a, parent[c]
                    if held:
                        continue  # recorded from b's side
                    rel = "Proximity" if (min(a, b), max(a, b)) in near else "Disjoint"
                key = (objs[a].id, objs[b].id)
                counts.setdefault(key, {})[rel] = counts.get(key, {}).get(rel, 0) + 1
                last = seen.setdefault(key, {})
                last[rel] = max(last.get(rel, when), when)
    return {k: PairMemory(counts[k], seen[k]) for k in counts}


def _uniform_cs(rng: random.Random):
    cache: dict[tuple[str, str, str], float] = {}

    def commonsense(a: str, r: str, b: str) -> float:
        return cache.setdefault((a, r, b), rng.random() ** 2)

    return commonsense


def _accuracy(cfg: GopBenchConfig, seed: int, progress: Progress, total: int) -> list[dict[str, object]]:
    from models.gop import GopConfig, build_graph, loopy_bp, production_marginals
    from models.gop_bp import contract_marginals
    from models.gop_model import trace_factors
    from srp_kb.scene.catalog import get_catalog

    catalog = get_catalog()
    classes = list(catalog.object_classes)
    now = datetime(2026, 11, 1, 12, 0)
    rows = []
    done = 0
    for family in FAMILIES:
        for n, graphs in cfg.small:
            rng = random.Random(seed * 1000 + n)
            every = (*cfg.methods, PRODUCTION)
            errors: dict[object, list[float]] = {m: [] for m in every}
            agree = dict.fromkeys(every, 0)
            bp_s = dict.fromkeys(every, 0.0)
            for _ in range(graphs):
                objs = _objects(rng, n, classes)
                memory = {}
                if family == FAMILIES[1]:
                    memory = world_memory(rng, objs, cfg.visits, now)
                elif family == FAMILIES[2]:
                    memory = _random_memory(rng, objs, cfg.memories, now)
                cs = _uniform_cs(rng) if family == FAMILIES[3] else catalog.commonsense
                g = build_graph(objs, cs, memory, now)
                ex = contract_marginals(trace_factors(g.data))["R"]
                for m in every:
                    t0 = time.process_time()
                    if m == PRODUCTION:  # what srp where / srp find run (Gibbs up to gibbs_objects objects, else BP)
                        bp = production_marginals(g, GopConfig()).double()
                    else:
                        bp = loopy_bp(g, GopConfig(rho=m[0], clamp=m[1], gibbs_objects=0)).double()
                    bp_s[m] += time.process_time() - t0
                    errors[m].append(float((bp - ex).abs().max()))
                    agree[m] += int(bool((bp.argmax(-1) == ex.argmax(-1)).all()))
            done += 1
            progress(f"BP vs exact: {family}, {n} objects", done, total)
            for m in every:
                e = errors[m]
                rho, clamp = (None, None) if m == PRODUCTION else m
                rows.append({"graphs": family, "objects": n, "pair_variables": n * (n - 1) // 2,
                             "triplets": math.comb(n, 3), "samples": graphs, "method": _method_name(m),
                             "rho": rho, "clamp": clamp,
                             "max_error": round(max(e), 4), "mean_max_error": round(sum(e) / len(e), 4),
                             "same_argmax": f"{agree[m]}/{graphs}", "bp_cpu_ms": round(1000 * bp_s[m] / graphs, 1),
                             "target_met": max(e) <= cfg.target_error})
    return rows


PRODUCTION = "production"


def _method_name(m: object, production: object | None = None) -> str:
    """A method's row name; the production inference is named by what ``production`` (default: the
    production :class:`models.gop.GopConfig`) runs on the bench's small graphs: loopy BP with the sampler off."""
    if m == PRODUCTION:
        from models.gop import GopConfig

        k = (production or GopConfig()).gibbs_objects  # type: ignore[attr-defined]
        return f"production (Gibbs up to {k} objects)" if k > 0 else "production (loopy BP)"
    rho, clamp = m  # type: ignore[misc]
    return ("loopy BP" if rho == 1.0 else f"fractional BP rho={rho}") + (f", clamped on {clamp} pairs" if clamp else "")


def _timing(cfg: GopBenchConfig, seed: int, progress: Progress, done: int, total: int) -> list[dict[str, object]]:
    from models.gop import GopConfig, bp_run, build_graph, gop_marginals
    from models.gop_model import trace_factors
    from srp_kb.scene.catalog import get_catalog

    catalog = get_catalog()
    classes = list(catalog.object_classes)
    now = datetime(2026, 11, 1, 12, 0)
    production = GopConfig()
    rows = []
    for n in cfg.sizes:
        rng = random.Random(seed + n)
        objs = _objects(rng, n, classes)
        memory = world_memory(rng, objs, 3, now)
        c0 = time.process_time()
        g = build_graph(objs, catalog.commonsense, memory, now)
        c1 = time.process_time()
        traced = trace_factors(g.data)
        c2 = time.process_time()
        run = bp_run(g, production)  # trace + BP, for the iteration count
        c3 = time.process_time()
        w4, c4 = time.perf_counter(), time.process_time()
        gop_marginals(objs, catalog.commonsense, memory, now, production)  # the whole public call
        w5, c5 = time.perf_counter(), time.process_time()
        from models.gop_clamp import budget_clamp

        used = budget_clamp(traced, production.clamp, production.clamp_budget) if production.clamp_budget else production.clamp
        rows.append({"objects": n, "pair_variables": g.data.num_pairs, "triplets": int(traced.factors[-1].count),
                     "clamped": used, "inference": "Gibbs" if n <= production.gibbs_objects else "BP",
                     "tol": production.tol, "iterations": run.iterations, "converged": run.converged,
                     "tables_cpu_s": round(c1 - c0, 3), "trace_cpu_s": round(c2 - c1, 3),
                     "trace_and_bp_cpu_s": round(c3 - c2, 3), "gop_marginals_s": round(w5 - w4, 3),
                     "gop_marginals_cpu_s": round(c5 - c4, 3), "variant": "production"})
        # the production variant against loopy BP (timed_clamps) at every size
        for rho, clamp in cfg.timed_clamps:
            w6, c6 = time.perf_counter(), time.process_time()
            run = bp_run(g, GopConfig(rho=rho, clamp=clamp, gibbs_objects=0))
            w7, c7 = time.perf_counter(), time.process_time()
            rows.append({"objects": n, "pair_variables": g.data.num_pairs,
                         "triplets": int(traced.factors[-1].count), "clamped": clamp, "inference": "BP",
                         "tol": production.tol,
                         "iterations": run.iterations, "converged": run.converged,
                         "tables_cpu_s": None, "trace_cpu_s": None,
                         "trace_and_bp_cpu_s": round(c7 - c6, 3), "gop_marginals_s": round(w7 - w6, 3),
                         "gop_marginals_cpu_s": None, "variant": f"rho={rho}, clamp={clamp}"})
        done += 1
        progress(f"GOP time: {n} objects", done, total)
    return rows


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    from models.gop import GopConfig

    cfg = GopBenchConfig()
    if options.quick:
        cfg = GopBenchConfig(small=((3, 5), (4, 8), (5, 2)))
    total = len(FAMILIES) * len(cfg.small) + len(cfg.sizes)
    acc = _accuracy(cfg, options.seed, progress, total)
    timing = _timing(cfg, options.seed, progress, len(FAMILIES) * len(cfg.small), total)
    progress("done", total, total)
    notes = []
    production = GopConfig()
    for m in (*cfg.methods, PRODUCTION):
        name = _method_name(m)
        per = {fam: max(float(r["max_error"]) for r in acc if r["graphs"] == fam and r["method"] == name)
               for fam in FAMILIES}
        worst = max(per.values())
        tag = (f" (production GopConfig: blocked Gibbs, {production.gibbs.chains} chains x {production.gibbs.sweeps} "
               f"sweeps, up to {production.gibbs_objects} objects)") if m == PRODUCTION and production.gibbs_objects else ""
        notes.append(f"{name}{tag}: worst max marginal error against exact "
                     + ", ".join(f"{fam} {w:.4f}" for fam, w in per.items())
                     + f"; target <= {cfg.target_error} {'met' if worst <= cfg.target_error else 'NOT met'} "
                     f"on all families")
    notes.append("loopy BP reaches the same fixed point from random message initialisations (checked on the "
                 "uniform-random 5-object graphs): the error is the Bethe approximation's, not the schedule's. Kikuchi clusters over the LC triplets are "
                 "the Bethe approximation here (two triplets share at most one pair variable); the smallest clusters "
                 "that cover GOP's short loops are object quadruples (6 pair variables, 6^6 joint states, C(n, 4) of "
                 "them: 3.9e6 at 100 objects)")
    # the growth of BP's cost: the sizes above the sampler's bound (it solves the smaller graphs)
    t = {int(r["objects"]): float(r["gop_marginals_cpu_s"]) for r in timing
         if r["variant"] == "production" and int(r["objects"]) > production.gibbs_objects}
    lo, hi = (min(t), max(t)) if t else (0, 0)
    if len(t) > 1 and t[lo] > 0:
        growth = math.log(t[hi] / t[lo]) / math.log(hi / lo)
        notes.append(f"GOP CPU time (production GopConfig: rho={production.rho}, clamp={production.clamp} within "
                     f"clamp_budget={production.clamp_budget} factor copies (column clamped), "
                     f"tol={production.tol}) grows as "
                     f"objects^{growth:.2f} from {lo} to {hi} objects (triplets grow as objects^3); BP is vectorised "
                     "over all factors of a kind and runs single-threaded")
    load = os.getloadavg()
    notes.append(f"machine load (1/5/15 min) at the end: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on "
                 f"{os.cpu_count()} cores (a shared machine: wall times inflate with it, CPU times less)")
    notes.append("exact = variable elimination over every factor traced from the model (torch.einsum, "
                 "opt_einsum path); tests/test_gop.py checks it equals Pyro's TraceEnum_ELBO.compute_marginals "
                 "on the sequential form of the same model; *_s wall-clock, *_cpu_s process CPU time")
    return BenchResult("GOP: one Pyro program (issue 15)", acc + timing, [], notes)
