"""Benchmark figures into docs/benchmarks.md: one section per benchmark, replaced on rerun."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import re
import shutil
from pathlib import Path
from typing import Any

from srp_kb.bench.base import BenchResult


def machine_line() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _one_table(rows: list[dict[str, Any]]) -> str:
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(_fmt(row.get(k, "")) for k in keys) + " |" for row in rows]
    return "\n".join(out) + "\n"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """Rows as markdown tables: consecutive rows of the same kind (same first column, at most two
    columns more than the wider of them) share one table; a different kind of row starts a new one."""
    if not rows:
        return "(no rows)\n"
    groups: list[list[dict[str, Any]]] = []
    group_keys: set[str] = set()
    for row in rows:
        if groups and next(iter(groups[-1][0])) == next(iter(row), None) and \
                len(group_keys | set(row)) <= max(len(group_keys), len(row)) + 2:
            groups[-1].append(row)
            group_keys |= set(row)
        else:
            groups.append([row])
            group_keys = set(row)
    return "\n".join(_one_table(g) for g in groups)


def write_section(path: Path, command: str, result: BenchResult) -> None:
    """Replace (or append) the section headed ``## <result.title>`` in ``path``."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    body = [f"## {result.title}", "", f"`{command}` on {machine_line()}, {stamp}.", ""]
    body.append(markdown_table(result.rows))
    for note in result.notes:
        body.append(f"- {note}")
    if result.notes:
        body.append("")
    images = path.parent / "images"      # the plots travel with the page (runs/ is not kept)
    for plot in result.plots:
        src = Path(plot)
        if src.is_file():
            images.mkdir(parents=True, exist_ok=True)
            if src.resolve() != (images / src.name).resolve():
                shutil.copyfile(src, images / src.name)
        body.append(f"![{src.stem}](images/{src.name})")
    section = "\n".join(body).rstrip() + "\n\n"
    text = path.read_text() if path.exists() else "# Benchmarks\n\nFigures measured by `srp bench`.\n\n"
    pattern = re.compile(rf"^## {re.escape(result.title)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(lambda _m: section, text) if pattern.search(text) else text.rstrip() + "\n\n" + section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
