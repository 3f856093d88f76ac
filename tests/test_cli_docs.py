"""The docs stay true: README's benchmark index is generated from docs/benchmarks.md (and in
step with it), README links stay inside the repository, docs/cli.md names every command."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent


def _script():  # noqa: ANN202 - the module scripts/readme_table.py
    if "readme_table" in sys.modules:
        return sys.modules["readme_table"]
    spec = importlib.util.spec_from_file_location("readme_table", ROOT / "scripts" / "readme_table.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules["readme_table"] = module          # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_readme_benchmarks_are_in_step_with_docs() -> None:
    assert _script().main(["--check", "--root", str(ROOT)]) == 0, \
        "README.md is out of date: run python scripts/readme_table.py"


def test_the_generated_block_quotes_every_section_and_table() -> None:
    rt = _script()
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    block = rt.render(text)
    for sec in rt.parse(text):
        assert f"#{rt.anchor(sec.title)})" in block
        for table in sec.tables:
            assert "\n".join(table) in block


def test_the_index_shows_a_sections_status_line_else_its_first_verdicts() -> None:
    rt = _script()
    text = ("## A\n\n> **Status (round 7):** target met: 9/10\n\n- the target was met\n\n"
            "## B\n\n" + "".join(f"- target {k} met\n" for k in range(7)))
    a, b = rt.parse(text)
    assert a.status.startswith("**Status (round 7):**") and not b.status
    block = rt.render(text)
    row_a = next(line for line in block.splitlines() if line.startswith("| [A]"))
    row_b = next(line for line in block.splitlines() if line.startswith("| [B]"))
    assert "target met: 9/10" in row_a and "the target was met" not in row_a
    assert "target 3 met" in row_b and "target 4 met" not in row_b and "more in the section" in row_b


def test_readme_links_stay_inside_the_repository() -> None:
    readme = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)]+)\)", readme):
        if target.startswith(("http://", "https://", "#", "mailto:")):
            continue
        path = (ROOT / target.split("#", 1)[0]).resolve()
        assert ROOT in path.parents or path == ROOT, f"README links outside the repo: {target}"
        assert path.exists(), f"README links a missing file: {target}"


def test_cli_doc_names_every_command() -> None:
    from typer.main import get_command

    from cli.app import app

    doc = (ROOT / "docs" / "cli.md").read_text()
    group = get_command(app)
    for name in group.commands:  # type: ignore[attr-defined]
        assert f"`srp {name}" in doc, f"docs/cli.md does not describe `srp {name}`"
    scenes = (ROOT / "docs" / "scenes.md").read_text()
    for rel in ("in(a, b)", "on(a, b)", "clear(a)", "near(a, b)", "placements", "srp_scene: 1"):
        assert rel in scenes


_cells = st.one_of(st.integers(-10**6, 10**6), st.floats(-1e6, 1e6, allow_nan=False),
                   st.text(alphabet="abcxyz _-.", min_size=1, max_size=8))


@settings(max_examples=30, deadline=None)
@given(rows=st.lists(st.fixed_dictionaries({"k": _cells, "v": _cells}), min_size=1, max_size=6),
       title=st.text(alphabet="abcdefgh ()-:.0123", min_size=3, max_size=30).filter(lambda t: t.strip()))
def test_any_written_section_comes_through(rows: list[dict], title: str, tmp_path_factory) -> None:  # noqa: ANN001
    """What srp bench writes (srp_kb.bench.report.write_section) the generator reads back whole."""
    from srp_kb.bench.base import BenchResult
    from srp_kb.bench.report import write_section

    rt = _script()
    path = tmp_path_factory.mktemp("b") / "benchmarks.md"
    write_section(path, "srp bench x", BenchResult(title.strip(), rows, notes=["target: met"]))
    secs = rt.parse(path.read_text())
    assert [s.title for s in secs] == [title.strip()]
    assert sum(len(t) - 2 for t in secs[0].tables) == len(rows)
    block = rt.render(path.read_text())
    assert rt.update(rt.update("# R\n", block), block) == rt.update("# R\n", block)
    assert "target: met" in block
