"""The server back end: any SPARQL 1.1 server over the SPARQL 1.1 Protocol (HTTP).

Requests go over one kept-alive HTTP/1.1 connection per thread and server. Queries POST
``application/sparql-query`` to the query URL and read SPARQL JSON results
(SELECT/ASK) or N-Triples (CONSTRUCT/DESCRIBE). Writes POST one
``application/sparql-update`` request holding every operation of the transaction
(``DELETE WHERE ...; INSERT DATA {...}``): a SPARQL 1.1 server applies one update
request atomically, so a failing batch changes nothing. The update URL defaults to the
query URL with its last path segment replaced by ``update`` (Oxigraph's and Fuseki's
layout). An unreachable server raises :class:`KBError` naming the URL.
"""

from __future__ import annotations

import html
import http.client
import io
import json
import re
import ssl
import threading
import urllib.error
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

from rdflib import BNode, Graph, Literal, URIRef

from srp_kb.errors import KBError
from srp_kb.kb.auth import Credentials, credentials_for, redact, redact_url, split_url, ssl_context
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


def _detail(exc: urllib.error.HTTPError) -> str:
    """The first line of an error answer; the <title> of an HTML page."""
    try:
        text = exc.read().decode("utf-8", "replace")
    except (OSError, http.client.HTTPException):
        text = ""
    title = re.search(r"<title[^>]*>(.*?)</title>", text, re.I | re.S)
    if title:
        text = html.unescape(title.group(1))
    elif "<" in text and ">" in text:
        text = html.unescape(re.sub(r"<[^>]+>", " ", text))
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return redact(lines[0][:300] if lines else str(exc.reason))


def _http_error(exc: urllib.error.HTTPError, shown: str, body: str, creds: Credentials) -> Exception:
    msg = _detail(exc)
    if exc.code == 400:
        return SyntaxError(_shift_lines(msg, body))
    if exc.code == 401:
        challenge = exc.headers.get("WWW-Authenticate", "") if exc.headers else ""
        if creds.source == "token":
            why = "expired or invalid" if "invalid_token" in challenge or "expired" in challenge.lower() else "refused"
            return KBError(f"the SPARQL server at {shown} answered 401 Unauthorized: the bearer token in "
                           f"SRP_SPARQL_TOKEN was {why}")
        if creds.source == "none":
            return KBError(f"the SPARQL server at {shown} answered 401 Unauthorized: it needs credentials and "
                           "none were given (set SRP_SPARQL_USER and SRP_SPARQL_PASSWORD, SRP_SPARQL_TOKEN or ~/.netrc)")
        return KBError(f"the SPARQL server at {shown} answered 401 Unauthorized: it refused "
                       f"{creds.describe()} (wrong user name or password?)")
    if exc.code == 403:
        return KBError(f"the SPARQL server at {shown} answered 403 Forbidden: {creds.describe()} may not do this")
    return KBError(f"the SPARQL server at {shown} answered {exc.code}: {msg}")


class RemoteBackend:
    """A SPARQL 1.1 server (see the module docstring; credentials: :mod:`srp_kb.kb.auth`)."""

    kind = "server"
    read_only = False

    def __init__(self, query_url: str, update_url: str | None = None, *, timeout_s: float = TIMEOUT_S) -> None:
        self.timeout_s = timeout_s
        for url in (query_url, update_url or query_url):
            parts = urlsplit(url)
            if parts.scheme not in ("http", "https") or not parts.hostname:
                raise KBError(
                    f"bad SPARQL endpoint URL '{redact_url(url)}'; expected e.g. http://127.0.0.1:7878/query"
                )
        self.query_url, self.creds = credentials_for(query_url)
        if update_url is None:
            self.update_url, self.update_creds = default_update_url(self.query_url), self.creds
        else:
            clean, user, _ = split_url(update_url)
            self.update_url, self.update_creds = (
                credentials_for(update_url) if user is not None else (clean, self.creds)
            )
        https = self.query_url.startswith("https:") or self.update_url.startswith("https:")
        self._tls = ssl_context() if https else None
        self._local = threading.local()  # per thread: {(scheme, host, port): HTTPConnection}
        #: the query form of the memory index, from the server's answers (:meth:`_note_server`)
        self.dialect = "sparql"

    @property
    def location(self) -> str:
        return redact_url(self.query_url)

    def close(self) -> None:
        """Close this thread's kept-alive connections (other threads' close with their thread)."""
        for conn in self._local.__dict__.pop("conns", {}).values():
            conn.close()

    def _connection(self, url: str) -> tuple[http.client.HTTPConnection, bool]:
        """This thread's kept-alive connection to ``url``'s host (new when none); (conn, reused)."""
        parts = urlsplit(url)
        key = (parts.scheme, parts.hostname or "", parts.port)
        pool: dict = self._local.__dict__.setdefault("conns", {})
        conn = pool.get(key)
        if conn is not None:
            return conn, True
        if parts.scheme == "https":
            conn = http.client.HTTPSConnection(key[1], parts.port, timeout=self.timeout_s, context=self._tls)
        else:
            conn = http.client.HTTPConnection(key[1], parts.port, timeout=self.timeout_s)
        pool[key] = conn
        return conn, False

    def _drop(self, url: str) -> None:
        parts = urlsplit(url)
        conn = self._local.__dict__.get("conns", {}).pop((parts.scheme, parts.hostname or "", parts.port), None)
        if conn is not None:
            conn.close()

    def _post(self, url: str, body: str, content_type: str, accept: str | None = None) -> tuple[str, bytes]:
        """POST over this thread's kept-alive HTTP/1.1 connection (one TCP connect per thread
        and server, not per request). A kept-alive connection the server has closed since
        is reopened once: every request srp sends is idempotent (a write's triples carry
        fixed IRIs), so a retry cannot write twice."""
        shown = redact_url(url)
        creds = self.update_creds if url == self.update_url else self.creds
        headers = {"Content-Type": f"{content_type}; charset=utf-8"}
        if accept:
            headers["Accept"] = accept
        if creds.header:
            headers["Authorization"] = creds.header
        parts = urlsplit(url)
        target = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
        data = body.encode("utf-8")
        for attempt in (0, 1):
            conn, reused = self._connection(url)
            try:
                conn.request("POST", target, body=data, headers=headers)
                resp = conn.getresponse()
                payload = resp.read()
            except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError) as exc:
                self._drop(url)
                if reused and attempt == 0:
                    continue  # the server closed the idle connection: reopen once
                raise KBError(
                    f"the SPARQL server at {shown} closed the connection in the middle of its answer "
                    f"({type(exc).__name__}); nothing was read"
                ) from None
            except http.client.HTTPException as exc:  # IncompleteRead, BadStatusLine
                self._drop(url)
                raise KBError(
                    f"the SPARQL server at {shown} closed the connection in the middle of its answer "
                    f"({type(exc).__name__}); nothing was read"
                ) from None
            except ssl.SSLCertVerificationError as exc:
                self._drop(url)
                raise KBError(
                    f"the TLS certificate of {shown} is not trusted: "
                    f"{redact(exc.verify_message or str(exc))} (name a CA bundle in SRP_SPARQL_CA)"
                ) from None
            except OSError as exc:
                self._drop(url)
                raise KBError(f"cannot reach the SPARQL server at {shown}: {redact(str(exc))}") from None
            if resp.will_close:
                self._drop(url)
            self._note_server(resp.headers)
            if not 200 <= resp.status < 300:
                err = urllib.error.HTTPError(url, resp.status, resp.reason, resp.headers, io.BytesIO(payload))
                raise _http_error(err, shown, body, creds) from None
            return resp.headers.get("Content-Type", ""), payload
        raise AssertionError("unreachable")  # pragma: no cover

    def _note_server(self, headers: http.client.HTTPMessage) -> None:
        """Pick the memory index's query form for this server's engine from its answer headers:
        ``Server: Oxigraph/...``, or Fuseki's ``Fuseki-Request-Id`` (Apache Jena)."""
        if self.dialect == "sparql":
            if "oxigraph" in headers.get("Server", "").lower():
                self.dialect = "oxigraph"
            elif headers.get("Fuseki-Request-Id") is not None:
                self.dialect = "jena"

    # -- reads ------------------------------------------------------------------------
    def _query(self, sparql: str) -> tuple[str, bytes]:
        """POST a query; the server's 400 is a SyntaxError (``KnowledgeBase.query`` reports it)."""
        return self._post(
            self.query_url, sparql_prefixes() + sparql, "application/sparql-query",
            "application/sparql-results+json, application/n-triples;q=0.9",
        )

    def _json(self, ctype: str, body: bytes) -> dict:
        """SPARQL JSON results, or :class:`KBError` for anything else (an HTML page, a cut answer)."""
        shown = self.location
        if "html" in ctype.lower():
            raise KBError(
                f"the SPARQL server at {shown} answered with an HTML page, not SPARQL results "
                "(is this the query URL of a SPARQL endpoint, e.g. http://host:3030/ds/query?)"
            )
        try:
            data = json.loads(body)
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            if "boolean" not in data:
                data["head"]["vars"], data["results"]["bindings"]  # noqa: B018 - shape check
            return data
        except (ValueError, KeyError, TypeError) as exc:
            raise KBError(
                f"the SPARQL server at {shown} sent an unreadable answer ({ctype or 'no content type'}): "
                f"{redact(str(exc))[:200]}"
            ) from None

    def _internal(self, sparql: str) -> dict:
        """The JSON answer of one of srp's own queries (a 400 here is the server's refusal)."""
        try:
            return self._json(*self._query(sparql))
        except SyntaxError as exc:
            raise KBError(f"the SPARQL server at {self.location} refused a query of srp: {exc}") from None

    def select(self, sparql: str) -> list[dict[str, Term]]:
        data = self._internal(sparql)
        try:
            return [{k: _from_json(v) for k, v in b.items()} for b in data["results"]["bindings"]]
        except (KeyError, TypeError, AttributeError) as exc:
            raise KBError(f"the SPARQL server at {self.location} sent malformed bindings: {exc}") from None

    def ask(self, sparql: str) -> bool:
        data = self._internal(sparql)
        if not isinstance(data.get("boolean"), bool):
            raise KBError(f"the SPARQL server at {self.location} answered an ASK query without a boolean")
        return data["boolean"]

    def select_raw(self, sparql: str) -> list[list[str | None]]:
        data = self._internal(sparql)
        try:
            names = data["head"]["vars"]
            return [[b[n]["value"] if n in b else None for n in names] for b in data["results"]["bindings"]]
        except (KeyError, TypeError) as exc:
            raise KBError(f"the SPARQL server at {self.location} sent malformed bindings: {exc}") from None

    def query(self, sparql: str) -> QueryResult:
        ctype, body = self._query(sparql)
        if "json" in ctype or "html" in ctype:
            data = self._json(ctype, body)
            if "boolean" in data:
                return QueryResult(kind="ask", boolean=bool(data["boolean"]))
            try:
                rows = [{k: _from_json(v) for k, v in b.items()} for b in data["results"]["bindings"]]
            except (KeyError, TypeError, AttributeError) as exc:
                raise KBError(f"the SPARQL server at {self.location} sent malformed bindings: {exc}") from None
            return QueryResult(kind="select", vars=list(data["head"]["vars"]), rows=rows)
        g = Graph()
        try:
            g.parse(data=body.decode("utf-8", "replace"), format="nt")
        except Exception as exc:  # noqa: BLE001 - any parser failure is the server's answer
            raise KBError(f"the SPARQL server at {self.location} sent unreadable triples: {redact(str(exc))[:200]}") from None
        return QueryResult(kind="construct", triples=[(s, p, o) for s, p, o in g])  # type: ignore[misc]

    def count_triples(self) -> int:
        rows = self.select_raw("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
        return int(rows[0][0] or 0)

    # -- writes -----------------------------------------------------------------------
    def write(self, deletes: list[str], lines: list[str], after: Sequence[str] = ()) -> None:
        """All of ``deletes``, one INSERT DATA of ``lines`` and ``after`` in a single update request."""
        ops = list(deletes)
        if lines:
            ops.append("INSERT DATA {\n" + "\n".join(lines) + "\n}")
        ops.extend(after)
        if ops:
            self.update(" ;\n".join(ops))

    def update(self, sparql: str) -> None:
        try:
            self._post(self.update_url, sparql_prefixes() + sparql, "application/sparql-update")
        except SyntaxError as exc:
            raise KBError(f"the SPARQL server at {redact_url(self.update_url)} refused the update: {exc}") from None

    def clear(self) -> None:
        self.update("DROP ALL")

    def export_turtle(self, path: Path) -> None:
        """CONSTRUCT everything as N-Triples and write it as Turtle with pyoxigraph's streaming
        parser and serializer: the server's lexical forms are kept exactly (an Oxigraph store
        in between would canonicalise ``"1.0"^^xsd:double`` to ``"1"``, and importing that
        back into Fuseki would add a second literal)."""
        import pyoxigraph as ox

        _, body = self._post(
            self.query_url, "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }", "application/sparql-query",
            "application/n-triples",
        )
        try:
            triples = list(ox.parse(body, format=ox.RdfFormat.N_TRIPLES))
        except (SyntaxError, ValueError) as exc:
            raise KBError(f"the SPARQL server at {self.location} sent unreadable triples: {redact(str(exc))[:200]}") from None
        ox.serialize(triples, str(path), format=ox.RdfFormat.TURTLE, prefixes=PREFIXES)

    def graph(self) -> Graph:
        """A local rdflib Graph copy of the server's default graph."""
        res = self.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }")
        g = Graph()
        for p, iri in PREFIXES.items():
            g.bind(p, iri)
        for t in res.triples:
            g.add(t)
        return g
