"""KB fixtures: two real SPARQL servers for the session, and a ``kb`` on every back end.

- ``oxigraph_server``: ``oxigraph serve`` on a free loopback port (no credentials);
- ``fuseki_server``: Apache Jena Fuseki 5.6.0 (in-memory dataset, HTTP basic auth), its
  jar fetched once per machine with ``mvn dependency:copy`` into ``~/.cache/srp/fuseki``
  (:mod:`srp_kb.kb.fuseki`); skipped, saying why, where java or mvn are missing;
- ``sparql_server``: each of the two in turn, as a :class:`Server` (its credentials are
  put in ``SRP_SPARQL_USER`` / ``SRP_SPARQL_PASSWORD`` for the test, subprocesses too);
- ``kb``: an empty KnowledgeBase on the embedded store and on each server.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from srp_kb.errors import KBError
from srp_kb.kb import KnowledgeBase
from srp_kb.kb.server import OxigraphServer

SERVERS = ["oxigraph", "fuseki"]


@dataclass(frozen=True)
class Server:
    """A running SPARQL server of the session: its name, query URL and credentials."""

    name: str
    url: str
    env: dict[str, str] = field(default_factory=dict)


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


@pytest.fixture(scope="session")
def fuseki_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """Start Fuseki (basic auth) on a free loopback port; yields it as a :class:`Server`."""
    from srp_kb.kb.fuseki import FusekiServer, tools_missing

    why = tools_missing()
    if why:
        pytest.skip(f"Fuseki tests skipped: {why}")
    server = FusekiServer(tmp_path_factory.mktemp("fuseki"))
    try:
        url = server.start()
    except KBError as exc:
        pytest.fail(str(exc))
    try:
        yield Server("fuseki", url, server.env)
    finally:
        server.stop()


@pytest.fixture(params=SERVERS)
def sparql_server(request: pytest.FixtureRequest) -> Server:
    """Each real server in turn, emptied, with its credentials in the environment."""
    return request.getfixturevalue(f"{request.param}_server_env")


@pytest.fixture(params=["embedded", *SERVERS])
def kb(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[KnowledgeBase]:
    """An empty KnowledgeBase: a fresh store folder, or a session server cleared."""
    if request.param == "embedded":
        base = KnowledgeBase.embedded(tmp_path / "kb_store")
    else:
        server: Server = request.getfixturevalue(f"{request.param}_server_env")
        base = KnowledgeBase.remote(server.url)
    try:
        yield base
    finally:
        base.close()


@pytest.fixture
def oxigraph_server_env(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Server:
    return _with_env(Server("oxigraph", request.getfixturevalue("oxigraph_server")), monkeypatch)


@pytest.fixture
def fuseki_server_env(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Server:
    return _with_env(request.getfixturevalue("fuseki_server"), monkeypatch)


def _with_env(server: Server, monkeypatch: pytest.MonkeyPatch) -> Server:
    for key in ("SRP_SPARQL_USER", "SRP_SPARQL_PASSWORD", "SRP_SPARQL_TOKEN"):
        monkeypatch.delenv(key, raising=False)
    for key, value in server.env.items():
        monkeypatch.setenv(key, value)
    KnowledgeBase.remote(server.url).clear()
    return server


def kb_cli_args(kb: KnowledgeBase) -> list[str]:
    """Global options that point ``srp`` at the same KB as ``kb`` (credentials: environment)."""
    return ["--kb", kb.location] if kb.kind == "embedded" else ["--endpoint", kb.location]
