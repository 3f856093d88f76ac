"""``srp shell``: an interactive session taking the same language as ``srp ask``.

History (a file in the user data folder), tab completion of object, room and task names,
``help``; the KB and worlds stay open between requests; an ambiguous reference is asked
back; Ctrl-C stops the current action, not the session; Ctrl-D or 'quit' ends it.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from cli.commands.scene_args import SCENE_HELP, WORLD_HELP, scene_path
from cli.output import console, err_console, error, json_error, progress_line, write_json
from cli.state import state
from srp_kb.errors import InputError, SrpError

if TYPE_CHECKING:
    from cli.nl.session import Answer, Session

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


def interactive() -> bool:
    """Prompts, the banner and line editing only when a person types (stdin is a terminal);
    on a pipe the output is the answers alone (JSON lines with ``--json``)."""
    return sys.stdin.isatty()


def _prompt_session(session: Session):  # noqa: ANN202 - prompt_toolkit PromptSession or None
    if not interactive():
        return None
    from platformdirs import user_data_dir
    from prompt_toolkit import PromptSession
    from prompt_toolkit.completion import WordCompleter
    from prompt_toolkit.history import FileHistory

    hist = Path(user_data_dir("srp", appauthor=False)) / "shell_history"
    hist.parent.mkdir(parents=True, exist_ok=True)
    completer = WordCompleter(_completion_words(session), ignore_case=True, sentence=True)
    return PromptSession(history=FileHistory(str(hist)), completer=completer)


def _read(prompt, text: str) -> str | None:  # noqa: ANN001
    """One line: prompted in a terminal; from a pipe with no prompt (a question is said on stderr)."""
    try:
        if prompt is not None:
            return prompt.prompt(text)
        if text.strip() and not text.startswith("srp>"):
            err_console.print(text.strip(), markup=False, highlight=False)
        line = sys.stdin.readline()
        return line.rstrip("\n") if line else None
    except EOFError:
        return None


def _show(answer: Answer, as_json: bool) -> None:
    if as_json:
        write_json(answer.payload())
    else:
        console.print(answer.reply, markup=False)


def _answer(session: Session, prompt, line: str, show_progress: bool = False) -> Answer:  # noqa: ANN001
    """Understand and act; an ambiguous reference is asked back, then the request retried."""
    from cli.nl.dialog import clarify
    from cli.nl.ground import GroundedRequest
    from srp_kb.tasks.arrange import AmbiguousObject

    reading = clarify(session.reading, lambda question: _read(prompt, question), line)
    request = GroundedRequest(reading.intent, dict(reading.args))
    for _ in range(3):
        try:
            with progress_line(show_progress, line.strip()[:60]):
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
        world: Annotated[str | None, typer.Option(
            "--world", metavar="WORLD", help="For find/where/bring/explore. " + WORLD_HELP)] = None,
        scene: Annotated[str | None, typer.Option(
            "--scene", metavar="SCENE", help="For put/teach/do. " + SCENE_HELP)] = None,
        oracle: Annotated[bool, typer.Option(
            "--oracle", help="Teach, do and put with ground-truth poses instead of DIGEST.")] = False,
    ) -> None:
        """An interactive session: type requests in plain words (one per line from a pipe)."""
        from cli.nl.session import Session

        st = state(ctx)
        session = Session(st, world=scene_path(world, "building") if world else None,
                          scene=scene_path(scene, "tabletop") if scene else None, persistent=True, oracle=oracle)
        prompt = _prompt_session(session)
        if interactive() and not st.json:
            console.print("srp shell: ask me in plain words ('help' lists what I understand; 'quit' ends).")
        try:
            while True:
                line = _read(prompt, "srp> ")
                if line is None or line.strip().lower() in QUIT_WORDS:
                    break
                if not line.strip():
                    continue
                try:
                    _show(_answer(session, prompt, line, interactive() and not st.json), st.json)
                except SrpError as exc:
                    error(exc.lines)
                    if st.json:
                        json_error(exc.lines, exc.exit_code)
                except KeyboardInterrupt:
                    error("stopped the current action")
        finally:
            session.close()
