"""The global options of every command (CONTRACT section 3), shared through typer's context."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from srp_kb.paths import default_kb_path, expand_user

if TYPE_CHECKING:
    from srp_kb.kb import KnowledgeBase


@dataclass
class AppState:
    """``--kb``, ``--endpoint``, ``--update-endpoint``, ``--seed``, ``--json``, ``--gui``."""

    kb_path: Path | None = None
    endpoint: str | None = None
    update_endpoint: str | None = None
    seed: int = 0
    json: bool = False
    gui: bool = False

    def open_kb(self) -> KnowledgeBase:
        """Open the knowledge base these options name (embedded store or SPARQL server)."""
        from srp_kb.kb import KnowledgeBase

        if self.endpoint:
            return KnowledgeBase.remote(self.endpoint, self.update_endpoint)
        path = expand_user(self.kb_path or default_kb_path())
        fresh = not path.exists()
        kb = KnowledgeBase.embedded(path)
        if fresh:
            from cli.output import err_console

            err_console.print(f"new KB created at {path}", markup=False, highlight=False, soft_wrap=True)
        return kb


def state(ctx: typer.Context) -> AppState:
    """The :class:`AppState` of the running command."""
    root = ctx.find_root()
    if not isinstance(root.obj, AppState):
        root.obj = AppState()
    return root.obj
