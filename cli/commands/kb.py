"""``srp kb query|show|export|import|tasks``: look at, save and load the knowledge base."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from cli.output import emit
from cli.state import state


def _short(text: str) -> str:
    from srp_kb.kb.terms import curie

    return curie(text)


def query(
    ctx: typer.Context,
    sparql: Annotated[str, typer.Argument(help="A SELECT, ASK, CONSTRUCT or DESCRIBE query (srp:, kb:, ... predeclared).")],
) -> None:
    """Run a read-only SPARQL query; an update is refused (exit 2)."""
    from srp_kb.kb.queries import term_text

    st = state(ctx)
    with st.open_kb() as kb:
        result = kb.query(sparql)
    payload = result.to_json()

    def render(c: Console) -> None:
        if result.kind == "ask":
            c.print("yes" if result.boolean else "no")
            return
        if result.kind == "select":
            table = Table(*result.vars)
            for row in result.rows:
                table.add_row(*[_short(term_text(row[v])) if v in row else "" for v in result.vars])
            c.print(table)
            c.print(f"{len(result.rows)} row(s)")
            return
        table = Table("subject", "predicate", "object")
        for t in payload["triples"]:
            table.add_row(*[_short(x) for x in t])
        c.print(table)
        c.print(f"{len(result.triples)} triple(s)")

    emit(st.json, payload, render)


def show(
    ctx: typer.Context,
    id: Annotated[str | None, typer.Argument(help="An object id, task name, visit or IRI.")] = None,
) -> None:
    """Counts of what the KB holds, or the description of one instance."""
    st = state(ctx)
    with st.open_kb() as kb:
        payload = kb.show(id)

    def render(c: Console) -> None:
        if id is None:
            table = Table("what", "count", title=f"knowledge base ({payload['backend']}: {payload['kb']})")
            for k in ("objects", "observations", "tasks", "visits", "triples"):
                table.add_row(k, str(payload[k]))
            c.print(table)
            return
        table = Table("property", "value", title=f"{payload['id']}  <{payload['iri']}>")
        for prop, values in payload["properties"].items():
            table.add_row(prop, "\n".join(values))
        c.print(table)

    emit(st.json, payload, render)


def export(
    ctx: typer.Context,
    file: Annotated[Path, typer.Argument(help="The Turtle file to write.")],
) -> None:
    """Write the whole KB as Turtle."""
    st = state(ctx)
    with st.open_kb() as kb:
        n = kb.export(file)
    payload = {"file": str(file), "triples": n}
    emit(st.json, payload, lambda c: c.print(f"wrote {n} triples to {file}"))


def import_(
    ctx: typer.Context,
    file: Annotated[Path, typer.Argument(help="An RDF file (Turtle, N-Triples, ...) to add.")],
) -> None:
    """Add an RDF file to the KB in one transaction (a bad file changes nothing)."""
    st = state(ctx)
    with st.open_kb() as kb:
        n = kb.import_(file)
    payload = {"file": str(file), "triples": n}
    emit(st.json, payload, lambda c: c.print(f"imported {n} triples from {file}"))


def tasks(ctx: typer.Context) -> None:
    """The taught tasks."""
    st = state(ctx)
    with st.open_kb() as kb:
        records = [kb.task(name) for name in kb.tasks()]
    payload = {
        "tasks": [
            {
                "name": t.name, "scene": t.scene, "perception": t.perception,
                "created": t.created.isoformat(), "goal": [list(g) for g in t.goal],
                "objects": len(t.objects),
            }
            for t in records
        ]
    }

    def render(c: Console) -> None:
        if not records:
            c.print("no tasks yet (teach one with `srp teach GOAL_SCENE --task NAME`)")
            return
        table = Table("task", "scene", "perception", "created", "goal")
        for t in records:
            goal = ", ".join(f"{r}({a}, {b})" for r, a, b in t.goal)
            table.add_row(t.name, t.scene, t.perception, t.created.strftime("%Y-%m-%d %H:%M"), goal)
        c.print(table)

    emit(st.json, payload, render)


def register(app: typer.Typer) -> None:
    kb = typer.Typer(help="Look at, save and load the knowledge base.", no_args_is_help=True)
    kb.command("query")(query)
    kb.command("show")(show)
    kb.command("export")(export)
    kb.command("import")(import_)
    kb.command("tasks")(tasks)
    app.add_typer(kb, name="kb")
