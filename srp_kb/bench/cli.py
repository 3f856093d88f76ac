"""``srp bench cli``: how fast srp commands start (issue 12's targets).

Each command runs as a fresh ``python -m cli ...`` process, ``repeats`` times interleaved with
the baseline, a bare ``python -c "import typer, rich"`` (the least a typer/rich CLI can cost
on this machine and this load); the figure is the median wall time as a ratio to the
baseline's median, so a loaded machine slows both alike. Targets: ``srp --help`` <= 3x;
``srp kb tasks``, ``kb query``, ``kb show`` <= 6x; ``srp graph`` of a tabletop scene <= 8x.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.paths import scenes_dir

#: (label, srp argv, target ratio to the baseline)
CASES: tuple[tuple[str, tuple[str, ...], float], ...] = (
    ("srp --help", ("--help",), 3.0),
    ("srp kb tasks", ("kb", "tasks"), 6.0),
    ("srp kb query", ("kb", "query", "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"), 6.0),
    ("srp kb show", ("kb", "show"), 6.0),
    ("srp graph goal_breakfast", ("graph", str(scenes_dir() / "tabletop" / "goal_breakfast.yaml")), 8.0),
)
BASELINE = ("-c", "import typer, rich")


def _wall(args: list[str], env: dict[str, str]) -> float:
    """Wall seconds of one fresh process (its output discarded); a failing command is an error."""
    t = time.perf_counter()
    done = subprocess.run([sys.executable, *args], env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, check=False)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise RuntimeError(f"`{' '.join(args)}` exited {done.returncode}: {done.stderr.decode()[-300:]}")
    return wall


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    repeats = 3 if options.quick else 5
    with tempfile.TemporaryDirectory(prefix="srp-bench-cli-") as tmp:
        env = dict(os.environ, SRP_KB=str(Path(tmp) / "kb"), SRP_RUNS=str(Path(tmp) / "runs"))
        _wall(["-m", "cli", "kb", "tasks"], env)              # create the KB (not timed)
        _wall(list(BASELINE), env)                            # warm the file cache alike
        base: list[float] = []
        times: dict[str, list[float]] = {label: [] for label, _, _ in CASES}
        steps, done = repeats * (len(CASES) + 1), 0
        for _ in range(repeats):
            base.append(_wall(list(BASELINE), env))
            done += 1
            progress("baseline: import typer, rich", done, steps)
            for label, argv, _ in CASES:
                times[label].append(_wall(["-m", "cli", *argv], env))
                done += 1
                progress(label, done, steps)
    b = statistics.median(base)
    rows: list[dict[str, object]] = [{"command": "python -c 'import typer, rich'", "median_s": round(b, 3),
                                      "ratio": 1.0, "target": "-", "met": "-"}]
    for label, _, target in CASES:
        m = statistics.median(times[label])
        rows.append({"command": label, "median_s": round(m, 3), "ratio": round(m / b, 2),
                     "target": f"<= {target:g}x", "met": "yes" if m / b <= target else "no"})
    verdict = "; ".join(f"{r['command']} {r['ratio']}x (target {r['target']}: {'met' if r['met'] == 'yes' else 'NOT met'})"
                        for r in rows[1:])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes = [verdict,
             f"medians of {repeats} fresh processes each, interleaved with the baseline; one embedded KB "
             f"(empty); 1-min load average {load:.1f} at the end on {os.cpu_count()} cores (shared)"]
    return BenchResult("srp bench cli: command start-up", rows, notes=notes)
