"""``srp map --world SCENE [--visits N] [--json]``: CT-Map semantic mapping over a route."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.console import Console

from cli.commands.scene_args import WORLD_HELP, load_kind
from cli.output import emit, progress_line
from cli.state import state


def map_command(
    ctx: typer.Context,
    world: Annotated[str, typer.Option("--world", metavar="WORLD", help=WORLD_HELP)],
    visits: Annotated[int, typer.Option("--visits", metavar="N", help="How many visits (>= 1); objects move between them.")] = 1,
    sensor: Annotated[str, typer.Option("--sensor", metavar="SENSOR", help="Sensor model: kinect (default) or ideal.")] = "kinect",
) -> None:
    """Drive the Fetch through the world, map it with CT-Map, store objects and relation memories in the KB."""
    from srp_kb.errors import InputError

    st = state(ctx)
    if visits < 1:
        raise InputError(f"--visits must be at least 1, got {visits}")
    if sensor not in ("kinect", "ideal"):
        raise InputError(f"unknown --sensor '{sensor}'; choose kinect or ideal")
    scene = load_kind(world, "building", "map")
    from srp_kb.tasks.mapping import MappingConfig, map_world

    kb = st.open_kb()
    try:
        with progress_line(not st.json, f"mapping {scene.name}") as bar:
            result = map_world(kb, scene, visits=visits, seed=st.seed, progress=bar.update,
                               config=MappingConfig(sensor=sensor))
    finally:
        kb.close()

    def render(con: Console) -> None:
        from rich.table import Table

        table = Table(title=f"semantic map of {scene.name} ({visits} visit{'s' if visits != 1 else ''})")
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
