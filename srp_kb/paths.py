"""Where srp finds its data (ontology/, scenes/) and keeps its state.

The same lookup works from a checkout (an editable install: the folders sit beside the
packages) and from an installed wheel (they are installed under ``<prefix>/share/srp``).
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

from platformdirs import user_data_dir

_REPO_ROOT = Path(__file__).resolve().parent.parent


@cache
def data_root() -> Path:
    """The folder holding ``ontology/`` and ``scenes/``."""
    env = os.environ.get("SRP_DATA")
    candidates = [Path(env)] if env else []
    candidates += [_REPO_ROOT, Path(sys.prefix) / "share" / "srp"]
    for root in candidates:
        if (root / "ontology" / "srp.ttl").is_file():
            return root
    return _REPO_ROOT


def ontology_dir() -> Path:
    return data_root() / "ontology"


def scenes_dir() -> Path:
    return data_root() / "scenes"


def default_kb_path() -> Path:
    """The embedded store folder: ``$SRP_KB``, else the user data folder."""
    env = os.environ.get("SRP_KB")
    if env:
        return Path(env)
    return Path(user_data_dir("srp", appauthor=False)) / "kb"


def runs_dir() -> Path:
    """Where pictures and benchmark plots go (``runs/`` under the working directory)."""
    path = Path(os.environ.get("SRP_RUNS", "runs"))
    path.mkdir(parents=True, exist_ok=True)
    return path


#: scene kinds and the shipped folder each one's names come from
SCENE_KINDS = ("tabletop", "building")


def shipped_scenes(kind: str | None = None) -> dict[str, Path]:
    """The shipped scene files by name (file stem): ``lounge``, ``goal_breakfast``, ...

    ``kind`` limits them to ``scenes/<kind>/``; without it every kind is listed."""
    kinds = [kind] if kind else list(SCENE_KINDS)
    out: dict[str, Path] = {}
    for k in kinds:
        folder = scenes_dir() / k
        if folder.is_dir():
            out.update({f.stem: f for f in sorted(folder.glob("*.yaml"))})
    return out


def expand_user(path: str | Path) -> Path:
    """``~`` and ``~user`` expanded; a ``~name`` of no known user (or no home at all) is kept
    as the literal name, as a shell leaves it, instead of raising."""
    path = Path(path)
    try:
        return path.expanduser()
    except RuntimeError:
        return path


def resolve_scene(arg: str | Path, kind: str | None = None, what: str = "scene") -> Path:
    """A scene argument -> its file: a path (relative to the current folder first, then to the
    data root, so ``scenes/tabletop/goal_breakfast.yaml`` works from any folder) or a shipped
    scene's name (``lounge``, ``apartment``, ``goal_breakfast``, ``tabletop/goal_breakfast``).

    An unknown name raises :class:`~srp_kb.errors.UnknownNameError` naming the shipped
    choices of ``kind``. The kind of a file that exists is checked by the loader, not here."""
    from srp_kb.errors import UnknownNameError

    text = str(arg).strip()
    if not text:
        raise UnknownNameError(what, text, shipped_scenes(kind))
    path = expand_user(text)
    candidates = [path]
    if not path.is_absolute():
        candidates.append(data_root() / path)
        stem = text[:-5] if text.endswith(".yaml") else text[:-4] if text.endswith(".yml") else text
        candidates += [scenes_dir() / f"{stem}.yaml"]
        candidates += [scenes_dir() / k / f"{stem}.yaml" for k in ([kind] if kind else SCENE_KINDS)]
    for cand in candidates:
        if cand.is_file():
            return cand
    err = UnknownNameError(what, text, shipped_scenes(kind))
    if any(sep in text for sep in ("/", "\\")) or text.endswith((".yaml", ".yml")):
        err.lines[0] = f"{text}: no such {what} file"
    names = ", ".join(shipped_scenes(kind))
    if names:
        err.lines.append(f"shipped {kind + ' ' if kind else ''}{what}s: {names}")
    raise err


def checkout_root() -> Path | None:
    """The source checkout srp runs from (an editable install), or None for an installed copy."""
    root = _REPO_ROOT
    if (root / "pyproject.toml").is_file() and (root / "docs").is_dir() and (root / "cli").is_dir():
        return root
    return None
