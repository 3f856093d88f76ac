"""The ``srp`` command: global options, command registration, error handling.

Each command noun lives in ``cli/commands/<noun>.py`` and exposes ``register(app)``. Command
modules import only typer, rich and the standard library at their top: everything heavy
(torch, pybullet, open3d, unified_planning, the scene code) is imported inside the command
that uses it, so ``srp --help`` and ``srp kb ...`` start at once.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from cli import output
from cli.argv import GLOBAL_VALUE_OPTIONS, normalize_global_options
from cli.click_compat import ClickException, NoArgsIsHelp, hide_flag_types
from cli.output import error, json_error
from cli.state import AppState
from srp_kb.errors import SrpError

HELP = "Semantic Robot Programming: teach by demonstration, remember, find and arrange things."


def _new_app() -> typer.Typer:
    # plain click help: typer's rich help imports rich.markdown and markdown-it (~0.3 s) on
    # every start, which alone would take `srp --help` past 3x a bare `import typer, rich`
    return typer.Typer(name="srp", help=HELP, no_args_is_help=True, pretty_exceptions_enable=False,
                       add_completion=False, rich_markup_mode=None)


COMMAND_MODULES = (
    "demo",
    "graph",
    "plan",
    "teach_do",
    "find",
    "map",
    "ask",
    "shell",
    "run",
    "kb",
    "bench",
    "sim",
)
#: command word -> the module registering it (the others are named like their module)
COMMAND_MODULE_OF = {"teach": "teach_do", "do": "teach_do"}


def _global_options(
    ctx: typer.Context,
    kb: Annotated[
        Path | None, typer.Option("--kb", metavar="PATH", help="Embedded store folder (env SRP_KB).")
    ] = None,
    endpoint: Annotated[
        str | None, typer.Option("--endpoint", metavar="URL", help="SPARQL 1.1 query URL instead of the embedded store.")
    ] = None,
    update_endpoint: Annotated[
        str | None, typer.Option("--update-endpoint", metavar="URL", help="SPARQL update URL (default: .../update).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", metavar="N", help="Random seed (>= 0); the same seed gives the same run.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")] = False,
    gui: Annotated[bool, typer.Option("--gui", help="Open the pybullet GUI where a display exists.")] = False,
) -> None:
    if seed < 0:
        from srp_kb.errors import InputError

        raise InputError(f"--seed must be a whole number >= 0, got {seed}")
    ctx.obj = AppState(
        kb_path=kb, endpoint=endpoint, update_endpoint=update_endpoint, seed=seed, json=as_json, gui=gui
    )


def build_app(modules: tuple[str, ...] = COMMAND_MODULES) -> typer.Typer:
    """The ``srp`` app with the commands of ``modules`` (command modules import nothing heavy)."""
    built = _new_app()
    built.callback()(_global_options)
    for name in modules:
        importlib.import_module(f"cli.commands.{name}").register(built)
    return built


hide_flag_types()
app = build_app()
_one_command_apps: dict[str, typer.Typer] = {}


def _app_for(args: list[str]) -> typer.Typer:
    """Typer builds every registered command's parameters on each call (~0.15 s for all of
    them here), so a command line naming one command gets an app holding that one alone;
    ``srp --help`` and unknown words get the whole app (its help lists every command)."""
    word = _command_word(args)
    module = COMMAND_MODULE_OF.get(word or "", word)
    if module not in COMMAND_MODULES:
        return app
    if module not in _one_command_apps:
        _one_command_apps[module] = build_app((module,))
    return _one_command_apps[module]


def _command_word(args: list[str]) -> str | None:
    """The first word after the global options (``args`` normalized: they come first)."""
    skip = False
    for tok in args:
        if skip:
            skip = False
        elif tok in GLOBAL_VALUE_OPTIONS:
            skip = True
        elif not tok.startswith("-"):
            return tok
    return None


def _wants_json(args: list[str]) -> bool:
    """``--json`` among the global options (``args`` normalized: they come first)."""
    skip = False
    for tok in args:
        if skip:
            skip = False
        elif tok == "--json":
            return True
        elif tok in GLOBAL_VALUE_OPTIONS:
            skip = True
        elif not tok.startswith("-"):
            return False
    return False


def run(argv: list[str]) -> int:
    """Run ``srp`` with ``argv`` and return its exit code; never raises for user errors.

    With ``--json`` an error also writes ``{"error": text, "exit_code": n}`` on stdout, unless
    the command already wrote its JSON object."""
    args = normalize_global_options(argv)
    as_json = _wants_json(args)
    before = output.emitted_count()

    def fail(lines: list[str] | str, code: int) -> int:
        error(lines)
        if as_json and output.emitted_count() == before:
            json_error(lines, code)
        return code

    try:
        result = _app_for(args)(args=args, standalone_mode=False, prog_name="srp")
    except SrpError as exc:
        return fail(exc.lines, exc.exit_code)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        return fail("interrupted", 130)
    except NoArgsIsHelp:
        return 0
    except ClickException as exc:
        return fail(exc.format_message(), 2)
    except KeyboardInterrupt:
        return fail("interrupted", 130)
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: BLE001 - a bug must still end in one error line, not a traceback
        if os.environ.get("SRP_DEBUG"):
            raise
        return fail([f"internal error ({type(exc).__name__}: {exc})",
                     "this is a bug in srp; rerun with SRP_DEBUG=1 for the traceback"], 1)
    return int(result) if isinstance(result, int) else 0


def main() -> None:
    sys.exit(run(sys.argv[1:]))
