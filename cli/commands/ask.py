"""``srp ask "TEXT" [--dry-run]``: one natural-language request (CONTRACT `ask`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli.nl.session import Session
from cli.output import emit
from cli.state import state


def register(app: typer.Typer) -> None:
    @app.command("ask")
    def ask(
        ctx: typer.Context,
        text: Annotated[str, typer.Argument(help="The request, e.g. \"find the coke\" (at most 300 characters).")],
        dry_run: Annotated[
            bool, typer.Option("--dry-run", help="Parse and ground only; do not act.")
        ] = False,
        world: Annotated[
            Path | None, typer.Option("--world", help="Building scene for find/where/bring/explore.")
        ] = None,
        scene: Annotated[
            Path | None, typer.Option("--scene", help="Tabletop scene for put/teach/do.")
        ] = None,
    ) -> None:
        """Answer or carry out one request in plain words."""
        st = state(ctx)
        session = Session(st, world=world, scene=scene)
        try:
            answer = session.handle(text, dry_run=dry_run)
        finally:
            session.close()
        emit(st.json, answer.payload(), lambda c: c.print(answer.reply, markup=False))
        if answer.exit_code:
            raise typer.Exit(answer.exit_code)
