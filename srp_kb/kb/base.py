"""The :class:`KnowledgeBase`: one API over the embedded store and a SPARQL server.

Writes go through a :class:`Txn`, a buffer of delete operations and N-Triples lines that
is applied in one atomic back-end write when the ``with kb.transaction():`` block ends
normally and dropped when it raises. A write method called without ``txn=`` makes its
own one-write transaction. Reads inside a block do not see its buffered writes.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

import pyoxigraph as ox
from rdflib import Graph

from srp_kb.errors import InputError, KBError, UnknownNameError
from srp_kb.kb import memory as M
from srp_kb.kb import queries as Q
from srp_kb.kb import records as R
from srp_kb.kb import terms as T
from srp_kb.kb.embedded import EmbeddedBackend
from srp_kb.kb.queries import QueryResult
from srp_kb.kb.remote import RemoteBackend


class Txn:
    """Buffered writes of one transaction (see the module docstring)."""

    def __init__(self) -> None:
        self.deletes: list[str] = []
        self.lines: list[str] = []
        self.after: list[str] = []
        self._ops: set[str] = set()

    def add(self, lines: list[str], deletes: Sequence[str] = (), after: Sequence[str] = ()) -> None:
        """Buffer ``deletes`` (run first), ``lines`` (inserted) and ``after`` (run last); an
        operation already buffered (the memory-index marker, a rebuild) is not repeated."""
        for ops, target in ((deletes, self.deletes), (after, self.after)):
            for op in ops:
                if op not in self._ops:
                    self._ops.add(op)
                    target.append(op)
        self.lines.extend(lines)


def _rel_name(iri: str) -> str:
    return iri[len(T.SRP_IRI):] if iri.startswith(T.SRP_IRI) else iri


class KnowledgeBase:
    """Objects, relation observations and tasks in RDF (layout: :mod:`srp_kb.kb.records`)."""

    def __init__(self, backend: EmbeddedBackend | RemoteBackend) -> None:
        self.backend = backend
        self._txn: Txn | None = None
        #: an observation was written through this handle (the memory-index marker op was sent)
        self._marked = False

    @classmethod
    def embedded(cls, path: str | Path) -> KnowledgeBase:
        """The Oxigraph store in folder ``path`` (created when missing)."""
        return cls(EmbeddedBackend(path))

    @classmethod
    def remote(cls, query_url: str, update_url: str | None = None) -> KnowledgeBase:
        """A SPARQL 1.1 server; ``update_url`` defaults to ``.../update`` beside ``query_url``."""
        return cls(RemoteBackend(query_url, update_url))

    @property
    def kind(self) -> str:
        return self.backend.kind

    @property
    def location(self) -> str:
        return self.backend.location

    def close(self) -> None:
        self.backend.close()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- transactions -----------------------------------------------------------------
    @contextmanager
    def transaction(self) -> Iterator[Txn]:
        """All-or-nothing writes: applied when the block ends, dropped if it raises.

        Nested blocks join the outer transaction.
        """
        if self._txn is not None:
            yield self._txn
            return
        txn = Txn()
        self._txn = txn
        try:
            yield txn
        finally:
            self._txn = None
        self.backend.write(txn.deletes, txn.lines, txn.after)

    def _submit(self, txn: Txn | None, lines: list[str], deletes: Sequence[str] = (),
                after: Sequence[str] = ()) -> None:
        target = txn or self._txn
        if target is not None:
            target.add(lines, deletes, after)
        else:
            self.backend.write(list(deletes), lines, list(after))

    # -- objects ----------------------------------------------------------------------
    def put_objects(self, objects: list[R.ObjectRecord], *, txn: Txn | None = None) -> None:
        """Store object instances, replacing any earlier description of the same ids."""
        deletes: list[str] = []
        lines: list[str] = []
        for rec in objects:
            Q.check_id(rec.id, "object id")
            deletes += Q.delete_object(T.object_iri(rec.id))
            try:
                lines += R.object_lines(rec)
            except ValueError as exc:
                raise InputError(f"object '{rec.id}': {exc}") from exc
        self._submit(txn, lines, deletes)

    def objects(self) -> list[R.ObjectRecord]:
        """Every world object instance, sorted by id."""
        return self._read_objects(T.object_iri(""))

    def _read_objects(self, prefix: str) -> list[R.ObjectRecord]:
        query = Q.OBJECTS_QUERY.format(prefix=prefix)
        found: dict[str, R.ObjectRecord] = {}
        for r in self.backend.select(query):
            iri = str(r["x"])
            if iri in found:
                continue
            found[iri] = R.ObjectRecord(
                id=str(r["id"]), cls=_rel_name(str(r["type"])),
                pose=R.parse_vec(str(r["pose"])), size=R.parse_vec(str(r["size"])),  # type: ignore[arg-type]
                room=T.from_iri(str(r["room"]), T.room_iri("")) if "room" in r else None,
                source=str(r.get("source", "oracle")),
                likelihood=float(r["lik"]) if "lik" in r else None,
            )
        for r in self.backend.select(Q.BELIEFS_QUERY.format(prefix=prefix)):
            rec = found.get(str(r["x"]))
            if rec is not None:
                rec.class_belief[_rel_name(str(r["cls"]))] = float(r["p"])
        return sorted(found.values(), key=lambda o: o.id)

    # -- observations and memories ----------------------------------------------------
    def add_observations(self, obs: list[R.RelationObservation], *, txn: Txn | None = None) -> int:
        """Record relation observations and their memory-index entries (one write); returns how many."""
        lines = R.observation_lines(obs)
        if not lines:
            return 0
        first = () if self._marked else (M.MARK_IF_EMPTY,)
        self._submit(txn, lines, first)
        self._marked = True
        return len(obs)

    def relation_counts(self, subj: str, obj: str) -> dict[str, int]:
        """LT memory: observations of (subj, obj) per GOP relation (observed ones only)."""
        return dict(self.pair_memory([(subj, obj)])[(str(subj), str(obj))].counts)

    def last_seen(self, subj: str, obj: str) -> dict[str, datetime]:
        """ST memory: the latest observation time (aware UTC) of (subj, obj) per relation."""
        return dict(self.pair_memory([(subj, obj)])[(str(subj), str(obj))].last_seen)

    def pair_memory(self, pairs: Sequence[tuple[str, str]]) -> dict[tuple[str, str], R.PairMemory]:
        """LT and ST of many ordered pairs in one query (one round trip); every pair asked is in the result.

        Read from the memory index (:mod:`srp_kb.kb.memory`) in the query form of the
        back end's engine (``backend.dialect``). A KB whose index is not complete (no
        marker, yet observations: an older store) is answered from the raw observations,
        and its index is rebuilt first when the KB is writable.
        """
        pairs = list(dict.fromkeys((str(s), str(o)) for s, o in pairs))
        if not pairs:
            return {}
        dialect = self.backend.dialect
        rows = self.backend.select_raw(M.index_query(pairs, dialect))
        if M.complete(rows) or not self.backend.ask(M.HAS_OBSERVATIONS):  # no observations: nothing to index
            return M.memories(pairs, rows, dialect)
        if self._rebuild_if_writable():  # an older KB: its index covers only part of the observations
            return M.memories(pairs, self.backend.select_raw(M.index_query(pairs, dialect)), dialect)
        return self.pair_memory_from_observations(pairs)

    def pair_memory_from_observations(self, pairs: Sequence[tuple[str, str]]) -> dict[tuple[str, str], R.PairMemory]:
        """The same answer as :meth:`pair_memory`, aggregated over the raw observations (tests, checks)."""
        pairs = list(dict.fromkeys((str(s), str(o)) for s, o in pairs))
        if not pairs:
            return {}
        return _memories(pairs, self.backend.select_raw(Q.pair_memory_query(pairs, lateral=self.kind == "embedded")))

    def rebuild_memory_index(self) -> None:
        """Rebuild the memory index from the observations, in one transaction."""
        self.backend.write(M.rebuild_ops(), [])
        self._marked = True

    def _rebuild_if_writable(self) -> bool:
        if getattr(self.backend, "read_only", False):
            return False
        try:
            self.rebuild_memory_index()
        except KBError:  # e.g. a server that lets these credentials read only: answer from the observations
            return False
        return True

    # -- tasks ------------------------------------------------------------------------
    def save_task(self, task: R.TaskRecord, *, txn: Txn | None = None) -> None:
        """Store a task, replacing an earlier task of the same name."""
        Q.check_id(task.name, "task name")
        try:
            lines = R.task_lines(task)
        except ValueError as exc:
            raise InputError(f"task '{task.name}': {exc}") from exc
        self._submit(txn, lines, Q.delete_task(task.name))

    def tasks(self) -> list[str]:
        """The names of the stored tasks, sorted."""
        return [str(r[0]) for r in self.backend.select_raw(Q.TASKS_QUERY) if r[0] is not None]

    def task(self, name: str) -> R.TaskRecord:
        """The task ``name``; :class:`UnknownNameError` (with did-you-mean) when absent."""
        t = T.task_iri(name)
        head = self.backend.select(
            f"SELECT ?scene ?perc ?created WHERE {{ {T.nt(t)} a srp:Task . "
            f"OPTIONAL {{ {T.nt(t)} srp:sceneName ?scene }} OPTIONAL {{ {T.nt(t)} srp:perception ?perc }} "
            f"OPTIONAL {{ {T.nt(t)} dcterms:created ?created }} }}"
        )
        if not head:
            raise UnknownNameError("task", name, self.tasks())
        h = head[0]
        objects = self._read_objects(T.task_iri(name, "object", ""))
        goal_rows = self.backend.select(
            f"SELECT ?i ?rel ?a ?b WHERE {{ {T.nt(t)} srp:goalRelation ?g . ?g rdf:value ?i ; "
            "srp:relation ?rel ; srp:subjectObject ?a ; srp:objectObject ?b }"
        )
        obj_prefix = T.task_iri(name, "object", "")
        goal = []
        for r in sorted(goal_rows, key=lambda r: int(str(r["i"]))):
            rel = str(r["rel"])
            rel = R.GOP_TO_SCENE.get(_rel_name(rel), _rel_name(rel))
            goal.append((rel, T.from_iri(str(r["a"]), obj_prefix), T.from_iri(str(r["b"]), obj_prefix)))
        created = T.parse_time(str(h["created"])) if "created" in h else T.to_utc(datetime.now())
        return R.TaskRecord(
            name=name, goal=goal, objects=objects, created=created,
            perception=str(h.get("perc", "oracle")), scene=str(h.get("scene", "")),
        )

    # -- the commands' side -----------------------------------------------------------
    def query(self, sparql: str) -> QueryResult:
        """A read-only query (SELECT/ASK/CONSTRUCT/DESCRIBE); an update raises KBError."""
        Q.check_read_only(sparql)
        try:
            return self.backend.query(sparql)
        except SyntaxError as exc:
            raise Q.syntax_error(exc) from exc
        except (OSError, RuntimeError, ValueError) as exc:  # evaluation errors (I/O, SERVICE, ...)
            raise KBError(f"the query failed on {self.location}: {exc}") from exc

    def counts(self) -> dict[str, int]:
        """Numbers of object instances (all; world and task-goal ones), observations, tasks, visits, triples."""
        rows = self.backend.select_raw(Q.COUNTS_QUERY)
        names = ("objects", "world_objects", "task_objects", "observations", "tasks", "visits")
        out = {k: int(v or 0) for k, v in zip(names, rows[0] if rows else [], strict=False)}
        for k in names:
            out.setdefault(k, 0)
        out["triples"] = self.backend.count_triples()
        return out

    def show(self, id: str | None = None) -> dict:
        """Counts (no id), or the description of one object, task, visit or IRI."""
        if id is None:
            return {"kb": self.location, "backend": self.kind, **self.counts()}
        candidates = [T.object_iri(id), T.task_iri(id), T.visit_iri(id)]
        if id.startswith(("http://", "https://")):
            candidates.insert(0, id)
        elif id.startswith("kb:"):
            candidates.insert(0, T.KB_IRI + id[3:])
        for iri in candidates:
            rows = self.backend.select(f"SELECT ?p ?o WHERE {{ {T.nt(iri)} ?p ?o }} ORDER BY ?p ?o")
            if rows:
                props: dict[str, list[str]] = {}
                for r in rows:
                    props.setdefault(T.curie(str(r["p"])), []).append(T.curie(Q.term_text(r["o"])))
                return {"id": id, "iri": iri, "properties": props}
        names = [o.id for o in self.objects()] + self.tasks()
        raise UnknownNameError("object or task", id, names)

    def export(self, path: str | Path) -> int:
        """Write the whole KB as Turtle; returns the number of triples."""
        path = Path(path)
        try:
            self.backend.export_turtle(path)
        except OSError as exc:
            raise InputError(f"cannot write {path}: {exc.strerror or exc}") from exc
        return self.backend.count_triples()

    def import_(self, path: str | Path) -> int:
        """Add the triples of an RDF file (Turtle by default) in one transaction.

        The file is parsed completely before anything is written: a bad file raises
        :class:`InputError` with the parser's message and leaves the KB unchanged. Blank
        nodes are skolemised from their content (:mod:`srp_kb.kb.skolem`), so importing
        the same file again changes nothing. The memory index is rebuilt in the same
        transaction (its entries are canonical: a round trip of an export is unchanged).
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(f"no such file: {path}")
        fmt = ox.RdfFormat.from_extension(path.suffix.lstrip(".")) or ox.RdfFormat.TURTLE
        try:
            triples = list(ox.parse(path=str(path), format=fmt))
        except SyntaxError as exc:
            raise InputError(f"{path}: not valid {fmt.name}: {exc.msg if hasattr(exc, 'msg') else exc}") from exc
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read {path}: {exc}") from exc
        from srp_kb.kb.skolem import skolemize

        triples = skolemize([ox.Triple(q.subject, q.predicate, q.object) for q in triples])
        lines = [f"{_ox_nt(t.subject)} {_ox_nt(t.predicate)} {_ox_nt(t.object)} ." for t in triples]
        self._submit(None, lines, after=M.rebuild_ops())  # the memory index covers what came in
        return len(lines)

    def clear(self) -> None:
        """Remove everything (tests and benchmarks)."""
        self.backend.clear()
        self._marked = False

    def graph(self) -> Graph:
        """The KB as an rdflib Graph: the live store (embedded, oxrdflib) or a copy (server)."""
        return self.backend.graph()


def _memories(pairs: list[tuple[str, str]], rows: list[list[str | None]]) -> dict[tuple[str, str], R.PairMemory]:
    """PairMemory per asked pair from rows (pair IRI, relation, count, latest time)."""
    out = {p: R.PairMemory() for p in pairs}
    by_iri = {T.pair_iri(s, o): (s, o) for s, o in pairs}
    for pair, rel, n, last in rows:
        if rel is None or pair is None or pair not in by_iri:
            continue
        mem = out[by_iri[pair]]
        name = _rel_name(rel)
        mem.counts[name] = int(n or 0)
        if last:
            mem.last_seen[name] = T.parse_time(last)
    return out


def _ox_nt(term: object) -> str:
    return str(term)
