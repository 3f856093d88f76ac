"""``srp demo``: the headline run, headless (CONTRACT section 3).

Teach a tray goal with the Fetch's head camera, do it from another start, then find the coke
in the familiar building; a rich report with progress, and pictures in runs/.
"""

from __future__ import annotations

from typing import Annotated

import typer
from rich.panel import Panel
from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from cli.output import console, emit
from cli.state import state
from srp_kb.paths import runs_dir

STAGES = {"teach": "1/3 teach the breakfast tray", "do": "2/3 set it up from another start",
          "find": "3/3 find the coke in the lounge"}


def demo(
    ctx: typer.Context,
    oracle: Annotated[bool, typer.Option("--oracle", help="Teach from ground truth instead of DIGEST.")] = False,
    digest_do: Annotated[
        bool, typer.Option("--digest-do", help="Also perceive and track with DIGEST while doing (about 40 s more).")
    ] = False,
) -> None:
    """The headline run: teach a tray goal, do it from another start, find the coke."""
    from srp_kb.tasks.demo import run_demo

    st = state(ctx)
    kb = st.open_kb()
    lines: list[tuple[str, str]] = []
    try:
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                      console=console, disable=st.json, transient=False) as bar:
            tasks = {k: bar.add_task(v, total=None) for k, v in STAGES.items()}
            current = ["teach"]

            def log(stage: str, line: str) -> None:
                if stage != current[0]:
                    bar.update(tasks[current[0]], total=1, completed=1)
                    current[0] = stage
                lines.append((stage, line))
                if not st.json:
                    bar.console.print(f"  [dim]{stage}[/dim] {line}", markup=True, highlight=False)

            result = run_demo(kb, runs_dir(), seed=st.seed, oracle=oracle, log=log, do_oracle=not digest_do)
            for t in tasks.values():
                bar.update(t, total=1, completed=1)
    finally:
        kb.close()

    def render(c: object) -> None:
        table = Table(title="srp demo", show_header=True)
        table.add_column("stage")
        table.add_column("result")
        table.add_column("wall s", justify="right")
        te, do, fi = result.teach, result.do, result.find
        table.add_row("teach", f"task '{te['task']}': {len(te['goal'])} goal relations ({te['perception']})",
                      f"{result.seconds.get('teach', 0):.0f}")
        table.add_row("do", f"{'success' if do['success'] else 'FAILED'}: {do['executed']} actions, "
                      f"{do['replans']} replans, {do['sim_time_s']:.0f} s robot time ({do['perception']})",
                      f"{result.seconds.get('do', 0):.0f}")
        table.add_row("find", (f"found {fi['object_id']}" if fi["found"] else "not found") +
                      f" after {fi['views']} views, {fi['search_time_s']:.0f} s, {fi['path_m']:.1f} m (SPL {fi['spl']:.2f})",
                      f"{result.seconds.get('find', 0):.0f}")
        console.print(table)
        console.print(Panel("\n".join(str(p) for p in result.pictures), title="pictures"))

    emit(st.json, result.to_json(), render)
    if not result.success:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)
