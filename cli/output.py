"""The one place that prints: a rich console for reports, stdout JSON for ``--json``,
``error:`` lines and progress lines on stderr."""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)

#: how many JSON objects `emit` has written (so an error after a payload adds no second one)
_emitted = [0]


def emitted_count() -> int:
    return _emitted[0]


def _clean(value: Any) -> Any:
    """Make a value JSON-safe: tuples to lists, numpy/torch scalars to floats, NaN to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return _clean(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


def write_json(payload: dict[str, Any]) -> None:
    """One JSON object on one stdout line."""
    sys.stdout.write(json.dumps(_clean(payload)) + "\n")
    sys.stdout.flush()
    _emitted[0] += 1


def emit(as_json: bool, payload: dict[str, Any], render: Callable[[Console], None]) -> None:
    """Write ``payload`` as one JSON object on stdout, or call ``render`` for a rich report."""
    if as_json:
        write_json(payload)
    else:
        render(console)


def error_text(lines: list[str] | str) -> list[str]:
    return [line if line.startswith("error:") else f"error: {line}" for line in
            ([lines] if isinstance(lines, str) else lines)]


def error(lines: list[str] | str) -> None:
    """Print ``error: ...`` lines on stderr."""
    for text in error_text(lines):
        err_console.print(text, markup=False, soft_wrap=True)


def json_error(lines: list[str] | str, exit_code: int) -> None:
    """The ``--json`` form of an error on stdout: ``{"error": text, "exit_code": n}``."""
    text = "\n".join(t.removeprefix("error: ") for t in error_text(lines))
    write_json({"error": text, "exit_code": exit_code})


class ProgressLine:
    """A rich progress line on stderr: spinner, stage, done/total when known, wall time.

    ``update(stage, done, total)`` is a benchmark/mapping progress callback; ``log(line)`` a
    teach/do log callback (the line goes above the bar and becomes the stage)."""

    def __init__(self, bar: Any, task: Any, enabled: bool) -> None:
        self._bar, self._task, self.enabled = bar, task, enabled
        self.started = time.perf_counter()

    def update(self, stage: str, done: int | None = None, total: int | None = None) -> None:
        if self._bar is None:
            return
        fields: dict[str, Any] = {"description": stage}
        if total is not None:
            fields.update(total=max(total, 1), completed=done or 0)
        self._bar.update(self._task, **fields)

    def log(self, line: str) -> None:
        if not self.enabled:
            return
        err_console.print(f"  {line}", markup=False, highlight=False)
        if self._bar is not None:
            self._bar.update(self._task, description=line[:70])

    def stage(self, name: str) -> Callable[[str], None]:
        """A log callback whose lines are prefixed by the stage ``name``."""
        return lambda line: self.log(f"[{name}] {line}")

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self.started


@contextmanager
def progress_line(enabled: bool, description: str) -> Iterator[ProgressLine]:
    """Show a progress line on stderr while the block runs (``enabled`` False: nothing). When
    stderr is no terminal there is no live line, and logged lines are plain stderr lines."""
    if not enabled or not err_console.is_terminal:
        yield ProgressLine(None, None, enabled)
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(bar_width=24),
                  MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err_console, transient=True, redirect_stdout=False, redirect_stderr=False) as bar:
        yield ProgressLine(bar, bar.add_task(description, total=None), True)
