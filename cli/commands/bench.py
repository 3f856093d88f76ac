"""``srp bench kb|digest|mapping|search|planning|tray|sim [--quick]``."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from cli.output import console, emit
from cli.state import state
from srp_kb.bench.base import BenchOptions, BenchResult
from srp_kb.bench.report import write_section
from srp_kb.paths import runs_dir

BENCHMARKS = {
    "kb": "knowledge base: insert rate, long-term and last-seen queries at 10^4..10^6",
    "digest": "DIGEST 6-DoF pose accuracy against ICP and FPFH baselines (3.6.1)",
    "mapping": "CT-Map mAP, pose accuracy and frame rate (Table 4.1, fig. 4.3)",
    "search": "object search: Table 5.1 and the familiar-building experiments (5.6)",
    "planning": "plan time for 5..40-object rearrangements, default planner vs BFS",
    "tray": "the ten tray-setting experiments of 3.6.2, plus fault injection",
    "sim": "camera frame, detection pass and pick-and-place timings",
    "language": "the language front end: paraphrase and hand-written request accuracy, parse time",
}


def _run_bench(ctx: typer.Context, name: str, quick: bool, write_docs: bool, generated: int = 0,
               env: str = "sim", sensor: str = "kinect", concurrency: bool = False) -> None:
    st = state(ctx)
    module = importlib.import_module(f"srp_kb.bench.{name}")
    report = Path("docs/benchmarks.md") if write_docs else None
    options = BenchOptions(quick=quick, seed=st.seed, out_dir=runs_dir(), report_path=report,
                           generated=generated, env=env, sensor=sensor, concurrency=concurrency)
    with Progress(
        TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(), console=console, transient=True, disable=st.json,
    ) as bar:
        task = bar.add_task(name, total=1)

        def progress(stage: str, done: int, total: int) -> None:
            bar.update(task, description=stage, completed=done, total=max(total, 1))

        result: BenchResult = module.run(options, progress)
    if report is not None:
        cmd = f"srp bench {name}" + (" --quick" if quick else "")
        write_section(report, cmd, result)

    def render(c: object) -> None:
        table = Table(title=result.title)
        keys: list[str] = []
        for row in result.rows:
            keys.extend(k for k in row if k not in keys)
        for k in keys:
            table.add_column(k)
        for row in result.rows:
            table.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in (row.get(k, "") for k in keys)])
        console.print(table)
        for note in result.notes:
            console.print(f"  {note}")
        for plot in result.plots:
            console.print(f"  plot: {plot}")

    emit(st.json, result.to_json(), render)


def register(app: typer.Typer) -> None:
    bench = typer.Typer(help="The benchmarks of the dissertation's experiments.", no_args_is_help=True)

    def make(name: str, help_text: str) -> None:
        def command(
            ctx: typer.Context,
            quick: Annotated[bool, typer.Option("--quick", help="A small version that finishes in minutes.")] = False,
            write_docs: Annotated[
                bool, typer.Option("--docs/--no-docs", help="Write the figures into docs/benchmarks.md.")
            ] = True,
            generated: Annotated[int, typer.Option("--generated", help="Also run N generated scenes/worlds.")] = 0,
            env: Annotated[str, typer.Option("--env", help="Environment: sim (pybullet Fetch) or geometric.")] = "sim",
            sensor: Annotated[str, typer.Option("--sensor", help="Sensor model: ideal or kinect.")] = "kinect",
            concurrency: Annotated[bool, typer.Option("--concurrency", help="Many writers and readers at once (kb).")] = False,
        ) -> None:
            _run_bench(ctx, name, quick, write_docs, generated, env, sensor, concurrency)

        command.__doc__ = help_text
        bench.command(name, help=help_text)(command)

    for name, help_text in BENCHMARKS.items():
        make(name, help_text)
    app.add_typer(bench, name="bench")
