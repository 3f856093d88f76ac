"""The one place that prints: a rich console for reports, stdout JSON for ``--json``."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from typing import Any

from rich.console import Console

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)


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


def emit(as_json: bool, payload: dict[str, Any], render: Callable[[Console], None]) -> None:
    """Write ``payload`` as one JSON object on stdout, or call ``render`` for a rich report."""
    if as_json:
        sys.stdout.write(json.dumps(_clean(payload)) + "\n")
        sys.stdout.flush()
    else:
        render(console)


def error(lines: list[str] | str) -> None:
    """Print ``error: ...`` lines on stderr."""
    for line in [lines] if isinstance(lines, str) else lines:
        text = line if line.startswith("error:") else f"error: {line}"
        err_console.print(text, markup=False, soft_wrap=True)
