"""``srp bench tray --generated N``: SRP on N generated tabletop tasks no one here wrote.

Each task (:func:`srp_kb.scene.generate.write_task`, seed ``--seed``, index i) is a goal
and a start scene file over one object set. Per task and perception: teach the goal into a
scratch KB (the settled world must keep the file's graph: teach refuses otherwise) and
do it from the start; success is checked on the simulator's ground truth. Rows say whether
the taught goal equals the goal file's graph exactly (``taught_exact``), whether the
settled goal world kept the file's graph (``settled_ok``), and the do outcome. DIGEST
runs cost about 30 CPU-s each, so they run on the first ``digest_tasks`` tasks only.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.errors import SrpError
from srp_kb.kb import KnowledgeBase
from srp_kb.scene.generate import write_task
from srp_kb.scene.graph import scene_graph
from srp_kb.scene.loader import load_scene
from srp_kb.tasks.identity import relabel
from srp_kb.tasks.srp import DoConfig, do, teach


@dataclass(frozen=True)
class GeneratedTrayConfig:
    """Perceptions and how many tasks DIGEST runs on."""

    perceptions: tuple[str, ...] = ("oracle", "digest")
    digest_tasks: int = 10
    max_replans: int = 5


def _one(goal: Path, start: Path, perception: str, seed: int, cfg: GeneratedTrayConfig) -> dict[str, Any]:
    file_goal = [list(r) for r in scene_graph(load_scene(goal)).relations]
    oracle = perception == "oracle"
    row: dict[str, Any] = {"experiment": goal.stem.replace("goal_", "gen_"), "perception": perception,
                           "goal_relations": len(file_goal)}
    t0, c0 = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory(prefix="srp-gen-") as tmp, KnowledgeBase.embedded(Path(tmp) / "kb") as kb:
        try:
            taught = teach(kb, goal, "gen", oracle=oracle, seed=seed)
        except SrpError as exc:
            return {**row, "settled_ok": False, "taught_exact": False, "success": False, "executed": 0,
                    "replans": 0, "first_failure": f"teach: {exc.lines[0]}"}
        row["settled_ok"] = not any(w.startswith("after settling") for w in taught["warnings"])
        # up to a same-class permutation of ids (srp_kb.tasks.identity; identity for the oracle)
        ident = (taught.get("comparison") or {}).get("identity") or {}
        row["taught_exact"] = relabel(taught["goal"], ident) == {tuple(r) for r in file_goal}
        row["taught_relations"] = len(taught["goal"])
        row["teach_cpu_s"] = round(time.process_time() - c0, 1)
        c1 = time.process_time()
        try:
            out = do(kb, "gen", start, oracle=oracle, seed=seed, config=DoConfig(max_replans=cfg.max_replans))
        except SrpError as exc:
            return {**row, "success": False, "executed": 0, "replans": 0, "first_failure": f"do: {exc.lines[0]}"}
    failures = [f"{a['action']}({', '.join(a['args'])}): {a['reason']}" for a in out["actions"] if not a["ok"]]
    stands = {tuple(a.get("base") or ()) for a in out["actions"] if a.get("base")}
    return {**row, "success": out["success"], "satisfied": len(out["satisfied"]), "executed": out["executed"],
            "replans": out["replans"], "stands": len(stands), "sim_time_s": out["sim_time_s"],
            "do_cpu_s": round(time.process_time() - c1, 1), "wall_s": round(time.perf_counter() - t0, 1),
            "first_failure": failures[0] if failures else ("" if out["success"] else
                                                           f"violated {len(out['violated'])}")}


def run(options: BenchOptions, progress: Progress, config: GeneratedTrayConfig | None = None) -> BenchResult:
    import torch

    cfg = config or GeneratedTrayConfig()
    n = options.generated
    runs = [(i, p) for p in cfg.perceptions for i in range(n if p == "oracle" else min(n, cfg.digest_tasks))]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)   # the machine is shared; one thread avoids OpenMP oversubscription
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix="srp-gen-tasks-") as folder:
            paths = {i: write_task(Path(folder), i, options.seed) for i in range(n)}
            for k, (i, perception) in enumerate(runs):
                progress(f"gen_{i} ({perception})", k, len(runs))
                rows.append(_one(*paths[i], perception, options.seed, cfg))
    finally:
        torch.set_num_threads(threads)
    progress("done", len(runs), len(runs))
    notes = []
    for perception in cfg.perceptions:
        mine = [r for r in rows if r["perception"] == perception]
        if not mine:
            continue
        k = len(mine)
        notes.append(f"{perception}: settled goal graph = file graph {sum(r['settled_ok'] for r in mine)}/{k}, "
                     f"taught goal = file goal exactly {sum(r['taught_exact'] for r in mine)}/{k}, "
                     f"do reached the goal {sum(r['success'] for r in mine)}/{k}")
    notes.append(f"generated tasks: srp_kb.scene.generate, seed {options.seed}, indices 0..{n - 1}; "
                 f"DIGEST on the first {min(n, cfg.digest_tasks)} (about 30 CPU-s a run)")
    return BenchResult(f"SRP tray setting on {n} generated tasks", rows, [], notes)
