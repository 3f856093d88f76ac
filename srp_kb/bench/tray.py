"""``srp bench tray``: the ten tray-setting experiments of seed 3.6.2, plus fault injection.

Five goals (scenes/tabletop/goal_<name>.yaml), two starts each (start_<name>_a/b.yaml):
teach the goal, then do it from the start, each experiment in a scratch KB. Goal of the
dissertation: 10 of 10. Two fault-injection runs (the first grasp slips; an object is
knocked off the tray mid-task) must still reach the goal by replanning. Perception is
ground truth by default; ``TrayBenchConfig(perception="digest")`` uses the camera path.
"""

from __future__ import annotations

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
    """Which experiments, with which perception ("oracle" | "digest")."""

    goals: tuple[str, ...] = GOALS
    starts: tuple[str, ...] = ("a", "b")
    perception: str = "oracle"
    #: (goal, start) of the fault-injection runs; --quick runs the first only
    fault_scenarios: tuple[tuple[str, str], ...] = (("dinner", "a"), ("snack", "a"))
    #: the knock-off fires after this many completed primitives (pick + place of one object)
    knock_off_after: int = 2
    max_replans: int = 5


def _experiment(goal: str, start: str, cfg: TrayBenchConfig, seed: int,
                faults: FaultInjection | None = None, label: str = "") -> dict[str, Any]:
    tab = scenes_dir() / "tabletop"
    oracle = cfg.perception == "oracle"
    with tempfile.TemporaryDirectory(prefix="srp-tray-") as tmp:
        t0 = time.perf_counter()
        with KnowledgeBase.embedded(Path(tmp) / "kb") as kb:
            teach(kb, tab / f"goal_{goal}.yaml", goal, oracle=oracle, seed=seed)
            out = do(kb, goal, tab / f"start_{goal}_{start}.yaml", oracle=oracle, seed=seed, faults=faults,
                     config=DoConfig(max_replans=cfg.max_replans))
        wall = time.perf_counter() - t0
    failures = [f"{a['action']}({', '.join(a['args'])}): {a['reason']}" for a in out["actions"] if not a["ok"]]
    return {
        "experiment": label or f"{goal}_{start}", "success": out["success"],
        "goal_relations": len(out["goal"]), "satisfied": len(out["satisfied"]),
        "plan_len": len(out["plan"]), "executed": out["executed"], "replans": out["replans"],
        "sim_time_s": out["sim_time_s"], "wall_s": round(wall, 1), "perception": out["perception"],
        "first_failure": failures[0] if failures else "",
    }


def run(options: BenchOptions, progress: Progress, config: TrayBenchConfig | None = None) -> BenchResult:
    cfg = config or TrayBenchConfig()
    runs: list[tuple[str, str, FaultInjection | None, str]] = []
    goals = cfg.goals[:2] if options.quick else cfg.goals
    starts = cfg.starts[:1] if options.quick else cfg.starts
    runs += [(g, s, None, "") for g in goals for s in starts]
    for goal, start in cfg.fault_scenarios[:1] if options.quick else cfg.fault_scenarios:
        runs.append((goal, start, FaultInjection(slip_first_grasp=True),
                     f"fault: first grasp slips ({goal}_{start})"))
        runs.append((goal, start, FaultInjection(knock_off_after_action=cfg.knock_off_after),
                     f"fault: knocked off the tray after {cfg.knock_off_after} primitives ({goal}_{start})"))
    rows = []
    for i, (goal, start, faults, label) in enumerate(runs):
        progress(label or f"{goal}_{start}", i, len(runs))
        rows.append(_experiment(goal, start, cfg, options.seed, faults, label))
    progress("done", len(runs), len(runs))
    plain = [r for r in rows if not str(r["experiment"]).startswith("fault")]
    fault = [r for r in rows if str(r["experiment"]).startswith("fault")]
    notes = [
        f"tray experiments: {sum(r['success'] for r in plain)}/{len(plain)} reached the goal "
        f"({cfg.perception} perception; dissertation: 10/10)",
        f"fault-injection runs: {sum(r['success'] for r in fault)}/{len(fault)} reached the goal by replanning "
        f"(replans: {', '.join(str(r['replans']) for r in fault)})",
        "sim_time_s is simulated robot time; wall_s includes teach, settling and planning",
    ]
    return BenchResult("SRP tray setting (3.6.2): teach a goal, do it from two starts", rows, [], notes)
