"""``srp graph SCENE [--json]``: the scene graph of a scene file (oracle poses)."""

from __future__ import annotations

from typing import Annotated

import typer

from cli.output import emit
from cli.state import state


def graph(
    ctx: typer.Context,
    scene: Annotated[str, typer.Argument(
        metavar="SCENE", help="A scene file, or a shipped scene's name (goal_breakfast, lounge, apartment).")],
    sample: Annotated[bool, typer.Option(
        "--sample", help="Draw the hidden `placements` with --seed instead of the most likely one.")] = False,
) -> None:
    """Print the scene graph of a scene file: on/in/near relations, clear objects, rooms."""
    from cli.render_graph import render_graph
    from srp_kb.paths import resolve_scene
    from srp_kb.scene.graph import scene_graph, states_of
    from srp_kb.scene.loader import load_scene, resolve_placements

    st = state(ctx)
    loaded = load_scene(resolve_scene(scene))
    if sample and loaded.placements:
        import numpy as np

        loaded = resolve_placements(loaded, np.random.default_rng(st.seed))
    objects = states_of(loaded)
    sg = scene_graph(loaded)
    emit(st.json, sg.to_json(loaded.name, objects),
         lambda con: render_graph(con, f"{loaded.name} ({loaded.kind})", objects, sg))


def register(app: typer.Typer) -> None:
    app.command("graph")(graph)
