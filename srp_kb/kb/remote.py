"""The server back end: any SPARQL 1.1 server over the SPARQL 1.1 Protocol (HTTP).

Queries POST ``application/sparql-query`` to the query URL and read SPARQL JSON results
(SELECT/ASK) or N-Triples (CONSTRUCT/DESCRIBE). Writes POST one
``application/sparql-update`` request holding every operation of the transaction
(``DELETE WHERE ...; INSERT DATA {...}``): a SPARQL 1.1 server applies one update
request atomically, so a failing batch changes nothing. The update URL defaults to the
query URL with its last path segment replaced by ``update`` (Oxigraph's and Fuseki's
layout). An unreachable server raises :class:`KBError` naming the URL.
"""

from __future__ import annotations

import json
import re
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

from rdflib import BNode, Graph, Literal, URIRef

from srp_kb.errors import KBError
from srp_kb.kb.queries import QueryResult, Term
from srp_kb.kb.terms import PREFIXES, sparql_prefixes

TIMEOUT_S = 60.0


def default_update_url(query_url: str) -> str:
    """``http://h/ds/query`` -> ``http://h/ds/update`` (also ``.../sparql`` -> ``.../update``)."""
    parts = urlsplit(query_url)
    path = parts.path.rstrip("/")
    head = path.rsplit("/", 1)[0] if "/" in path else ""
    return urlunsplit((parts.scheme, parts.netloc, f"{head}/update", "", ""))


def _from_json(b: dict) -> Term:
    kind = b["type"]
    if kind == "uri":
        return URIRef(b["value"])
    if kind == "bnode":
        return BNode(b["value"])
    if "xml:lang" in b:
        return Literal(b["value"], lang=b["xml:lang"])
    dt = b.get("datatype")
    return Literal(b["value"], datatype=URIRef(dt) if dt else None)


def _shift_lines(msg: str, body: str) -> str:
    """Report parser positions in the user's text, not after our PREFIX lines."""
    n = sparql_prefixes().count("\n") if body.startswith(sparql_prefixes()) else 0
    return re.sub(r"at (\d+):", lambda m: f"at {max(int(m.group(1)) - n, 1)}:", msg, count=1)


class RemoteBackend:
    """A SPARQL 1.1 server (see the module docstring)."""

    kind = "server"
    read_only = False

    def __init__(self, query_url: str, update_url: str | None = None) -> None:
        parts = urlsplit(query_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise KBError(f"bad SPARQL endpoint URL '{query_url}'; expected e.g. http://127.0.0.1:7878/query")
        self.query_url = query_url
        self.update_url = update_url or default_update_url(query_url)

    @property
    def location(self) -> str:
        return self.query_url

    def close(self) -> None:
        return None

    def _post(self, url: str, body: str, content_type: str, accept: str | None = None) -> tuple[str, bytes]:
        headers = {"Content-Type": f"{content_type}; charset=utf-8"}
        if accept:
            headers["Accept"] = accept
        req = urllib.request.Request(url, data=body.encode("utf-8"), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=TIMEOUT_S) as resp:
                return resp.headers.get("Content-Type", ""), resp.read()
        except urllib.error.HTTPError as exc:
            detail = exc.read().decode("utf-8", "replace").strip().splitlines()
            msg = detail[0] if detail else exc.reason
            if exc.code == 400:
                raise SyntaxError(_shift_lines(msg, body)) from exc
            raise KBError(f"the SPARQL server at {url} answered {exc.code}: {msg}") from exc
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise KBError(f"cannot reach the SPARQL server at {url}: {reason}") from exc

    # -- reads ------------------------------------------------------------------------
    def _query(self, sparql: str) -> tuple[str, bytes]:
        return self._post(
            self.query_url, sparql_prefixes() + sparql, "application/sparql-query",
            "application/sparql-results+json, application/n-triples;q=0.9",
        )

    def _json(self, body: bytes) -> dict:
        try:
            data = json.loads(body)
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            return data
        except ValueError as exc:
            raise KBError(f"the SPARQL server at {self.query_url} sent an unreadable answer: {exc}") from exc

    def select(self, sparql: str) -> list[dict[str, Term]]:
        _, body = self._query(sparql)
        data = self._json(body)
        return [{k: _from_json(v) for k, v in b.items()} for b in data["results"]["bindings"]]

    def select_raw(self, sparql: str) -> list[list[str | None]]:
        _, body = self._query(sparql)
        data = self._json(body)
        names = data["head"]["vars"]
        return [[b[n]["value"] if n in b else None for n in names] for b in data["results"]["bindings"]]

    def query(self, sparql: str) -> QueryResult:
        ctype, body = self._query(sparql)
        if "json" in ctype:
            data = self._json(body)
            if "boolean" in data:
                return QueryResult(kind="ask", boolean=bool(data["boolean"]))
            rows = [{k: _from_json(v) for k, v in b.items()} for b in data["results"]["bindings"]]
            return QueryResult(kind="select", vars=list(data["head"]["vars"]), rows=rows)
        g = Graph()
        try:
            g.parse(data=body.decode("utf-8", "replace"), format="nt")
        except Exception as exc:  # noqa: BLE001 - any parser failure is the server's answer
            raise KBError(f"the SPARQL server at {self.query_url} sent unreadable triples: {exc}") from exc
        return QueryResult(kind="construct", triples=[(s, p, o) for s, p, o in g])  # type: ignore[misc]

    def count_triples(self) -> int:
        rows = self.select_raw("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
        return int(rows[0][0] or 0)

    # -- writes -----------------------------------------------------------------------
    def write(self, deletes: list[str], lines: list[str]) -> None:
        """All of ``deletes`` and one INSERT DATA of ``lines`` in a single update request."""
        ops = list(deletes)
        if lines:
            ops.append("INSERT DATA {\n" + "\n".join(lines) + "\n}")
        if ops:
            self.update(" ;\n".join(ops))

    def update(self, sparql: str) -> None:
        try:
            self._post(self.update_url, sparql_prefixes() + sparql, "application/sparql-update")
        except SyntaxError as exc:
            raise KBError(f"the SPARQL server at {self.update_url} refused the update: {exc}") from exc

    def clear(self) -> None:
        self.update("DROP ALL")

    def export_turtle(self, path: Path) -> None:
        """CONSTRUCT everything as N-Triples, write Turtle with pyoxigraph (exact lexical forms)."""
        import pyoxigraph as ox

        _, body = self._post(
            self.query_url, "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }", "application/sparql-query",
            "application/n-triples",
        )
        mem = ox.Store()
        mem.load(body, format=ox.RdfFormat.N_TRIPLES, to_graph=ox.DefaultGraph())
        mem.dump(str(path), format=ox.RdfFormat.TURTLE, from_graph=ox.DefaultGraph(), prefixes=PREFIXES)

    def graph(self) -> Graph:
        """A local rdflib Graph copy of the server's default graph."""
        res = self.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }")
        g = Graph()
        for p, iri in PREFIXES.items():
            g.bind(p, iri)
        for t in res.triples:
            g.add(t)
        return g
