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
