"""The embedded back end: an Oxigraph store on disk (pyoxigraph, shared with oxrdflib).

One process holds a store folder's write lock (RocksDB). Inside a process every handle
on a folder shares one :class:`pyoxigraph.Store` (a cache keyed by the resolved path),
so two commands run in one process, or a KnowledgeBase opened twice, do not fight over
the lock; the folder is released when its last handle is closed or garbage-collected. When another process holds the folder, the store is opened read-only: queries
work, writes raise :class:`KBError` naming the folder.

Writes are one pyoxigraph transaction each: ``Store.load`` of N-Triples text when a
batch only adds, one ``Store.update`` (DELETE ...; INSERT DATA {...}) when it also
removes; either applies fully or not at all.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Sequence
from pathlib import Path

import pyoxigraph as ox
from rdflib import BNode, Graph, Literal, URIRef

from srp_kb.errors import KBError
from srp_kb.kb.queries import QueryResult, Term
from srp_kb.kb.terms import PREFIXES
from srp_kb.paths import expand_user

_LOCK = threading.Lock()
_OPEN: dict[Path, list] = {}  # path -> [store, handles, read_only]


def _open_store(path: Path) -> tuple[ox.Store, bool]:
    with _LOCK:
        entry = _OPEN.get(path)
        if entry is not None:
            entry[1] += 1
            return entry[0], entry[2]
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise KBError(f"cannot create the KB folder {path}: {exc.strerror or exc}") from exc
        read_only = False
        try:
            store = ox.Store(str(path))
        except OSError as exc:
            if "lock" not in str(exc).lower():
                raise KBError(f"cannot open the KB at {path}: {exc}") from exc
            try:
                store = ox.Store.read_only(str(path))
            except OSError as exc2:
                raise KBError(
                    f"the KB at {path} is in use by another process and cannot be read: {exc2}"
                ) from exc2
            read_only = True
        _OPEN[path] = [store, 1, read_only]
        return store, read_only


def _release(path: Path) -> None:
    with _LOCK:
        entry = _OPEN.get(path)
        if entry is None:
            return
        entry[1] -= 1
        if entry[1] <= 0:
            del _OPEN[path]


def from_ox(term: object) -> Term:
    """A pyoxigraph term as an rdflib term."""
    if isinstance(term, ox.NamedNode):
        return URIRef(term.value)
    if isinstance(term, ox.BlankNode):
        return BNode(term.value)
    if isinstance(term, ox.Literal):
        if term.language:
            return Literal(term.value, lang=term.language)
        return Literal(term.value, datatype=URIRef(term.datatype.value))
    raise KBError(f"unsupported RDF term {term!r}")


class EmbeddedBackend:
    """An on-disk Oxigraph store (see the module docstring)."""

    kind = "embedded"
    #: the query form of the memory index (:func:`srp_kb.kb.memory.index_query`)
    dialect = "oxigraph"

    def __init__(self, path: str | Path) -> None:
        self._closed = True
        self.path = expand_user(path).resolve()
        self.store, self.read_only = _open_store(self.path)
        self._closed = False

    @property
    def location(self) -> str:
        return str(self.path)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.store = None  # type: ignore[assignment]  # drop our reference: frees the lock
            _release(self.path)

    def __del__(self) -> None:  # a handle dropped without close() still releases the folder
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()

    def _check_writable(self) -> None:
        if self.read_only:
            raise KBError(
                f"the KB at {self.path} is in use by another process; it is open read-only here "
                "(wait for the other srp command, or give --kb another folder)"
            )

    # -- reads ------------------------------------------------------------------------
    def select(self, sparql: str) -> list[dict[str, Term]]:
        """Rows of a SELECT query as {variable: rdflib term} (unbound variables absent)."""
        res = self.store.query(sparql, prefixes=PREFIXES)
        assert isinstance(res, ox.QuerySolutions)
        names = [v.value for v in res.variables]
        out = []
        for sol in res:
            row = {}
            for n, val in zip(names, sol, strict=True):
                if val is not None:
                    row[n] = from_ox(val)
            out.append(row)
        return out

    def select_raw(self, sparql: str) -> list[list[str | None]]:
        """Rows of a SELECT as lexical values only (the fast path of the memories)."""
        res = self.store.query(sparql, prefixes=PREFIXES)
        assert isinstance(res, ox.QuerySolutions)
        return [[None if v is None else v.value for v in sol] for sol in res]

    def ask(self, sparql: str) -> bool:
        """The answer of an ASK query."""
        return bool(self.store.query(sparql, prefixes=PREFIXES))

    def query(self, sparql: str) -> QueryResult:
        """Any read query, parsed and run by Oxigraph (SyntaxError passes through)."""
        res = self.store.query(sparql, prefixes=PREFIXES)
        if isinstance(res, ox.QueryBoolean):
            return QueryResult(kind="ask", boolean=bool(res))
        if isinstance(res, ox.QuerySolutions):
            names = [v.value for v in res.variables]
            rows = [
                {n: from_ox(v) for n, v in zip(names, sol, strict=True) if v is not None} for sol in res
            ]
            return QueryResult(kind="select", vars=names, rows=rows)
        triples = [(from_ox(t.subject), from_ox(t.predicate), from_ox(t.object)) for t in res]
        return QueryResult(kind="construct", triples=triples)

    def count_triples(self) -> int:
        return len(self.store)

    # -- writes -----------------------------------------------------------------------
    def write(self, deletes: list[str], lines: list[str], after: Sequence[str] = ()) -> None:
        """Apply ``deletes`` (update operations), add ``lines`` (N-Triples), then run ``after``, atomically."""
        self._check_writable()
        if not deletes and not lines and not after:
            return
        try:
            if not deletes and not after:
                self.store.load("\n".join(lines), format=ox.RdfFormat.N_TRIPLES, to_graph=ox.DefaultGraph())
            else:
                ops = list(deletes)
                if lines:
                    ops.append("INSERT DATA {\n" + "\n".join(lines) + "\n}")
                ops.extend(after)
                self.store.update(" ;\n".join(ops), prefixes=PREFIXES)
        except (SyntaxError, ValueError, OSError) as exc:
            raise KBError(f"the KB at {self.path} refused the write: {exc}") from exc

    def update(self, sparql: str) -> None:
        """Run one SPARQL update (internal use: clearing, deleting); transactional."""
        self._check_writable()
        self.store.update(sparql, prefixes=PREFIXES)

    def bulk_load_ntriples(self, text: str) -> None:
        """Fast non-transactional load of many triples (benchmarks only)."""
        self._check_writable()
        self.store.bulk_load(text, format=ox.RdfFormat.N_TRIPLES, to_graph=ox.DefaultGraph())

    def bulk_load_file(self, path: Path) -> None:
        """Fast non-transactional load of an N-Triples file, then a compaction (benchmarks only):
        one pass of the bulk loader; ``optimize`` merges its files, without which range scans
        (the memory index) ran 3x slower at 10^6 observations."""
        self._check_writable()
        self.store.bulk_load(path=str(path), format=ox.RdfFormat.N_TRIPLES, to_graph=ox.DefaultGraph(), lenient=True)
        self.store.optimize()

    def clear(self) -> None:
        self._check_writable()
        self.store.clear()

    def export_turtle(self, path: Path) -> None:
        self.store.dump(str(path), format=ox.RdfFormat.TURTLE, from_graph=ox.DefaultGraph(), prefixes=PREFIXES)

    def graph(self) -> Graph:
        """An rdflib Graph (oxrdflib) on this very store."""
        from oxrdflib import OxigraphStore
        from rdflib.graph import DATASET_DEFAULT_GRAPH_ID

        return Graph(store=OxigraphStore(store=self.store), identifier=DATASET_DEFAULT_GRAPH_ID)
