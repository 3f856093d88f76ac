"""``srp ask "TEXT" [--dry-run] [--oracle]``: one natural-language request (CONTRACT `ask`)."""

from __future__ import annotations

from typing import Annotated

import typer

from cli.commands.scene_args import SCENE_HELP, WORLD_HELP, scene_path
from cli.output import emit, progress_line
from cli.state import state

#: the longest request accepted (cli.nl.parse refuses longer ones)
MAX_REQUEST_CHARS = 300


def ask(
    ctx: typer.Context,
    text: Annotated[str, typer.Argument(metavar="TEXT", help=(
        f"The request, e.g. \"find the coke\" (at most {MAX_REQUEST_CHARS} characters)."))],
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Parse and ground only; do not act.")] = False,
    world: Annotated[
        str | None, typer.Option("--world", metavar="WORLD", help="For find/where/bring/explore. " + WORLD_HELP)
    ] = None,
    scene: Annotated[str | None, typer.Option("--scene", metavar="SCENE", help="For put/teach/do. " + SCENE_HELP)] = None,
    oracle: Annotated[bool, typer.Option("--oracle", help="Teach, do and put with ground-truth poses instead of DIGEST.")] = False,
) -> None:
    """Answer or carry out one request in plain words."""
    from cli.nl.session import Session

    st = state(ctx)
    session = Session(st, world=scene_path(world, "building") if world else None,
                      scene=scene_path(scene, "tabletop") if scene else None, oracle=oracle)
    try:
        if dry_run:
            answer = session.handle(text, dry_run=True)
        else:
            from cli.nl.ground import GroundedRequest

            reading = session.reading(text)
            with progress_line(not st.json, f"{reading.intent}: {text[:60]}"):
                answer = session.act(GroundedRequest(reading.intent, dict(reading.args)), reading)
            answer.confidence = reading.confidence
    finally:
        session.close()
    emit(st.json, answer.payload(), lambda c: c.print(answer.reply, markup=False))
    if answer.exit_code:
        raise typer.Exit(answer.exit_code)


def register(app: typer.Typer) -> None:
    app.command("ask")(ask)
