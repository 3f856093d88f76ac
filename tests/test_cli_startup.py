"""Commands load only what they use: `srp --help`, `srp kb ...` and `srp graph` import no
torch, pybullet, open3d or unified_planning (checked in a fresh interpreter)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("torch", "pybullet", "open3d", "unified_planning")
ROOT = Path(__file__).resolve().parent.parent

PROBE = """
import contextlib, io, json, sys
from cli.app import run
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = run(json.loads(sys.argv[1]))
print(json.dumps({"code": code, "heavy": [m for m in json.loads(sys.argv[2]) if m in sys.modules]}))
"""


def _probe(argv: list[str], tmp_path: Path) -> dict:
    env = dict(os.environ, SRP_KB=str(tmp_path / "kb"), SRP_RUNS=str(tmp_path / "runs"),
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [
    ["--help"],
    ["kb", "tasks"],
    ["kb", "show"],
    ["--json", "kb", "query", "ASK { ?s ?p ?o }"],
    ["graph", "goal_breakfast", "--json"],
    ["find", "--help"],
])
def test_light_commands_import_no_heavy_library(argv: list[str], tmp_path: Path) -> None:
    res = _probe(argv, tmp_path)
    assert res["code"] == 0
    assert res["heavy"] == [], f"srp {' '.join(argv)} imported {res['heavy']}"


def test_command_modules_import_nothing_heavy(tmp_path: Path) -> None:
    """Importing the whole app (every command registered) stays light too."""
    res = _probe(["plan", "--help"], tmp_path)
    assert res["heavy"] == []
