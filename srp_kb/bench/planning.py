"""``srp bench planning``: plan time for 5..40-object rearrangements (seed 3.5.3).

Symbolic rearrangements generated from the seed (every object re-placed on a random
surface or stacked on a random object); the default planner (Fast Downward) against
breadth-first search (pyperplan's BFS, the kind of STRIPS planner the dissertation used),
as a ratio. Goal: 40 objects in under 5 s by the default planner. A search that passes
its limit is reported as a timeout with the limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.planning import solve
from srp_kb.planning.cases import random_rearrangement
from srp_kb.planning.symbolic import apply_plan, unmet


@dataclass(frozen=True)
class PlanningBenchConfig:
    sizes: tuple[int, ...] = (5, 10, 20, 40)
    default_planner: str = "fast-downward"
    baseline_planner: str = "bfs"
    default_timeout_s: float = 60.0
    baseline_timeout_s: float = 60.0
    near_p: float = 0.2
    goal_s: float = 5.0


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    cfg = PlanningBenchConfig(baseline_timeout_s=10.0 if options.quick else 60.0)
    rows = []
    total = len(cfg.sizes) * 2
    done = 0
    for n in cfg.sizes:
        case = random_rearrangement(n, options.seed + n, near_p=cfg.near_p)
        problem = case.problem()
        row: dict[str, object] = {"objects": n, "goal_relations": len(problem.goal)}
        times = {}
        for key, planner, limit in (("default", cfg.default_planner, cfg.default_timeout_s),
                                    ("bfs", cfg.baseline_planner, cfg.baseline_timeout_s)):
            progress(f"{n} objects: {planner}", done, total)
            res = solve(problem, planner, timeout=limit)
            done += 1
            if res.status == "solved":
                reached = not unmet(apply_plan(case.start, problem.kinds,
                                               [(a.name, a.args) for a in res.plan]), problem.goal)
                row[f"{key}_s"] = round(res.time_s, 3)
                row[f"{key}_cpu_s"] = round(res.cpu_s, 3)
                row[f"{key}_plan_len"] = len(res.plan)
                row[f"{key}_reaches_goal"] = reached
                times[key] = res.time_s
            else:
                row[f"{key}_s"] = f"{res.status} ({limit:g} s)"
                row[f"{key}_plan_len"] = None
            if key == "default":
                row["planner"] = res.planner
        if "default" in times and "bfs" in times:
            row["bfs_over_default"] = round(times["bfs"] / max(times["default"], 1e-6), 2)
        elif "default" in times:
            row["bfs_over_default"] = f"> {cfg.baseline_timeout_s / max(times['default'], 1e-6):.1f}"
        rows.append(row)
    progress("done", total, total)
    big = next((r for r in rows if r["objects"] == max(cfg.sizes)), None)
    notes = [f"seeds: seed + n (seed {options.seed}); near pairs between objects sharing a surface "
             f"with p = {cfg.near_p}; *_s is wall-clock (translation/grounding included), *_cpu_s the CPU "
             "time of the planner and its subprocesses (the machine may be shared)"]
    if big is not None:
        t, c = big.get("default_s"), big.get("default_cpu_s")
        ok = isinstance(t, float) and t < cfg.goal_s
        notes.append(f"goal: {max(cfg.sizes)} objects under {cfg.goal_s:g} s by the default planner: "
                     f"{'met' if ok else 'NOT met'} (wall {t} s, CPU {c} s)")
    plots = [_plot(rows, cfg, options.out_dir)]
    return BenchResult("Planning: default planner vs breadth-first search", rows, plots, notes)


def _plot(rows: list[dict[str, object]], cfg: PlanningBenchConfig, out_dir: Path) -> Path:
    """Plan time against object count, both planners (a timeout drawn at its limit, hollow)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for key, label, limit in (("default", cfg.default_planner, cfg.default_timeout_s),
                              ("bfs", f"{cfg.baseline_planner} (pyperplan)", cfg.baseline_timeout_s)):
        xs = [r["objects"] for r in rows]
        ys = [r[f"{key}_s"] if isinstance(r[f"{key}_s"], float) else limit for r in rows]
        timed_out = [not isinstance(r[f"{key}_s"], float) for r in rows]
        line, = ax.plot(xs, ys, marker="o", label=label)
        ax.scatter([x for x, t in zip(xs, timed_out, strict=True) if t],
                   [y for y, t in zip(ys, timed_out, strict=True) if t], s=80, facecolors="white",
                   edgecolors=line.get_color(), zorder=3)
    ax.axhline(cfg.goal_s, color="grey", ls="--", lw=0.8, label=f"goal {cfg.goal_s:g} s")
    ax.set_xlabel("objects")
    ax.set_ylabel("plan time (s, wall)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "bench_planning.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
