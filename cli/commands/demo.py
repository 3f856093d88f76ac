"""``srp demo``: the headline run, headless (CONTRACT section 3).

Teach a tray goal with the Fetch's head camera and DIGEST, do it from another start (DIGEST
again, tracking after every action), then find the coke in the familiar building; a progress
line per stage on stderr, a rich report, and pictures in runs/.

The demo keeps its own KB folder (``runs/demo_kb``, emptied at each run) unless ``--kb`` or
``--endpoint`` is given, so its simulated memories never reach the user's default KB.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Annotated

import typer

from cli.output import console, emit, err_console
from cli.state import state

STAGES = {"teach": "1/3 teach the breakfast tray", "do": "2/3 set it up from another start",
          "find": "3/3 find the coke in the lounge"}
#: a file that marks a folder as the demo's own KB (only such a folder is emptied)
MARKER = ".srp-demo-kb"


def demo_kb_path(runs: Path) -> Path:
    """The demo's own KB folder under ``runs``, emptied for a fresh run."""
    path = runs / "demo_kb"
    if path.exists() and (path / MARKER).is_file():
        shutil.rmtree(path)
    elif path.exists():
        path = runs / "demo_kb_fresh"
        shutil.rmtree(path, ignore_errors=True)
    path.mkdir(parents=True)
    (path / MARKER).write_text("srp demo's own knowledge base; emptied at each `srp demo`\n")
    return path


def demo(
    ctx: typer.Context,
    oracle: Annotated[bool, typer.Option("--oracle", help="Teach and do from ground truth instead of DIGEST.")] = False,
    replace: Annotated[bool, typer.Option(
        "--replace", help="With --kb: overwrite a task 'breakfast' the KB holds already.")] = False,
) -> None:
    """The headline run: teach a tray goal, do it from another start, find the coke."""
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from srp_kb.paths import runs_dir

    st = state(ctx)
    own = st.kb_path is None and not st.endpoint
    if own:
        st = dataclasses.replace(st, kb_path=demo_kb_path(runs_dir()))
    kb = st.open_kb()
    lines: list[tuple[str, str]] = []
    try:
        from srp_kb.errors import InputError
        from srp_kb.tasks.demo import TASK, run_demo

        if not own and TASK in kb.tasks() and not replace:
            raise InputError(f"the KB holds a task '{TASK}' already; give --replace to let the demo overwrite it")
        if not st.json:
            err_console.print(f"srp demo: KB {'(its own) ' if own else ''}at {st.kb_path or st.endpoint}",
                              markup=False, highlight=False)
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(bar_width=20),
                      TimeElapsedColumn(), console=err_console, disable=st.json, transient=False,
                      redirect_stdout=False, redirect_stderr=False) as bar:
            tasks = {k: bar.add_task(v, total=None, start=False) for k, v in STAGES.items()}
            current = [""]

            def log(stage: str, line: str) -> None:
                if stage != current[0]:
                    if current[0]:
                        bar.update(tasks[current[0]], total=1, completed=1)
                    bar.start_task(tasks[stage])
                    current[0] = stage
                lines.append((stage, line))
                if not st.json:
                    bar.console.print(f"  [dim]{stage}[/dim] {line}", markup=True, highlight=False)

            result = run_demo(kb, runs_dir(), seed=st.seed, oracle=oracle, log=log)
            for t in tasks.values():
                bar.update(t, total=1, completed=1)
    finally:
        kb.close()

    def render(c: object) -> None:
        from rich.panel import Panel
        from rich.table import Table

        table = Table(title="srp demo", show_header=True)
        table.add_column("stage")
        table.add_column("result")
        table.add_column("wall s", justify="right")
        table.add_column("CPU s", justify="right")
        te, do, fi = result.teach, result.do, result.find
        table.add_row("teach", f"task '{te['task']}': {len(te['goal'])} goal relations ({te['perception']})",
                      f"{result.seconds.get('teach', 0):.0f}", f"{result.cpu_seconds.get('teach', 0):.0f}")
        table.add_row("do", f"{'success' if do['success'] else 'FAILED'}: {do['executed']} actions, "
                      f"{do['replans']} replans, {do['sim_time_s']:.0f} s robot time ({do['perception']})",
                      f"{result.seconds.get('do', 0):.0f}", f"{result.cpu_seconds.get('do', 0):.0f}")
        table.add_row("find", (f"found {fi['object_id']}" if fi["found"] else "not found") +
                      f" after {fi['views']} views, {fi['search_time_s']:.0f} s robot time, {fi['path_m']:.1f} m "
                      f"(SPL {fi['spl']:.2f})", f"{result.seconds.get('find', 0):.0f}", f"{result.cpu_seconds.get('find', 0):.0f}")
        table.add_row("total", "", f"{sum(result.seconds.values()):.0f}", f"{sum(result.cpu_seconds.values()):.0f}")
        console.print(table)
        console.print(Panel("\n".join(str(p) for p in result.pictures), title="pictures"))

    emit(st.json, result.to_json(), render)
    if not result.success:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)
