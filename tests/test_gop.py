"""GOP (seed 5.4.2): loopy BP against Pyro's exact enumeration, LC consistency, memories."""

from __future__ import annotations

import itertools
from datetime import datetime, timedelta

import pytest
import torch

from models.gop import (
    INVERSE_INDEX,
    R_DISJOINT,
    R_IN,
    R_ON,
    RELATIONS,
    GopConfig,
    GopObject,
    PairMemory,
    build_graph,
    consistency_table,
    exact_marginals,
    gop_marginals,
    loopy_bp,
)


def _cs(table: dict[tuple[str, str, str], float]):
    def commonsense(a: str, r: str, b: str) -> float:
        return table.get((a, r, b), 0.05)

    return commonsense


def _random_cs(seed: int):
    gen = torch.Generator().manual_seed(seed)
    cache: dict[tuple[str, str, str], float] = {}

    def commonsense(a: str, r: str, b: str) -> float:
        key = (a, r, b)
        if key not in cache:
            cache[key] = float(torch.rand(1, generator=gen)) ** 2
        return cache[key]

    return commonsense


def test_lc_table_is_symmetric_and_has_the_seed_examples() -> None:
    lc = consistency_table()
    inv = list(INVERSE_INDEX)
    # relabelling the three objects gives the same consistency: (i, j, k) -> (j, i, k)
    for a, b, c in itertools.product(range(6), repeat=3):
        assert lc[a, b, c] == lc[inv[a], c, b]
    # In(i, j), In(j, k) -> In(i, k) (seed 5.4.2)
    assert lc[R_IN, R_IN, R_IN] == 1 and lc[R_IN, R_IN, R_DISJOINT] == 0
    # In(coke, box), On(box, counter) -> On(coke, counter) (5.6.3.3)
    assert lc[R_IN, R_ON].tolist() == [0, 1, 0, 0, 0, 0]


def test_bp_equals_exact_on_trees() -> None:
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(["Coke", "Box", "Counter", "Table", "Sink"])]
    cs = _random_cs(3)
    # triplets sharing at most one variable in a chain: a tree-shaped factor graph
    tree = [(0, 1, 2), (0, 2, 3), (0, 3, 4)]
    g = build_graph(objs, cs, triplets=tree)
    bp = loopy_bp(g, GopConfig(iterations=200, tol=1e-9))
    ex = exact_marginals(g)
    assert torch.allclose(bp, ex, atol=1e-4)
    assert torch.allclose(bp.sum(-1), torch.ones(bp.shape[0], dtype=bp.dtype))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bp_close_to_exact_on_small_loopy_graphs(seed: int) -> None:
    """All triplets of 4 objects (6 variables, 4 triplets, loopy): max error below 0.15."""
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(["Coke", "Box", "Counter", "Table"])]
    g = build_graph(objs, _random_cs(seed))
    bp = loopy_bp(g)
    ex = exact_marginals(g)
    assert (bp - ex).abs().max() < 0.15
    assert (bp.argmax(-1) == ex.argmax(-1)).float().mean() >= 0.8


def test_memories_and_short_term_decay() -> None:
    now = datetime(2026, 11, 1, 12, 0)
    objs = [GopObject("coke", "Coke"), GopObject("box", "Box"), GopObject("counter", "Counter")]
    cs = _cs({("Coke", "In", "Box"): 0.6, ("Box", "On", "Counter"): 0.2, ("Coke", "On", "Counter"): 0.2})
    base = gop_marginals(objs, cs, {}, now)
    # long-term: the box was seen on the counter 20 times
    lt = {("box", "counter"): PairMemory({"On": 20}, {"On": now - timedelta(days=3)})}
    with_lt = gop_marginals(objs, cs, lt, now)
    assert with_lt.of("box", "counter")[R_ON] > base.of("box", "counter")[R_ON]
    # short-term: seen a minute ago beats seen an hour ago (eq. 5.4, mu = 12 min)
    recent = {("box", "counter"): PairMemory({"On": 1}, {"On": now - timedelta(minutes=1)})}
    old = {("box", "counter"): PairMemory({"On": 1}, {"On": now - timedelta(minutes=60)})}
    b_recent = gop_marginals(objs, cs, recent, now).of("coke", "counter")[R_ON]
    b_old = gop_marginals(objs, cs, old, now).of("coke", "counter")[R_ON]
    # ... and LC carries On(box, counter) over to On(coke, counter) (case B of 5.6.3.3)
    assert b_recent > b_old
    # orientation: B(R_ba) is B(R_ab) read through the inverses
    b = with_lt.of("counter", "box")
    assert b[RELATIONS.index("Support")] == pytest.approx(float(with_lt.of("box", "counter")[R_ON]))
