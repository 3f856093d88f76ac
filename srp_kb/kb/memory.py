"""The memory index: GOP's long- and short-term memories of many pairs in one index scan.

The memories of GOP (seed 5.4.2, used in eqs. 5.3-5.5) of an ordered pair (s, o) are, per
relation r, the count of observations of r(s, o) (F_LT = count / total) and the latest
observation time (the t of eq. 5.4's Delta t). Aggregating the raw observations costs
three index lookups per observation (pair, relation, time). The index keeps, on the pair
node, one literal per observation::

    kb:pair/<s>/<o> srp:memory "<relation> <xsd:dateTime> <observation IRI>" .

written in the same transaction as the observation (:func:`srp_kb.kb.records.observation_lines`),
so a killed visit leaves neither. One SPO range scan per pair then yields both memories
(``COUNT`` and ``MAX`` grouped by the relation prefix). The index is append-only: writers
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
    """LT and ST of many pairs from the index: rows (pair IRI, relation, count, latest).

    One ``UNION`` branch per pair with the pair as a constant, so every SPARQL engine
    answers it with one bound range scan per pair (no join order to get wrong); a last
    branch reads the marker, another is true in a KB without observations (a row with
    no pair: the index is complete).
    """
    branches = []
    for s, o in pairs:
        p = T.nt(T.pair_iri(s, o))
        branches.append(f"{{ {p} {_MEM} ?v BIND({p} AS ?pair) }}")
    branches.append(f"{{ {_MARK} {_INDEX} ?ok }}")
    branches.append("{ FILTER NOT EXISTS { ?x srp:pair ?p } }")
    return (
        "SELECT ?pair ?rel (COUNT(?v) AS ?n) (MAX(?t) AS ?last) WHERE { "
        + " UNION ".join(branches)
        + ' BIND(STRBEFORE(?v, " ") AS ?rel) BIND(xsd:dateTime(STRBEFORE(STRAFTER(?v, " "), " ")) AS ?t) }'
        " GROUP BY ?pair ?rel"
    )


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
