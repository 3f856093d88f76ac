"""KB fixtures: a real ``oxigraph serve`` for the session, and a ``kb`` on both back ends."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from srp_kb.errors import KBError
from srp_kb.kb import KnowledgeBase
from srp_kb.kb.server import OxigraphServer


@pytest.fixture(scope="session")
def oxigraph_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """Start ``oxigraph serve`` on a free loopback port; yields its query URL; stops it."""
    server = OxigraphServer(tmp_path_factory.mktemp("oxigraph") / "store")
    try:
        url = server.start()
    except KBError as exc:
        pytest.fail(str(exc))
    try:
        yield url
    finally:
        server.stop()


@pytest.fixture(params=["embedded", "server"])
def kb(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[KnowledgeBase]:
    """An empty KnowledgeBase: a fresh store folder, or the session server cleared."""
    if request.param == "embedded":
        base = KnowledgeBase.embedded(tmp_path / "kb_store")
    else:
        base = KnowledgeBase.remote(request.getfixturevalue("oxigraph_server"))
        base.clear()
    try:
        yield base
    finally:
        base.close()


def kb_cli_args(kb: KnowledgeBase) -> list[str]:
    """Global options that point ``srp`` at the same KB as ``kb``."""
    return ["--kb", kb.location] if kb.kind == "embedded" else ["--endpoint", kb.location]
