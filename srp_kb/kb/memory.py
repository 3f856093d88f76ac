"""The memory index: GOP's long- and short-term memories of many pairs in one index scan.

The memories of GOP (seed 5.4.2, used in eqs. 5.3-5.5) of an ordered pair (s, o) are, per
relation r, the count of observations of r(s, o) (F_LT = count / total) and the latest
observation time (the t of eq. 5.4's Delta t). Aggregating the raw observations costs
three index lookups per observation (pair, relation, time). The index keeps, on the pair
node, two triples per observation::

    kb:pair/<s>/<o> srp:seen<R> kb:obs/<uuid> ; srp:last<R> "<time>"^^xsd:dateTime .

written in the same transaction as the observation (:func:`srp_kb.kb.records.observation_lines`),
so a killed visit leaves neither. One subject range scan per pair then yields both
memories: ``COUNT`` of the ``seen`` objects and ``MAX`` of the ``last`` times, grouped by
predicate. Both run on the store's encoded terms (times are stored inline, observation
IRIs need not be spelt out), so no string is looked up per observation: at 10^6
observations on Oxigraph a literal per entry that had to be read back cost 4x more.

The index is append-only: writers never read-modify-write a shared counter, so it stays
exact under concurrent writers on a server with snapshot isolation only (a
``DELETE/INSERT WHERE`` counter lost most of its updates under 8 concurrent writers on
pyoxigraph 0.5; docs/benchmarks.md). Its triples are a function of the observation alone,
so :func:`rebuild_ops` reproduces them exactly (an export round trip is unchanged).

``kb:meta/memory-index srp:memoryIndex "1"`` says the index covers every observation. It
is set by the first write of observations into a KB without any (:data:`MARK_IF_EMPTY`)
and by a rebuild; a KB without observations needs none; one with observations but without
it (an older store, a plain ``INSERT DATA`` of observations) is answered from the raw
observations (:func:`srp_kb.kb.queries.pair_memory_query`) and rebuilt when writable.
``kb import`` rebuilds the index in its own transaction.
"""

from __future__ import annotations

from collections.abc import Sequence

from srp_kb.kb import terms as T
from srp_kb.kb.records import GOP_RELATIONS, PairMemory

_MARK = T.nt(T.MEMORY_INDEX_IRI)
_INDEX = T.nt(T.srp_term("memoryIndex"))
SEEN = f"{T.SRP_IRI}seen"
LAST = f"{T.SRP_IRI}last"
#: every predicate of the index
PREDICATES = tuple(f"{p}{r}" for p in (SEEN, LAST) for r in GOP_RELATIONS)

#: the index marker as an N-Triples line (a store that starts empty gets it)
MARKER_LINE = f'{_MARK} {_INDEX} "1" .'

#: update operation: set the marker when the KB holds no observation yet (run before the insert)
MARK_IF_EMPTY = (
    f'INSERT {{ {_MARK} {_INDEX} "1" }} WHERE {{ FILTER NOT EXISTS {{ ?x srp:pair ?p }} }}'
)

HAS_MARKER = f"ASK {{ {_MARK} {_INDEX} ?ok }}"


#: ASK: the KB holds at least one observation (an index without a marker is complete when none)
HAS_OBSERVATIONS = f"ASK {{ ?x {T.nt(T.srp_term('pair'))} ?p }}"

def _predicate_code() -> str:
    code = "-1"
    for k, p in reversed(list(enumerate(PREDICATES))):
        code = f"IF(?p = <{p}>, {k}, {code})"
    return code


#: the index predicate as its position in PREDICATES, by term equality (no string looked up)
_PREDICATE_CODE = _predicate_code()

#: the query dialects of :func:`index_query`: Oxigraph (embedded and ``oxigraph serve``),
#: Apache Jena (Fuseki), any other SPARQL 1.1 server
DIALECTS = ("oxigraph", "jena", "sparql")


def index_query(pairs: Sequence[tuple[str, str]], dialect: str = "sparql") -> str:
    """LT and ST of many pairs from the index, one query, shaped for the server's engine.

    Every form reads the pair nodes' own triples (``?pair ?p ?o``: the pair node holds only
    index triples), one bound subject lookup per pair, and adds one branch that answers a
    row without a pair when the index marker is set (:func:`complete`). Forms, measured
    at 10^5 and 10^6 observations (docs/benchmarks.md, issue 16):

    - ``oxigraph``: ``VALUES (?pair ?i)`` joined with the pattern, ``GROUP BY ?i ?k``, the
      count and latest time computed by the engine: rows (pair number ``i``, predicate
      number ``k`` in :data:`PREDICATES`, count, latest). Numbers instead of the pair and
      predicate IRIs, because Oxigraph looks up an IRI's string for every row it returns
      (1.3 lookups per observation here): 19 instead of 33 ms CPU for 100 pairs at 10^6;
    - ``jena``: ``VALUES ?pair`` joined with the pattern, ``GROUP BY ?pair ?p``: rows (pair,
      predicate, count, latest), at most 12 per pair. Fuseki spends most of a request's
      CPU writing the JSON answer (a per-character writer), so the answer's size is what
      to cut: at ~220 index entries per pair (the load bench after a few minutes of
      writers) 11.7 ms server CPU per LT query grouped, 17.5 plain, 15.9 numbered (the
      ``IF`` chain costs Jena more than the IRIs it saves);
    - ``sparql`` (any other server): ``VALUES ?pair`` and the plain pattern: rows (pair,
      predicate, object), aggregated by :func:`memories`.

    (A ``FILTER NOT EXISTS`` observation branch beside the marker, the first form, cost
    Oxigraph 17 ms more for 100 pairs at 10^6: a KB without a marker is now checked with
    :data:`HAS_OBSERVATIONS` in a second request, only then.)
    """
    if dialect not in DIALECTS:
        raise ValueError(f"unknown SPARQL dialect {dialect!r}; expected one of {', '.join(DIALECTS)}")
    values = " ".join(T.nt(T.pair_iri(s, o)) for s, o in dict.fromkeys(pairs))  # a repeated pair would count twice
    marker = f"{{ {_MARK} {_INDEX} ?ok }}"
    if dialect == "oxigraph":
        coded = " ".join(f"({T.nt(T.pair_iri(s, o))} {i})" for i, (s, o) in enumerate(pairs))
        return (
            "SELECT ?i ?k (COUNT(?o) AS ?n) (MAX(?t) AS ?last) WHERE { "
            f"{{ VALUES (?pair ?i) {{ {coded} }} ?pair ?p ?o BIND({_PREDICATE_CODE} AS ?k) "
            f"BIND(IF(isLiteral(?o), ?o, ?none) AS ?t) }} UNION {marker} }} GROUP BY ?i ?k"
        )
    if dialect == "jena":
        return (
            "SELECT ?pair ?p (COUNT(?o) AS ?n) (MAX(?t) AS ?last) WHERE { "
            f"{{ VALUES ?pair {{ {values} }} ?pair ?p ?o BIND(IF(isLiteral(?o), ?o, ?none) AS ?t) }} "
            f"UNION {marker} }} GROUP BY ?pair ?p"
        )
    return f"SELECT ?pair ?p ?o WHERE {{ {{ VALUES ?pair {{ {values} }} ?pair ?p ?o }} UNION {marker} }}"


def complete(rows: Sequence[Sequence[str | None]]) -> bool:
    """True when the answer of :func:`index_query` holds the marker's row (no pair)."""
    return any(r[0] is None for r in rows)


def memories(pairs: Sequence[tuple[str, str]], rows: Sequence[Sequence[str | None]],
             dialect: str = "sparql") -> dict[tuple[str, str], PairMemory]:
    """PairMemory of every asked pair from the rows of :func:`index_query` in ``dialect``.

    Grouped rows carry the pair's and predicate's numbers (``oxigraph``) or IRIs (``jena``),
    the count and the latest time; plain rows (``sparql``) carry one index entry each: a ``seen`` entry counts one observation, a ``last`` entry is one
    observation time (the maximum is taken over parsed times, so any time zone compares).
    """
    out = {p: PairMemory() for p in pairs}
    if dialect == "oxigraph":  # rows (i, k, count, latest): numbers of the pair and the predicate
        mems = [out[p] for p in pairs]
        for i, k, n, last in rows:
            if i is None or k is None or not 0 <= int(k) < len(PREDICATES):
                continue
            mem, pred = mems[int(i)], PREDICATES[int(k)]
            if pred.startswith(SEEN):
                mem.counts[pred[len(SEEN):]] = int(n or 0)
            elif last:
                mem.last_seen[pred[len(LAST):]] = T.parse_time(last)
        return out
    by_iri = {T.pair_iri(s, o): out[(s, o)] for s, o in pairs}
    if dialect == "jena":  # rows (pair, predicate, count, latest)
        for pair, pred, n, last in rows:
            mem = by_iri.get(pair) if pair is not None else None
            if mem is None or pred is None:
                continue
            if pred.startswith(SEEN):
                mem.counts[pred[len(SEEN):]] = int(n or 0)
            elif pred.startswith(LAST) and last:
                mem.last_seen[pred[len(LAST):]] = T.parse_time(last)
        return out
    for pair, pred, obj in rows:
        mem = by_iri.get(pair) if pair is not None else None
        if mem is None or pred is None:
            continue
        if pred.startswith(SEEN):
            rel = pred[len(SEEN):]
            mem.counts[rel] = mem.counts.get(rel, 0) + 1
        elif pred.startswith(LAST) and obj:
            rel, when = pred[len(LAST):], T.parse_time(obj)
            seen = mem.last_seen.get(rel)
            if seen is None or when > seen:
                mem.last_seen[rel] = when
    return out


def rebuild_ops() -> list[str]:
    """Update operations that rebuild the whole index from the observations and set the marker.

    Run in one update request (one transaction): drop every entry, write two per
    observation of a GOP relation with a pair and a time, exactly as
    :func:`srp_kb.kb.records.observation_lines` does; mark the index complete where there
    are observations (an empty KB needs no marker, so an export round trip adds nothing).
    """
    srp = T.SRP_IRI
    rels = ", ".join(T.nt(T.relation_iri(r)) for r in GOP_RELATIONS)
    return [
        *(f"DELETE WHERE {{ ?pair <{p}> ?o }}" for p in PREDICATES),
        "INSERT { ?pair ?seen ?x . ?pair ?last ?t } WHERE { "
        f"?x srp:pair ?pair ; srp:relation ?rel ; sosa:phenomenonTime ?t . FILTER(?rel IN ({rels})) "
        f'BIND(STRAFTER(STR(?rel), "{srp}") AS ?r) BIND(IRI(CONCAT("{SEEN}", ?r)) AS ?seen) '
        f'BIND(IRI(CONCAT("{LAST}", ?r)) AS ?last) }}',
        f'INSERT {{ {_MARK} {_INDEX} "1" }} WHERE {{ FILTER EXISTS {{ ?x srp:pair ?p }} }}',
    ]
