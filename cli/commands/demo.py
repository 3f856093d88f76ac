"""``srp demo``: for now, load the shipped tray scenes and print their scene graphs."""

from __future__ import annotations

import typer
from rich.console import Console

from cli.output import console, emit
from cli.render_graph import render_graph
from cli.state import state
from srp_kb.paths import scenes_dir
from srp_kb.scene import load_scene, scene_graph, states_of


def demo(ctx: typer.Context) -> None:
    """The headline run, headless (at this stage: the tray goals and starts as scene graphs)."""
    st = state(ctx)
    files = sorted((scenes_dir() / "tabletop").glob("*.yaml"))
    results = []
    for path in files:
        scene = load_scene(path)
        results.append((scene, states_of(scene), scene_graph(scene)))

    def render(con: Console = console) -> None:
        con.print(f"[bold]srp demo[/bold]: {len(results)} tabletop scenes from {files[0].parent if files else '-'}")
        for scene, objects, sg in results:
            render_graph(con, f"{scene.name}", objects, sg)
            con.print()

    payload = {"scenes": [sg.to_json(scene.name, objects) for scene, objects, sg in results]}
    emit(st.json, payload, render)


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)
