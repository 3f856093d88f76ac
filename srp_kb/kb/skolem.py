"""Deterministic skolemisation of blank nodes, so that importing a file twice adds nothing.

A blank node read from a file gets an IRI ``https://srp.dev/kb/.well-known/genid/<hash>``
(RDF 1.1 section 3.5) computed from its *content*, not from its label in the file or the
order of the triples: colour refinement (1-dimensional Weisfeiler-Leman) over the graph.
Every blank node starts with one colour; each round its colour becomes the hash of its old
colour, its outgoing ``(predicate, object)`` and incoming ``(subject, predicate)`` edges,
blank neighbours written as their colours. Rounds stop when the number of distinct
colours stops growing. The same file (or any file with the same graph up to blank node
labels) gives the same IRIs, so a second import only adds triples already there.
Blank nodes that no refinement can tell apart (automorphic ones, e.g. two ``[] :p "x"``)
share one IRI, which is the lean graph of the file: the same RDF meaning.
"""

from __future__ import annotations

import hashlib
from collections import defaultdict

import pyoxigraph as ox

from srp_kb.kb.terms import KB_IRI

GENID = f"{KB_IRI}.well-known/genid/"


def _h(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def skolemize(triples: list[ox.Triple]) -> list[ox.Triple]:
    """``triples`` with every blank node replaced by its content-derived IRI (module docstring)."""
    out_edges: dict[str, list[tuple[str, object]]] = defaultdict(list)
    in_edges: dict[str, list[tuple[object, str]]] = defaultdict(list)
    for t in triples:
        s, p, o = t.subject, str(t.predicate), t.object
        if isinstance(s, ox.BlankNode):
            out_edges[s.value].append((p, o))
        if isinstance(o, ox.BlankNode):
            in_edges[o.value].append((s, p))
    nodes = sorted(set(out_edges) | set(in_edges))
    if not nodes:
        return triples
    colour = dict.fromkeys(nodes, "")

    def key(term: object) -> str:
        return "_:" + colour[term.value] if isinstance(term, ox.BlankNode) else str(term)

    distinct = 1
    for rnd in range(len(nodes) + 1):
        colour = {
            b: _h(colour[b] + "|" + "\n".join(sorted(f">{p} {key(o)}" for p, o in out_edges[b]))
                  + "|" + "\n".join(sorted(f"<{key(s)} {p}" for s, p in in_edges[b])))
            for b in nodes
        }
        now = len(set(colour.values()))
        if now == distinct and rnd > 0:
            break
        distinct = now
    iri = {b: ox.NamedNode(GENID + colour[b][:32]) for b in nodes}

    def sk(term: object) -> object:
        return iri[term.value] if isinstance(term, ox.BlankNode) else term

    return [ox.Triple(sk(t.subject), t.predicate, sk(t.object)) for t in triples]  # type: ignore[arg-type]
