"""Typer >= 0.20 vendors click as ``typer._click``; older ones use click itself."""

from __future__ import annotations

try:  # pragma: no cover - depends on the installed typer
    from typer._click.exceptions import ClickException
    from typer._click.exceptions import NoArgsIsHelpError as NoArgsIsHelp
except ImportError:  # pragma: no cover
    from click.exceptions import ClickException

    class NoArgsIsHelp(Exception):  # type: ignore[no-redef]
        """Never raised by plain click."""

__all__ = ["ClickException", "NoArgsIsHelp"]
