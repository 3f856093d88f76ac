"""The memory index: GOP's long- and short-term memories of many pairs in one index scan.

The memories of GOP (seed 5.4.2, used in eqs. 5.3-5.5) of an ordered pair (s, o) are, per
relation r, the count of observations of r(s, o) (F_LT = count / total) and the latest
observation time (the t of eq. 5.4's Delta t). Aggregating the raw observations costs
three index lookups per observation (pair, relation, time). The index keeps, on the pair
node, one literal per observation::

    kb:pair/<s>/<o> srp:memory "<relation> <xsd:dateTime> <observation IRI>" .

written in the same transaction as the observation (:func:`srp_kb.kb.records.observation_lines`),
so a killed visit leaves neither. One SPO range scan per pair then yields both memories
(count and latest time per relation prefix). The index is append-only: writers
never read-modify-write a shared counter, so it stays exact under concurrent writers on
a server with snapshot isolation only (``oxigraph serve`` loses read-modify-write counter
updates under 8 concurrent writers; docs/benchmarks.md). Its literals are a function of
the observation alone, so :func:`rebuild_ops` reproduces them exactly.

``kb:meta/memory-index srp:memoryIndex "1"`` says the index covers every observation. It
is set by the first write of observations into a KB without any (:data:`MARK_IF_EMPTY`)
and by a rebuild; a KB without observations needs none; one with observations but without it (an older store, a plain ``INSERT DATA`` of observations) is
answered from the raw observations (:func:`srp_kb.kb.queries.pair_memory_query`) and
rebuilt when writable. ``kb import`` rebuilds the index in its own transaction.
"""

from __future__ import annotations

from collections.abc import Sequence

from srp_kb.kb import terms as T
from srp_kb.kb.records import PairMemory

_MARK = T.nt(T.MEMORY_INDEX_IRI)
_MEM = T.nt(T.srp_term("memory"))
_INDEX = T.nt(T.srp_term("memoryIndex"))

#: the index marker as an N-Triples line (a store that starts empty gets it)
MARKER_LINE = f'{_MARK} {_INDEX} "1" .'

#: update operation: set the marker when the KB holds no observation yet (run before the insert)
MARK_IF_EMPTY = (
    f'INSERT {{ {_MARK} {_INDEX} "1" }} WHERE {{ FILTER NOT EXISTS {{ ?x srp:pair ?p }} }}'
)


def index_query(pairs: Sequence[tuple[str, str]]) -> str:
    """The index entries of many pairs in one query: rows (pair IRI, entry literal).

    ``VALUES`` over the pairs joined with ``?pair srp:memory ?v``: one bound range scan
    per pair (Oxigraph and Jena both run it as a nested loop; a ``UNION`` of one branch per
    pair was 5x slower on Oxigraph). Two more branches give a row with no pair when the
    index is complete: the marker, or a KB without observations. Counting and the
    latest time are taken by :func:`memories` (a few rows per pair; the server's string
    functions and ``GROUP BY`` cost more than they save).
    """
    values = " ".join(T.nt(T.pair_iri(s, o)) for s, o in pairs)
    return (
        f"SELECT ?pair ?v WHERE {{ {{ VALUES ?pair {{ {values} }} ?pair {_MEM} ?v }} "
        f"UNION {{ {_MARK} {_INDEX} ?ok }} UNION {{ FILTER NOT EXISTS {{ ?x srp:pair ?p }} }} }}"
    )


def complete(rows: Sequence[Sequence[str | None]]) -> bool:
    """True when the answer of :func:`index_query` says the index covers every observation."""
    return any(r[0] is None for r in rows)


def memories(pairs: Sequence[tuple[str, str]], rows: Sequence[Sequence[str | None]]) -> dict[tuple[str, str], PairMemory]:
    """PairMemory of every asked pair from index rows: count and latest time per relation."""
    out = {p: PairMemory() for p in pairs}
    by_iri = {T.pair_iri(s, o): out[(s, o)] for s, o in pairs}
    for pair, v in rows:
        mem = by_iri.get(pair) if pair is not None else None
        if mem is None or not v:
            continue
        rel, when, _ = v.split(" ", 2)
        rel = rel[len(T.SRP_IRI):] if rel.startswith(T.SRP_IRI) else rel
        mem.counts[rel] = mem.counts.get(rel, 0) + 1
        t = T.parse_time(when)
        if rel not in mem.last_seen or t > mem.last_seen[rel]:
            mem.last_seen[rel] = t
    return out


def rebuild_ops() -> list[str]:
    """Update operations that rebuild the whole index from the observations and set the marker.

    Run in one update request (one transaction): drop every entry, write one per
    observation with a pair, relation and time, exactly as
    :func:`srp_kb.kb.records.memory_text` does; mark the index complete where there are
    observations (an empty KB needs no marker, so an export round trip adds nothing).
    """
    srp = T.SRP_IRI
    return [
        f"DELETE WHERE {{ ?p {_MEM} ?v }}",
        f"INSERT {{ ?pair {_MEM} ?m }} WHERE {{ ?x srp:pair ?pair ; srp:relation ?rel ; sosa:phenomenonTime ?t . "
        f'BIND(CONCAT(IF(STRSTARTS(STR(?rel), "{srp}"), STRAFTER(STR(?rel), "{srp}"), STR(?rel)), " ", '
        f'STR(?t), " ", STR(?x)) AS ?m) }}',
        f'INSERT {{ {_MARK} {_INDEX} "1" }} WHERE {{ FILTER EXISTS {{ ?x srp:pair ?p }} }}',
    ]


HAS_MARKER = f"ASK {{ {_MARK} {_INDEX} ?ok }}"
