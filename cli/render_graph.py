"""Rich rendering of scene graphs (shared by ``srp graph`` and ``srp demo``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from rich.console import Console
from rich.table import Table

if TYPE_CHECKING:
    from srp_kb.scene.graph import ObjectState, SceneGraph


def graph_table(title: str, objects: Sequence[ObjectState], graph: SceneGraph) -> Table:
    """One row per object: class, position, supporter relation, near, room, clear."""
    table = Table(title=title, title_justify="left", header_style="bold")
    table.add_column("object", no_wrap=True)
    table.add_column("class", no_wrap=True)
    table.add_column("x y z (m)", justify="right", no_wrap=True)
    table.add_column("rests", overflow="fold")
    table.add_column("near", overflow="fold")
    if graph.rooms:
        table.add_column("room")
    table.add_column("clear", justify="center")
    near: dict[str, list[str]] = {}
    rests: dict[str, str] = {}
    for rel, a, b in graph.relations:
        if rel == "near":
            near.setdefault(a, []).append(b)
            near.setdefault(b, []).append(a)
        else:
            rests[a] = f"{rel} {b}"
    for o in objects:
        row = [o.id, o.cls, " ".join(f"{v:.2f}" for v in o.pose[:3]),
               rests.get(o.id, "-"), ", ".join(sorted(near.get(o.id, []))) or "-"]
        if graph.rooms:
            row.append(graph.rooms.get(o.id, "-"))
        row.append("yes" if o.id in graph.clear else "")
        table.add_row(*row)
    return table


def render_graph(console: Console, title: str, objects: Sequence[ObjectState], graph: SceneGraph) -> None:
    """Print the scene-graph table and the relation list."""
    console.print(graph_table(title, objects, graph))
    rels = "  ".join(f"{r}({a}, {b})" for r, a, b in graph.relations)
    console.print(f"[dim]relations:[/dim] {rels or '-'}")
