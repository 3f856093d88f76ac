"""``srp bench kb|digest|mapping|search|planning|tray|sim|cli|language|gop [--quick] [--docs]``.

Figures go into ``runs/benchmarks.md`` (with the plots in runs/); ``--docs`` writes them into
the checkout's docs/benchmarks.md instead, and is refused outside a source checkout.
"""

from __future__ import annotations

import importlib
from typing import Annotated

import typer

from cli.output import console, emit, progress_line
from cli.state import state

BENCHMARKS = {
    "kb": "knowledge base: insert rate, long-term and last-seen queries at 10^4..10^6",
    "digest": "DIGEST 6-DoF pose accuracy against ICP and FPFH baselines (3.6.1)",
    "mapping": "CT-Map mAP, pose accuracy and frame rate (Table 4.1, fig. 4.3)",
    "search": "object search: Table 5.1 and the familiar-building experiments (5.6)",
    "planning": "plan time for 5..40-object rearrangements, default planner vs BFS",
    "tray": "the ten tray-setting experiments of 3.6.2, plus fault injection",
    "sim": "camera frame, detection pass and pick-and-place timings",
    "cli": "start-up of srp commands as ratios to a bare `python -c 'import typer, rich'`",
    "language": "the language front end: paraphrase and hand-written request accuracy, parse time",
    "gop": "GOP as one Pyro program: loopy BP against exact marginals, time for 20/50/100 objects",
}


def _run_bench(ctx: typer.Context, name: str, quick: bool, write_docs: bool, generated: int = 0,
               env: str = "sim", sensor: str = "kinect", concurrency: bool = False) -> None:
    from srp_kb.bench.base import BenchOptions, BenchResult
    from srp_kb.bench.report import write_section
    from srp_kb.paths import checkout_root, runs_dir

    st = state(ctx)
    if write_docs:
        root = checkout_root()
        if root is None:
            from srp_kb.errors import InputError

            raise InputError("--docs writes docs/benchmarks.md of a source checkout, and srp runs from an "
                             f"installed copy; leave --docs out to write {runs_dir() / 'benchmarks.md'}")
        report = root / "docs" / "benchmarks.md"
    else:
        report = runs_dir() / "benchmarks.md"
    options = BenchOptions(quick=quick, seed=st.seed, out_dir=runs_dir(), report_path=report,
                           generated=generated, env=env, sensor=sensor, concurrency=concurrency)
    module = importlib.import_module(f"srp_kb.bench.{name}")
    with progress_line(not st.json, name) as bar:
        result: BenchResult = module.run(options, bar.update)
    cmd = f"srp bench {name}" + (" --quick" if quick else "")
    write_section(report, cmd, result)

    def render(c: object) -> None:
        from rich.table import Table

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
        console.print(f"  figures written to {report}")

    emit(st.json, result.to_json(), render)


def register(app: typer.Typer) -> None:
    bench = typer.Typer(help="The benchmarks of the dissertation's experiments.", no_args_is_help=True)

    def make(name: str, help_text: str) -> None:
        def command(
            ctx: typer.Context,
            quick: Annotated[bool, typer.Option("--quick", help="A small version that finishes in minutes.")] = False,
            write_docs: Annotated[
                bool, typer.Option("--docs", help="Write the figures into the checkout's docs/benchmarks.md "
                                   "(default: runs/benchmarks.md).")
            ] = False,
            generated: Annotated[int, typer.Option("--generated", metavar="N", help="Also run N generated scenes/worlds.")] = 0,
            env: Annotated[str, typer.Option("--env", metavar="NAME", help="Environment: sim (pybullet Fetch) or geometric.")] = "sim",
            sensor: Annotated[str, typer.Option("--sensor", metavar="NAME", help="Sensor model: ideal or kinect.")] = "kinect",
            concurrency: Annotated[bool, typer.Option("--concurrency", help="Many writers and readers at once (kb).")] = False,
        ) -> None:
            from cli.commands.scene_args import check_choice
            from srp_kb.errors import InputError

            check_choice("environment", env, ("sim", "geometric"))
            check_choice("sensor", sensor, ("ideal", "kinect"))
            if generated < 0:
                raise InputError(f"--generated must be >= 0, got {generated}")
            _run_bench(ctx, name, quick, write_docs, generated, env, sensor, concurrency)

        command.__doc__ = help_text
        bench.command(name, help=help_text)(command)

    for name, help_text in BENCHMARKS.items():
        make(name, help_text)
    app.add_typer(bench, name="bench")
