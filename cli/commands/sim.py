"""``srp sim show SCENE --out FILE.png``: the Fetch camera view and a top-down map."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from cli.output import emit
from cli.state import state


def register(app: typer.Typer) -> None:
    sim = typer.Typer(help="Look at the simulated world.", no_args_is_help=True)

    @sim.command("show")
    def show(
        ctx: typer.Context,
        scene: Annotated[str, typer.Argument(metavar="SCENE", help="A scene file, or a shipped scene's name.")],
        out: Annotated[Path, typer.Option("--out", help="The PNG to write.")],
    ) -> None:
        """Render the head camera view (with detections) and a top-down map into one PNG."""
        from cli.commands.scene_args import scene_path

        st = state(ctx)
        path = scene_path(scene, None)
        from srp_kb.sim.drawing import show_scene

        result = show_scene(path, out, seed=st.seed, gui=st.gui)

        def render(c: Console) -> None:
            c.print(f"[bold]{result.scene}[/]: looked at {result.look}; {len(result.detections)} detections")
            for d in result.detections:
                u0, v0, u1, v1 = d.box
                c.print(f"  {d.label:<14} {d.score:.2f}  box ({u0:.0f}, {v0:.0f}) - ({u1:.0f}, {v1:.0f})")
            c.print(f"wrote {result.out}")

        emit(st.json, result.to_json(), render)

    app.add_typer(sim, name="sim")
