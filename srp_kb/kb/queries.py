"""The SPARQL the knowledge base runs, query results, and the read-only guard.

The memories of GOP (seed 5.4.2) are two aggregates over the relation observations of
one ordered pair. They are read from the memory index (:mod:`srp_kb.kb.memory`); the
aggregate over the raw observations below is the reference and the fallback for a KB
whose index is incomplete. Each observation carries ``srp:pair kb:pair/<s>/<o>`` besides
``srp:subjectObject``/``srp:objectObject``, so both aggregates start from one index lookup
that returns only that pair's observations:

- LT (long-term): ``COUNT`` of observations grouped by ``srp:relation``;
- ST (short-term): ``MAX(sosa:phenomenonTime)`` grouped by ``srp:relation``, the time
  from which eq. 5.4's Delta t is taken.

:func:`pair_memory_query` answers both for many pairs at once: ``VALUES`` over the pairs
and ``GROUP BY ?pair ?rel``, one round trip (embedded: with ``LATERAL``, see there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal as TypingLiteral

from rdflib import BNode, Literal, URIRef

from srp_kb.errors import KBError
from srp_kb.kb import terms as T

Term = URIRef | Literal | BNode


def term_text(term: Term) -> str:
    """A term as JSON text: an IRI, a literal's lexical form, ``_:id`` for a blank node."""
    if isinstance(term, BNode):
        return f"_:{term}"
    return str(term)


@dataclass
class QueryResult:
    """The answer of :meth:`KnowledgeBase.query` (CONTRACT section 3 JSON via :meth:`to_json`)."""

    kind: TypingLiteral["select", "ask", "construct"]
    vars: list[str] = field(default_factory=list)
    rows: list[dict[str, Term]] = field(default_factory=list)
    boolean: bool | None = None
    triples: list[tuple[Term, Term, Term]] = field(default_factory=list)

    def to_json(self) -> dict:
        if self.kind == "select":
            return {"vars": self.vars, "rows": [{k: term_text(v) for k, v in r.items()} for r in self.rows]}
        if self.kind == "ask":
            return {"boolean": bool(self.boolean)}
        return {"triples": [[term_text(s), term_text(p), term_text(o)] for s, p, o in self.triples]}


# -- the read-only guard -----------------------------------------------------------------

def check_read_only(sparql: str) -> None:
    """Refuse anything but a query: raise :class:`KBError` for an update or an empty text.

    Detection is by parsing: if rdflib's SPARQL *update* grammar accepts the text (with at
    least one operation) it is an update (INSERT, DELETE, LOAD, CLEAR, DROP, CREATE, ADD,
    MOVE, COPY, WITH ...). Whatever is left is handed to the query parser of the back end,
    which reports syntax errors; no back end is ever given the text as an update.
    """
    if not sparql.strip():
        raise KBError("empty SPARQL query; give a SELECT, ASK, CONSTRUCT or DESCRIBE query")
    from rdflib.plugins.sparql.parser import parseUpdate

    try:
        parsed = parseUpdate(sparql)
    except Exception:  # noqa: BLE001 - not an update: the query parser decides
        return
    ops = list(parsed["request"]) if "request" in parsed else []
    if ops:
        names = sorted({str(getattr(op, "name", "update")) for op in ops})
        raise KBError(
            f"refused: this is a SPARQL update ({', '.join(names)}); `srp kb query` is read-only "
            "(use SELECT, ASK, CONSTRUCT or DESCRIBE)"
        )
    raise KBError("no query form found; give a SELECT, ASK, CONSTRUCT or DESCRIBE query")


def syntax_error(exc: BaseException) -> KBError:
    msg = getattr(exc, "msg", None) or str(exc)
    return KBError(f"SPARQL syntax error: {msg}")


# -- memories ----------------------------------------------------------------------------

_PAIR_PATTERN = "?x srp:pair {p} ; srp:relation ?rel ; sosa:phenomenonTime ?t ."


def _pair(subj: str, obj: str) -> str:
    return T.nt(T.pair_iri(subj, obj))


def pair_memory_query(pairs: Sequence[tuple[str, str]], *, lateral: bool = False) -> str:
    """LT and ST of many pairs in one query: rows (pair IRI, relation, count, latest).

    ``VALUES ?pair {...}`` over the pairs, the observation pattern, ``GROUP BY ?pair ?rel``:
    plain SPARQL 1.1, one round trip. ``lateral=True`` wraps the pattern in ``LATERAL``
    (SPARQL 1.2, Oxigraph): the engine then runs one bound index lookup per pair instead
    of joining after a scan, 2.5x faster at 10^6 observations (docs/benchmarks.md).
    """
    values = " ".join(_pair(s, o) for s, o in pairs)
    pattern = _PAIR_PATTERN.format(p="?pair")
    body = f"LATERAL {{ {pattern} }}" if lateral else pattern
    return (
        f"SELECT ?pair ?rel (COUNT(?x) AS ?n) (MAX(?t) AS ?last) "
        f"WHERE {{ VALUES ?pair {{ {values} }} {body} }} GROUP BY ?pair ?rel"
    )


# -- objects, tasks, counts --------------------------------------------------------------

OBJECTS_QUERY = """
SELECT ?x ?id ?type ?pose ?size ?room ?source ?lik WHERE {{
  ?x a srp:ObjectInstance ; srp:objectId ?id ; a ?type ; srp:pose ?pose ; srp:size ?size .
  FILTER(?type != srp:ObjectInstance)
  FILTER(STRSTARTS(STR(?x), "{prefix}"))
  OPTIONAL {{ ?x srp:inRoom ?room }}
  OPTIONAL {{ ?x srp:source ?source }}
  OPTIONAL {{ ?x srp:likelihood ?lik }}
}} ORDER BY ?id
"""

BELIEFS_QUERY = """
SELECT ?x ?cls ?p WHERE {{
  ?x a srp:ObjectInstance ; srp:classBelief ?b . ?b srp:class ?cls ; srp:p ?p .
  FILTER(STRSTARTS(STR(?x), "{prefix}"))
}}
"""


def delete_object(iri: str) -> list[str]:
    """Update operations removing an object instance and its belief nodes."""
    s = T.nt(iri)
    return [
        f"DELETE WHERE {{ {s} srp:classBelief ?b . ?b ?bp ?bo }}",
        f"DELETE WHERE {{ {s} ?p ?o }}",
    ]


def delete_task(name: str) -> list[str]:
    """Update operations removing a task, its goal nodes and its goal-scene objects."""
    t = T.nt(T.task_iri(name))
    return [
        f"DELETE WHERE {{ {t} dcterms:hasPart ?x . ?x srp:classBelief ?b . ?b ?bp ?bo }}",
        f"DELETE WHERE {{ {t} dcterms:hasPart ?x . ?x ?xp ?xo }}",
        f"DELETE WHERE {{ {t} srp:goalRelation ?g . ?g ?gp ?go }}",
        f"DELETE WHERE {{ {t} ?p ?o }}",
    ]


TASKS_QUERY = "SELECT ?name WHERE { ?t a srp:Task ; skos:prefLabel ?name } ORDER BY ?name"

#: every srp:ObjectInstance (world objects under kb:object/, task-goal objects under
#: kb:task/<name>/object/, and any imported elsewhere), observations, tasks, visits
COUNTS_QUERY = """
SELECT
  (SUM(IF(?k = 1 || ?k = 5 || ?k = 6, 1, 0)) AS ?objects) (SUM(IF(?k = 1, 1, 0)) AS ?world_objects)
  (SUM(IF(?k = 5, 1, 0)) AS ?task_objects) (SUM(IF(?k = 2, 1, 0)) AS ?observations)
  (SUM(IF(?k = 3, 1, 0)) AS ?tasks) (SUM(IF(?k = 4, 1, 0)) AS ?visits)
WHERE {
  { ?x a srp:ObjectInstance .
    BIND(IF(STRSTARTS(STR(?x), "https://srp.dev/kb/object/"), 1,
         IF(STRSTARTS(STR(?x), "https://srp.dev/kb/task/"), 5, 6)) AS ?k) }
  UNION { ?x a srp:RelationObservation . BIND(2 AS ?k) }
  UNION { ?x a srp:Task . BIND(3 AS ?k) }
  UNION { ?x a srp:Visit . BIND(4 AS ?k) }
}
"""


def check_id(value: str, what: str) -> str:
    if not value:
        raise KBError(f"empty {what}")
    return value
