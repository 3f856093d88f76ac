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


def hide_flag_types() -> None:
    """Typer 0.2x shows a flag (``--json``, ``--help``) as taking a ``<bool>`` value in the rich
    help; a flag takes none, so its type column is left empty. Idempotent."""
    try:
        from typer.core import TyperOption
    except ImportError:  # pragma: no cover - older typer shows no type for flags
        return
    original = TyperOption.__dict__.get("display_type_rich")
    if original is None or getattr(original, "_srp_flag_fix", False):
        return

    def display_type_rich(self, ctx):  # noqa: ANN001, ANN202 - typer's signature
        if getattr(self, "is_flag", False) and self.metavar is None:
            return None
        return original(self, ctx)

    display_type_rich._srp_flag_fix = True  # type: ignore[attr-defined]
    TyperOption.display_type_rich = display_type_rich  # type: ignore[method-assign]
