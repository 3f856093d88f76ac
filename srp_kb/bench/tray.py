"""``srp bench tray``: the ten tray-setting experiments of seed 3.6.2, plus fault injection.

Five goals (scenes/tabletop/goal_<name>.yaml), two starts each (start_<name>_a/b.yaml):
teach the goal, then do it from the start, each experiment in a scratch KB. Goal of the
dissertation: 10 of 10. Two fault-injection runs (the first grasp slips; an object is
knocked off the tray mid-task) must still reach the goal by replanning. The ten experiments
run with ground-truth perception and again with DIGEST perception (``TrayBenchConfig.perceptions``);
the fault runs with both as well (``fault_perceptions``). ``--generated N`` runs N generated
tasks instead (:mod:`srp_kb.bench.tray_generated`).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.kb import KnowledgeBase
from srp_kb.paths import scenes_dir
from srp_kb.sim.faults import FaultInjection
from srp_kb.tasks.srp import DoConfig, do, teach

GOALS = ("breakfast", "cereal", "coffee", "dinner", "snack")


@dataclass(frozen=True)
class TrayBenchConfig:
    """Which experiments, with which perceptions ("oracle" | "digest")."""

    goals: tuple[str, ...] = GOALS
    starts: tuple[str, ...] = ("a", "b")
    #: the ten experiments run once per perception listed (oracle rows, then DIGEST rows)
    perceptions: tuple[str, ...] = ("oracle", "digest")
    #: (goal, start) of the fault-injection runs; --quick runs the first only
    fault_scenarios: tuple[tuple[str, str], ...] = (("dinner", "a"), ("snack", "a"))
    fault_perceptions: tuple[str, ...] = ("oracle", "digest")
    #: the knock-off fires after this many completed primitives (pick + place of one object)
    knock_off_after: int = 2
    max_replans: int = 5
    #: kept for callers of the single-perception form: when set, the only perception
    perception: str | None = None


def _teach(goal: str, perception: str, seed: int, folder: Path) -> dict[str, Any]:
    """Teach ``goal`` once into a KB at ``folder`` (each start gets a copy): the taught
    goal, whether its perceived graph equalled the true one, and the CPU / wall seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    with KnowledgeBase.embedded(folder) as kb:
        taught = teach(kb, scenes_dir() / "tabletop" / f"goal_{goal}.yaml", goal, oracle=perception == "oracle",
                       seed=seed)
    comparison = taught.get("comparison") or {}
    return {"cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0,
            "graph_ok": bool(comparison.get("equal", True)),
            "graph_diff": len(comparison.get("extra", [])) + len(comparison.get("missing", []))}


def _experiment(goal: str, start: str, perception: str, cfg: TrayBenchConfig, seed: int, taught_kb: Path,
                taught: dict[str, Any], faults: FaultInjection | None = None, label: str = "") -> dict[str, Any]:
    tab = scenes_dir() / "tabletop"
    with tempfile.TemporaryDirectory(prefix="srp-tray-") as tmp:
        kb_dir = Path(tmp) / "kb"
        shutil.copytree(taught_kb, kb_dir)
        t0, c0 = time.perf_counter(), time.process_time()
        with KnowledgeBase.embedded(kb_dir) as kb:
            out = do(kb, goal, tab / f"start_{goal}_{start}.yaml", oracle=perception == "oracle", seed=seed,
                     faults=faults, config=DoConfig(max_replans=cfg.max_replans))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    failures = [f"{a['action']}({', '.join(a['args'])}): {a['reason']}" for a in out["actions"] if not a["ok"]]
    check = out.get("perception_check", {}).get("start", {})
    return {
        "experiment": label or f"{goal}_{start}", "perception": out["perception"], "success": out["success"],
        "goal_relations": len(out["goal"]), "satisfied": len(out["satisfied"]),
        "plan_len": len(out["plan"]), "executed": out["executed"], "replans": out["replans"],
        "taught_graph_ok": taught["graph_ok"], "start_graph_ok": bool(check.get("equal", True)),
        "full_perceptions": out.get("full_perceptions", 0),
        "sim_time_s": out["sim_time_s"], "teach_cpu_s": round(taught["cpu_s"], 1),
        "do_cpu_s": round(cpu, 1), "do_wall_s": round(wall, 1),
        "first_failure": failures[0] if failures else "",
    }


def run(options: BenchOptions, progress: Progress, config: TrayBenchConfig | None = None) -> BenchResult:
    if options.generated > 0:   # --generated N: the generated tasks instead of the shipped ten
        from srp_kb.bench.tray_generated import run as run_generated

        return run_generated(options, progress)
    import torch

    cfg = config or TrayBenchConfig()
    perceptions = (cfg.perception,) if cfg.perception else cfg.perceptions
    fault_perceptions = (cfg.perception,) if cfg.perception else cfg.fault_perceptions
    goals = cfg.goals[:2] if options.quick else cfg.goals
    starts = cfg.starts[:1] if options.quick else cfg.starts
    runs: list[tuple[str, str, str, FaultInjection | None, str]] = []
    for perception in perceptions:
        for g in goals[:1] if options.quick and perception != "oracle" else goals:
            runs += [(g, s, perception, None, "") for s in starts]
    for perception in fault_perceptions:
        for goal, start in cfg.fault_scenarios[:1] if options.quick else cfg.fault_scenarios:
            tag = "" if perception == "oracle" else f", {perception}"
            runs.append((goal, start, perception, FaultInjection(slip_first_grasp=True),
                         f"fault: first grasp slips ({goal}_{start}{tag})"))
            runs.append((goal, start, perception, FaultInjection(knock_off_after_action=cfg.knock_off_after),
                         f"fault: knocked off the tray after {cfg.knock_off_after} primitives ({goal}_{start}{tag})"))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the machine is shared; one thread avoids OpenMP oversubscription
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix="srp-tray-taught-") as taught_dir:
            taught: dict[tuple[str, str], dict[str, Any]] = {}
            for i, (goal, start, perception, faults, label) in enumerate(runs):
                progress(label or f"{goal}_{start} ({perception})", i, len(runs))
                folder = Path(taught_dir) / f"{goal}_{perception}"
                if (goal, perception) not in taught:
                    taught[goal, perception] = _teach(goal, perception, options.seed, folder)
                rows.append(_experiment(goal, start, perception, cfg, options.seed, folder,
                                        taught[goal, perception], faults, label))
    finally:
        torch.set_num_threads(threads)
    progress("done", len(runs), len(runs))
    notes = []
    for perception in perceptions:
        plain = [r for r in rows if not str(r["experiment"]).startswith("fault") and r["perception"] == perception]
        if plain:
            extra = ""
            if perception != "oracle":
                extra = (f"; taught graph = true graph in {sum(r['taught_graph_ok'] for r in plain)}/{len(plain)}, "
                         f"start graph in {sum(r['start_graph_ok'] for r in plain)}/{len(plain)}; "
                         f"mean do time {sum(r['do_cpu_s'] for r in plain) / len(plain):.0f} CPU-s")
            notes.append(f"tray experiments, {perception} perception: {sum(r['success'] for r in plain)}/{len(plain)}"
                         f" reached the goal (dissertation: 10/10){extra}")
    fault = [r for r in rows if str(r["experiment"]).startswith("fault")]
    if fault:
        notes.append(f"fault-injection runs: {sum(r['success'] for r in fault)}/{len(fault)} reached the goal by "
                     f"replanning (replans: {', '.join(str(r['replans']) for r in fault)})")
    notes += [
        "each goal is taught once per perception and done from both starts (a copy of the taught KB each); "
        "success is checked on the simulator's ground truth",
        "DIGEST perception: a full DIGEST perception of the table at the start (and after a failed action), then "
        "belief tracking: DIGEST on the placed object's detection, a depth check of every other object, "
        "relations with hysteresis (srp_kb.tasks.tracking)",
        "sim_time_s is simulated robot time; *_cpu_s CPU seconds of this process (torch on 1 thread), do_wall_s "
        "wall seconds of do on the shared machine",
    ]
    return BenchResult("SRP tray setting (3.6.2): teach a goal, do it from two starts", rows, [], notes)
