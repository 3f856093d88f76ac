"""docs/benchmarks.md sections: one replaced at a time, plots copied beside the page."""

from __future__ import annotations

from pathlib import Path

from srp_kb.bench.base import BenchResult
from srp_kb.bench.report import write_section


def test_a_section_is_replaced_alone_and_its_plots_travel_with_the_page(tmp_path: Path) -> None:
    runs, docs = tmp_path / "runs", tmp_path / "docs"
    runs.mkdir()
    plot = runs / "bench_x.png"
    plot.write_bytes(b"\x89PNG first")
    page = docs / "benchmarks.md"
    write_section(page, "srp bench x", BenchResult("X bench", [{"method": "a", "value": 1}], [plot], ["a note"]))
    write_section(page, "srp bench y", BenchResult("Y bench", [{"method": "b", "value": 2}]))
    plot.write_bytes(b"\x89PNG second")
    write_section(page, "srp bench x", BenchResult("X bench", [{"method": "a", "value": 3}], [plot]))
    text = page.read_text()
    assert text.count("## X bench") == 1 and text.count("## Y bench") == 1
    assert "| a | 3 |" in text and "| a | 1 |" not in text and "| b | 2 |" in text
    assert "a note" not in text
    assert "![bench_x](images/bench_x.png)" in text
    assert (docs / "images" / "bench_x.png").read_bytes() == b"\x89PNG second"
