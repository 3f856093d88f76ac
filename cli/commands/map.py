"""``srp map --world SCENE [--visits N] [--json]``: CT-Map semantic mapping over a route."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from cli.output import console, emit
from cli.state import state
from srp_kb.errors import InputError


def map_command(
    ctx: typer.Context,
    world: Annotated[Path | None, typer.Option("--world", help="A building scene file (scenes/building/*.yaml).")] = None,
    visits: Annotated[int, typer.Option("--visits", help="How many visits; objects move between them.")] = 1,
    sensor: Annotated[str, typer.Option("--sensor", help="Sensor model: kinect (default) or ideal.")] = "kinect",
) -> None:
    """Drive the Fetch through the world, map it with CT-Map, store objects and relation memories in the KB."""
    from srp_kb.tasks.mapping import MappingConfig, map_world

    st = state(ctx)
    if world is None:
        raise InputError("srp map needs --world SCENE (for example --world scenes/building/lounge.yaml)")
    if visits < 1:
        raise InputError(f"--visits must be at least 1, got {visits}")
    if sensor not in ("kinect", "ideal"):
        raise InputError(f"--sensor must be kinect or ideal, got '{sensor}'")
    kb = st.open_kb()
    try:
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                      TimeElapsedColumn(), console=console, transient=True, disable=st.json) as bar:
            task = bar.add_task("mapping", total=1)

            def progress(stage: str, done: int, total: int) -> None:
                bar.update(task, description=stage, completed=done, total=max(total, 1))

            result = map_world(kb, world, visits=visits, seed=st.seed, progress=progress,
                               config=MappingConfig(sensor=sensor))
    finally:
        close = getattr(kb, "close", None)
        if close is not None:
            close()

    def render(con: Console) -> None:
        table = Table(title=f"semantic map of {world.name} ({visits} visit{'s' if visits != 1 else ''})")
        for col in ("id", "class", "belief", "pose (x y z yaw)"):
            table.add_column(col)
        for o in result.objects:
            top = ", ".join(f"{c} {p:.2f}" for c, p in list(o.class_belief.items())[:3])
            x, y, z, _, _, yaw = o.pose
            table.add_row(o.id, o.cls, top, f"{x:.2f} {y:.2f} {z:.2f} {yaw:.2f}")
        con.print(table)
        con.print(f"  {result.frames} frames, CT-Map at {result.fps:.1f} frames/s; "
                  f"{result.relations_recorded} relation observations stored")

    emit(st.json, result.to_json(), render)


def register(app: typer.Typer) -> None:
    app.command("map")(map_command)
