"""What every benchmark returns, and how it reports progress (the CLI draws it)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class BenchOptions:
    quick: bool = False
    seed: int = 0
    out_dir: Path = Path("runs")
    #: where `srp bench` appends its figures (docs/benchmarks.md); None to skip
    report_path: Path | None = None
    #: `--generated N`: run N generated inputs (scenes, worlds) instead of / beside the shipped ones
    generated: int = 0
    #: `--env sim|geometric`: the environment a benchmark runs in (sim = the pybullet Fetch)
    env: str = "sim"
    #: `--sensor ideal|kinect`: the depth camera / detector model
    sensor: str = "kinect"
    #: `--concurrency`: the many-writers / many-readers variant (bench kb)
    concurrency: bool = False


@dataclass
class BenchResult:
    """``rows`` are the benchmark table (one dict per row); ``plots`` PNG paths."""

    title: str
    rows: list[dict[str, Any]]
    plots: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"rows": self.rows, "plots": [str(p) for p in self.plots]}


#: progress callback: (stage description, done, total)
Progress = Callable[[str, int, int], None]


def no_progress(stage: str, done: int, total: int) -> None:
    return None
