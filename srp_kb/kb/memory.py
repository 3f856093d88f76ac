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


def index_query(pairs: Sequence[tuple[str, str]]) -> str:
    """LT and ST of many pairs from the index: rows (pair IRI, predicate, count, latest time).

    ``VALUES`` over the pairs joined with ``?pair ?p ?o`` (the pair node holds only index
    triples): one subject range scan per pair, ``GROUP BY ?pair ?p``. Two more branches
    give a row with no pair when the index is complete: the marker, or a KB without
    observations.
    """
    values = " ".join(T.nt(T.pair_iri(s, o)) for s, o in pairs)
    return (
        "SELECT ?pair ?p (COUNT(?o) AS ?n) (MAX(?t) AS ?last) WHERE { "
        f"{{ VALUES ?pair {{ {values} }} ?pair ?p ?o BIND(IF(isLiteral(?o), ?o, ?none) AS ?t) }} "
        f"UNION {{ {_MARK} {_INDEX} ?ok }} UNION {{ FILTER NOT EXISTS {{ ?x srp:pair ?q }} }} "
        "} GROUP BY ?pair ?p"
    )


def complete(rows: Sequence[Sequence[str | None]]) -> bool:
    """True when the answer of :func:`index_query` says the index covers every observation."""
    return any(r[0] is None for r in rows)


def memories(pairs: Sequence[tuple[str, str]], rows: Sequence[Sequence[str | None]]) -> dict[tuple[str, str], PairMemory]:
    """PairMemory of every asked pair from the rows of :func:`index_query`."""
    out = {p: PairMemory() for p in pairs}
    by_iri = {T.pair_iri(s, o): out[(s, o)] for s, o in pairs}
    for pair, pred, n, last in rows:
        mem = by_iri.get(pair) if pair is not None else None
        if mem is None or pred is None:
            continue
        if pred.startswith(SEEN):
            mem.counts[pred[len(SEEN):]] = int(n or 0)
        elif pred.startswith(LAST) and last:
            mem.last_seen[pred[len(LAST):]] = T.parse_time(last)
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
