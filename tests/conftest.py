"""Shared fixtures: a seed, an isolated KB folder and runs/ folder, and a CLI runner."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import settings

from cli.app import run

# CI (``.ci/run``) draws the same generated inputs on every run (``derandomize``), so a commit
# that passed there passes again; a developer's ``make test`` explores new ones each run and
# prints the failing case to pin with ``@example``.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("SRP_HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["SRP_HYPOTHESIS_PROFILE"])

# fixtures owned by one part live in their own modules (tests/fixtures_*.py)
pytest_plugins = [
    p.stem and f"tests.{p.stem}" for p in sorted(Path(__file__).parent.glob("fixtures_*.py"))
]


@pytest.fixture
def seed() -> int:
    return 1234


@pytest.fixture(autouse=True)
def _isolated_state(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test gets its own KB folder and runs/ folder."""
    monkeypatch.setenv("SRP_KB", str(tmp_path / "kb"))
    monkeypatch.setenv("SRP_RUNS", str(tmp_path / "runs"))


@dataclass
class CliResult:
    code: int
    out: str
    err: str

    def json(self) -> dict:
        return json.loads(self.out)


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """``cli("graph", path, "--json")`` runs srp in-process and returns code, stdout, stderr."""

    def invoke(*argv: str) -> CliResult:
        capsys.readouterr()
        code = run([str(a) for a in argv])
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return invoke
