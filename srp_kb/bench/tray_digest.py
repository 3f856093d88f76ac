"""DIGEST teach on generated tabletop scenes: is the stored goal graph the settled world's?

For generated tasks i < N (:func:`srp_kb.scene.generate.write_task`, seed ``--seed``), teach
the goal scene with DIGEST perception (the pybullet Fetch's head camera, the default
``kinect`` sensor, the detector and DIGEST, :mod:`srp_kb.tasks.perception_digest`) into a
scratch KB and compare the stored goal relations (on, in, near) with the settled world's
scene graph (ground truth, for scoring only: nothing teach computes reads it). A row is
``exact`` when both sets are equal; ``extra`` / ``missing`` list the relations only in the
taught / only in the true graph, so that failures name the case (a coke in a bowl, a fork
by a rim, a cup on a plate, a lying box). ``srp bench digest --generated N`` runs it (the
teach half of ``srp bench tray --generated N``'s DIGEST rows, on more tasks, with the
relations that differ named).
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

#: relations a taught goal holds (srp_kb.tasks.srp.GOP_PAIRS)
GOAL_RELATIONS = ("on", "in", "near")


@dataclass(frozen=True)
class GeneratedDigestConfig:
    """Which generated tasks (indices ``first`` .. ``first + N - 1``)."""

    first: int = 0


def _short(rels: list[tuple[str, str, str]]) -> str:
    return "; ".join(f"{r}({a}, {b})" for r, a, b in rels)


def teach_row(goal: Path, seed: int) -> dict[str, Any]:
    """Teach ``goal`` with DIGEST into a scratch KB; the row of the module docstring."""
    from srp_kb.tasks.srp import teach

    file_goal = {tuple(r) for r in scene_graph(load_scene(goal)).relations if r[0] in GOAL_RELATIONS}
    row: dict[str, Any] = {"experiment": goal.stem.replace("goal_", "gen_"), "goal_relations": len(file_goal)}
    t0, c0 = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory(prefix="srp-gen-digest-") as tmp, \
            KnowledgeBase.embedded(Path(tmp) / "kb") as kb:
        try:
            taught = teach(kb, goal, "gen", oracle=False, seed=seed)
        except SrpError as exc:
            return {**row, "exact": False, "file_exact": False, "extra": "", "missing": "",
                    "error": f"teach: {exc.lines[0]}"}
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    return {**row, **compare_taught(taught, file_goal), "teach_cpu_s": round(cpu, 1),
            "teach_wall_s": round(wall, 1), "error": ""}


def compare_taught(taught: dict[str, Any], file_goal: set[tuple[str, str, str]]) -> dict[str, Any]:
    """The comparison columns of a row from teach's JSON: the taught goal against the settled
    world's relations (teach's ``comparison``: matched + missing, in the world's ids) and the
    goal file's, up to a same-class permutation of ids (the comparison's ``identity``: the
    robot's id -> the world's; same-class objects are interchangeable to the robot)."""
    comparison = taught.get("comparison") or {}
    truth = {tuple(r) for k in ("matched", "missing") for r in comparison.get(k, []) if r[0] in GOAL_RELATIONS}
    got = relabel(taught["goal"], comparison.get("identity") or {})
    return {"exact": got == truth, "file_exact": got == file_goal, "settled_ok": truth == file_goal,
            "taught_relations": len(got), "extra": _short(sorted(got - truth)),
            "missing": _short(sorted(truth - got)), "missed_objects": ", ".join(comparison.get("missed", []))}


def run(options: BenchOptions, progress: Progress, config: GeneratedDigestConfig | None = None) -> BenchResult:
    """DIGEST teach on ``options.generated`` generated goal scenes (see the module docstring)."""
    import torch

    cfg = config or GeneratedDigestConfig()
    n = max(options.generated, 1)
    indices = range(cfg.first, cfg.first + n)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)   # the machine is shared; one thread avoids OpenMP oversubscription
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix="srp-gen-tasks-") as folder:
            for k, i in enumerate(indices):
                progress(f"gen_{i} (digest teach)", k, n)
                goal, _ = write_task(Path(folder), i, options.seed)
                rows.append(teach_row(goal, options.seed))
    finally:
        torch.set_num_threads(threads)
    progress("done", n, n)
    exact = sum(r["exact"] for r in rows)
    cpu = [r["teach_cpu_s"] for r in rows if "teach_cpu_s" in r]
    notes = [f"DIGEST teach: taught goal = settled world's graph exactly in {exact}/{n} "
             f"({100 * exact / n:.0f}%; target >= 90%); = the goal file's graph in "
             f"{sum(r['file_exact'] for r in rows)}/{n}",
             f"generated tasks: srp_kb.scene.generate, seed {options.seed}, indices {cfg.first}..{cfg.first + n - 1}"
             + (f"; mean teach {sum(cpu) / len(cpu):.0f} CPU-s" if cpu else "")]
    return BenchResult(f"DIGEST teach on {n} generated tabletop scenes", rows, [], notes)
