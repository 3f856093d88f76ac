"""Scene and world arguments, the same in every command: a shipped scene's name
(``lounge``, ``apartment``, ``goal_breakfast``) or a path, relative to the current folder.

Not a command module (it registers nothing)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from srp_kb.scene.model import Scene

WORLD_HELP = "A building scene: a shipped name (lounge, apartment) or a file path."
SCENE_HELP = "A tabletop scene: a shipped name (goal_breakfast, start_breakfast_a, ...) or a file path."


def scene_path(arg: str | Path, kind: str | None) -> Path:
    """The file of a scene argument (a name of ``scenes/<kind>/`` or a path)."""
    from srp_kb.paths import resolve_scene

    return resolve_scene(arg, kind, "world" if kind == "building" else "scene")


def load_kind(arg: str | Path, kind: str | None, command: str) -> Scene:
    """Resolve and load a scene, refusing one of the wrong kind (exit 2)."""
    from srp_kb.errors import InputError
    from srp_kb.scene.loader import load_scene

    scene = load_scene(scene_path(arg, kind))
    if kind is not None and scene.kind != kind:
        raise InputError(f"{arg}: `srp {command}` needs a {kind} scene (kind: {kind}), not {scene.kind}")
    return scene


def check_choice(kind: str, value: str, choices: Any) -> str:
    """``value`` if it is one of ``choices``, else an error naming all of them (exit 2)."""
    from srp_kb.errors import UnknownNameError

    options = list(choices)
    if value in options:
        return value
    err = UnknownNameError(kind, value, options)
    err.lines.append(f"choose one of: {', '.join(options)}")
    raise err
