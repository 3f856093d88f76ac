"""The ``srp`` command: global options, command registration, error handling.

Each command noun lives in ``cli/commands/<noun>.py`` and exposes ``register(app)``.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Annotated

import typer

from cli.argv import normalize_global_options
from cli.click_compat import ClickException, NoArgsIsHelp
from cli.output import error
from cli.state import AppState
from srp_kb.errors import SrpError

app = typer.Typer(
    name="srp",
    help="Semantic Robot Programming: teach by demonstration, remember, find and arrange things.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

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


@app.callback()
def _global_options(
    ctx: typer.Context,
    kb: Annotated[
        Path | None, typer.Option("--kb", help="Embedded store folder (env SRP_KB).")
    ] = None,
    endpoint: Annotated[
        str | None, typer.Option("--endpoint", help="SPARQL 1.1 query URL instead of the embedded store.")
    ] = None,
    update_endpoint: Annotated[
        str | None, typer.Option("--update-endpoint", help="SPARQL update URL (default: .../update).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed; the same seed gives the same run.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")] = False,
    gui: Annotated[bool, typer.Option("--gui", help="Open the pybullet GUI where a display exists.")] = False,
) -> None:
    ctx.obj = AppState(
        kb_path=kb, endpoint=endpoint, update_endpoint=update_endpoint, seed=seed, json=as_json, gui=gui
    )


for _name in COMMAND_MODULES:
    importlib.import_module(f"cli.commands.{_name}").register(app)


def run(argv: list[str]) -> int:
    """Run ``srp`` with ``argv`` and return its exit code; never raises for user errors."""
    args = normalize_global_options(argv)
    try:
        result = app(args=args, standalone_mode=False, prog_name="srp")
    except SrpError as exc:
        error(exc.lines)
        return exc.exit_code
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        error("interrupted")
        return 130
    except NoArgsIsHelp:
        return 0
    except ClickException as exc:
        error(exc.format_message())
        return 2
    except KeyboardInterrupt:
        error("interrupted")
        return 130
    except BrokenPipeError:
        return 0
    return int(result) if isinstance(result, int) else 0


def main() -> None:
    sys.exit(run(sys.argv[1:]))
