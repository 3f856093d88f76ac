"""``srp graph SCENE [--json]``: the scene graph of a scene file (oracle poses)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from cli.output import emit
from cli.render_graph import render_graph
from cli.state import state
from srp_kb.scene import load_scene, resolve_placements, scene_graph, states_of


def graph(
    ctx: typer.Context,
    scene: Annotated[Path, typer.Argument(help="A scene file (scenes/**/*.yaml).")],
    sample: Annotated[bool, typer.Option(
        "--sample", help="Draw the hidden `placements` with --seed instead of the most likely one.")] = False,
) -> None:
    """Print the scene graph of a scene file: on/in/near relations, clear objects, rooms."""
    st = state(ctx)
    loaded = load_scene(scene)
    if sample and loaded.placements:
        loaded = resolve_placements(loaded, np.random.default_rng(st.seed))
    objects = states_of(loaded)
    sg = scene_graph(loaded)
    emit(st.json, sg.to_json(loaded.name, objects),
         lambda con: render_graph(con, f"{loaded.name} ({loaded.kind})", objects, sg))


def register(app: typer.Typer) -> None:
    app.command("graph")(graph)
