"""``srp shell``: an interactive session taking the same language as ``srp ask``.

History (a file in the user data folder), tab completion of object, room and task names,
``help``; the KB and worlds stay open between requests; an ambiguous reference is asked
back; Ctrl-C stops the current action, not the session; Ctrl-D or 'quit' ends it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from platformdirs import user_data_dir

from cli.nl.ground import GroundedRequest
from cli.nl.session import Answer, Session
from cli.output import console, error
from cli.state import state
from srp_kb.errors import InputError, SrpError
from srp_kb.tasks.arrange import AmbiguousObject

QUIT_WORDS = {"quit", "exit", "bye", "q", ":q"}


def _completion_words(session: Session) -> list[str]:
    from srp_kb.scene.catalog import get_catalog

    words = {"find", "look for", "where is", "what is on", "put", "bring me", "remember this as",
             "set up", "explore", "help", "quit"}
    for info in get_catalog().classes.values():
        words.update(info.labels)
    try:
        words.update(session.kb.tasks())
        words.update(r.id for r in session.kb.objects())
    except SrpError:
        pass
    return sorted(words)


def _prompt_session(session: Session):  # noqa: ANN202 - prompt_toolkit PromptSession or None
    import sys

    if not sys.stdin.isatty():
        return None
    from prompt_toolkit import PromptSession
    from prompt_toolkit.completion import WordCompleter
    from prompt_toolkit.history import FileHistory

    hist = Path(user_data_dir("srp", appauthor=False)) / "shell_history"
    hist.parent.mkdir(parents=True, exist_ok=True)
    completer = WordCompleter(_completion_words(session), ignore_case=True, sentence=True)
    return PromptSession(history=FileHistory(str(hist)), completer=completer)


def _read(prompt, text: str) -> str | None:  # noqa: ANN001
    try:
        return prompt.prompt(text) if prompt is not None else input(text)
    except EOFError:
        return None


def _show(answer: Answer, as_json: bool) -> None:
    if as_json:
        print(json.dumps(answer.payload()))  # noqa: T201 - cli output
    else:
        console.print(answer.reply, markup=False)


def _answer(session: Session, prompt, line: str) -> Answer:  # noqa: ANN001
    """Understand and act; an ambiguous reference is asked back, then the request retried."""
    from cli.nl.dialog import clarify

    reading = clarify(session.reading, lambda question: _read(prompt, question), line)
    request = GroundedRequest(reading.intent, dict(reading.args))
    for _ in range(3):
        try:
            return session.act(request, reading)
        except AmbiguousObject as amb:
            said = amb.cls
            choice = (_read(prompt, f"Which one: {', '.join(amb.candidates)}? ") or "").strip()
            if choice not in amb.candidates:
                raise InputError(f"'{choice}' is none of {', '.join(amb.candidates)}; request dropped") from None
            args = {k: (choice if v == said else v) for k, v in request.args.items()}
            request = GroundedRequest(request.intent, args)
    raise InputError("still ambiguous; request dropped")


def register(app: typer.Typer) -> None:
    @app.command("shell")
    def shell(
        ctx: typer.Context,
        world: Annotated[Path | None, typer.Option("--world", help="Building scene for find/where/bring.")] = None,
        scene: Annotated[Path | None, typer.Option("--scene", help="Tabletop scene for put/teach/do.")] = None,
    ) -> None:
        """An interactive session: type requests in plain words."""
        st = state(ctx)
        session = Session(st, world=world, scene=scene, persistent=True)
        prompt = _prompt_session(session)
        if not st.json:
            console.print("srp shell: ask me in plain words ('help' lists what I understand; 'quit' ends).")
        try:
            while True:
                line = _read(prompt, "srp> ")
                if line is None or line.strip().lower() in QUIT_WORDS:
                    break
                if not line.strip():
                    continue
                try:
                    _show(_answer(session, prompt, line), st.json)
                except SrpError as exc:
                    error(exc.lines)
                except KeyboardInterrupt:
                    error("stopped the current action")
        finally:
            session.close()
