"""Command module 'plan' (being written; see docs/internals.md for its owner)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    return None
