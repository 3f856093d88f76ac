"""Skolemisation of imported blank nodes: content-derived, label- and order-independent."""

from __future__ import annotations

import pyoxigraph as ox
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.kb.skolem import GENID, skolemize

P = [ox.NamedNode(f"http://example.org/p{i}") for i in range(3)]
IRIS = [ox.NamedNode(f"http://example.org/n{i}") for i in range(3)]
LITS = [ox.Literal(v) for v in ("a", "b", "1")]


@st.composite
def graphs(draw: st.DrawFn) -> list[tuple[int | str, int, int | str]]:
    """Triples over blank nodes 0..n-1 (ints), IRIs and literals (strings name them)."""
    n = draw(st.integers(1, 6))
    node = st.one_of(st.integers(0, n - 1), st.sampled_from(["n0", "n1", "n2"]))
    obj = st.one_of(node, st.sampled_from(["a", "b", "1"]))
    return draw(st.lists(st.tuples(node, st.integers(0, 2), obj), min_size=1, max_size=15, unique=True))


def _build(g: list, labels: list[str]) -> list[ox.Triple]:
    def term(x: int | str) -> object:
        if isinstance(x, int):
            return ox.BlankNode(labels[x])
        return IRIS[int(x[1])] if x.startswith("n") else LITS[["a", "b", "1"].index(x)]
    return [ox.Triple(term(s), P[p], term(o)) for s, p, o in g]  # type: ignore[arg-type]


@settings(max_examples=80, deadline=None)
@given(g=graphs(), data=st.data())
def test_same_graph_same_iris(g: list, data: st.DataObject) -> None:
    a = skolemize(_build(g, [f"b{i}" for i in range(6)]))
    labels = data.draw(st.permutations([f"x{i}" for i in range(6)]))
    order = data.draw(st.permutations(range(len(g))))
    b = skolemize(_build([g[i] for i in order], labels))
    assert {str(t) for t in a} == {str(t) for t in b}
    assert not any(isinstance(x, ox.BlankNode) for t in a for x in (t.subject, t.object))
    assert all(x.value.startswith(GENID) for t in a for x in (t.subject, t.object)
               if isinstance(x, ox.NamedNode) and x not in IRIS)


def test_different_content_different_iris() -> None:
    one = skolemize(_build([(0, 0, "a")], ["b"]))
    two = skolemize(_build([(0, 0, "b")], ["b"]))
    assert one[0].subject != two[0].subject
    chain = skolemize(_build([("n0", 0, 0), (0, 1, 1), (1, 2, "a")], ["u", "v"]))
    assert chain[0].object == chain[1].subject and chain[1].object == chain[2].subject
    assert chain[1].subject != chain[1].object
