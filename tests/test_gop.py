"""GOP (seed 5.4.2) as one Pyro program: the model, BP on its traced factors, exact marginals."""

from __future__ import annotations

import itertools
from datetime import datetime, timedelta

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
from models.gop_bp import contract_marginals
from models.gop_model import gop_model, trace_factors

NOW = datetime(2026, 11, 1, 12, 0)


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


@st.composite
def gop_inputs(draw, max_objects: int = 4, contradicting: bool = False):
    """Objects of ontology classes; no memories, or the memories that visits to random worlds
    leave (:func:`srp_kb.bench.gop.world_memory`); with ``contradicting``, random relations of
    random pairs instead (they may contradict each other and the LC constraints)."""
    from srp_kb.bench.gop import world_memory
    from srp_kb.scene.catalog import get_catalog

    catalog = get_catalog()
    n = draw(st.integers(3, max_objects))
    objs = [GopObject(f"o{i}", draw(st.sampled_from(catalog.object_classes))) for i in range(n)]
    memory: dict[tuple[str, str], PairMemory] = {}
    if contradicting:
        for a, b in draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=4)):
            if a != b:
                rel = draw(st.sampled_from(RELATIONS))
                memory[(objs[a].id, objs[b].id)] = PairMemory(
                    {rel: draw(st.integers(1, 20))}, {rel: NOW - timedelta(minutes=draw(st.floats(0.0, 600.0)))})
    else:
        visits = draw(st.integers(0, 4))
        memory = world_memory(draw(st.randoms(use_true_random=False)), objs, visits, NOW)
    return objs, catalog.commonsense, memory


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


def test_the_source_mixture_is_the_weighted_sum_of_cs_lt_st() -> None:
    """One pair, no triplet: B(R) = phi / sum phi with phi = eps + w_CS F_CS + w_LT F_LT + w_ST F_ST."""
    cfg = GopConfig()
    cs_tab = {("Coke", r, "Box"): v for r, v in zip(RELATIONS, [0.5, 0.2, 0.0, 0.0, 0.2, 0.1], strict=True)}
    mem = {("coke", "box"): PairMemory({"On": 3, "Proximity": 1}, {"On": NOW - timedelta(minutes=6)})}
    objs = [GopObject("coke", "Coke"), GopObject("box", "Box")]
    g = build_graph(objs, lambda a, r, b: cs_tab.get((a, r, b), 0.0), mem, NOW, cfg)
    cs = torch.tensor([0.5, 0.2, 0.0, 0.0, 0.2, 0.1], dtype=torch.float64)
    lt = torch.tensor([0, 3, 0, 0, 1, 0], dtype=torch.float64) / 4
    stm = torch.zeros(6, dtype=torch.float64)
    stm[R_ON] = torch.exp(torch.tensor(-6.0 / cfg.mu))  # eq. 5.4
    phi = cfg.eps + cfg.w_cs * cs / cs.sum() + cfg.w_lt * lt + cfg.w_st * stm
    want = phi / phi.sum()
    assert torch.allclose(contract_marginals(trace_factors(g.data))["R"][0], want, atol=1e-9)
    assert torch.allclose(loopy_bp(g).double()[0], want, atol=2e-3)  # stops at tol = 1e-3 (damped)
    assert torch.allclose(loopy_bp(g, GopConfig(iterations=200, tol=1e-9)).double()[0], want, atol=1e-5)


def test_pyro_enumeration_equals_contraction_of_the_traced_factors() -> None:
    """TraceEnum_ELBO over the sequential model = variable elimination over the vectorised trace."""
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(["Coke", "Box", "Counter"])]
    mem = {("o0", "o1"): PairMemory({"In": 4}, {"In": NOW - timedelta(minutes=3)})}
    g = build_graph(objs, _random_cs(5), mem, NOW)
    enum = exact_marginals(g)
    contracted = contract_marginals(trace_factors(g.data))["R"]
    assert torch.allclose(enum, contracted, atol=1e-6)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inputs=gop_inputs(contradicting=True), data=st.data())
def test_sequential_and_vectorised_models_have_the_same_density(inputs, data) -> None:
    """Both plate forms of gop_model give the same joint log density at any assignment."""
    from pyro import poutine

    objs, cs, mem = inputs
    g = build_graph(objs, cs, mem, NOW)
    v = g.data.num_pairs
    s = torch.tensor(data.draw(st.lists(st.integers(0, 3), min_size=v, max_size=v)))
    r = torch.tensor(data.draw(st.lists(st.integers(0, 5), min_size=v, max_size=v)))
    vec = poutine.trace(poutine.condition(gop_model, {"S": s, "R": r})).get_trace(g.data, True)
    cond = {f"S_{k}": s[k] for k in range(v)} | {f"R_{k}": r[k] for k in range(v)}
    seq = poutine.trace(poutine.condition(gop_model, cond)).get_trace(g.data, False)
    assert float(vec.log_prob_sum()) == pytest.approx(float(seq.log_prob_sum()), rel=1e-9, abs=1e-9)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(inputs=gop_inputs(max_objects=4))
def test_bp_matches_exact_on_small_random_graphs(inputs) -> None:
    """Loopy BP on the traced factors against exact marginals: max error <= 0.05 (issue 15), for
    ontology F_CS and memories of consistent worlds (contradicting memories: see bench gop)."""
    objs, cs, mem = inputs
    g = build_graph(objs, cs, mem, NOW)
    bp = loopy_bp(g).double()
    ex = contract_marginals(trace_factors(g.data))["R"]
    assert torch.allclose(bp.sum(-1), torch.ones(bp.shape[0], dtype=bp.dtype), atol=1e-5)
    assert float((bp - ex).abs().max()) <= 0.05


@pytest.mark.slow
@settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(inputs=gop_inputs(max_objects=5))
def test_bp_matches_exact_on_five_objects(inputs) -> None:
    objs, cs, mem = inputs
    g = build_graph(objs, cs, mem, NOW)
    ex = contract_marginals(trace_factors(g.data))["R"]
    assert float((loopy_bp(g).double() - ex).abs().max()) <= 0.05


def test_bp_equals_exact_on_trees() -> None:
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(["Coke", "Box", "Counter", "Table", "Sink"])]
    # triplets sharing at most one variable in a chain: a tree-shaped factor graph
    tree = [(0, 1, 2), (0, 2, 3), (0, 3, 4)]
    g = build_graph(objs, _random_cs(3), triplets=tree)
    bp = loopy_bp(g, GopConfig(iterations=300, tol=1e-7)).double()
    ex = contract_marginals(trace_factors(g.data))["R"]
    assert torch.allclose(bp, ex, atol=1e-4)


def test_memories_and_short_term_decay() -> None:
    now = NOW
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
    m = with_lt.matrix()
    assert torch.allclose(m[2, 1], with_lt.of("counter", "box"))
    # the exact path of the public API agrees with BP here
    ex = gop_marginals(objs, cs, lt, now, exact=True)
    assert float((ex.beliefs - with_lt.beliefs).abs().max()) <= 0.05


@settings(max_examples=30, deadline=None)
@given(rnd=st.randoms(use_true_random=False), n=st.integers(3, 6))
def test_one_visit_to_a_world_is_logically_consistent(rnd, n) -> None:
    """The bench's world memories (one visit) satisfy F_LC on every triplet: two codes, one rule."""
    from srp_kb.bench.gop import world_memory

    objs = [GopObject(f"o{i}", "Cup") for i in range(n)]
    mem = world_memory(rnd, objs, 1, NOW)
    rel: dict[tuple[int, int], int] = {}
    for (a, b), m in mem.items():
        (r,) = m.counts
        i, j = int(a[1:]), int(b[1:])
        assert rel.setdefault((i, j), RELATIONS.index(r)) == RELATIONS.index(r)
        assert rel.setdefault((j, i), INVERSE_INDEX[RELATIONS.index(r)]) == INVERSE_INDEX[RELATIONS.index(r)]
    assert len(rel) == n * (n - 1)
    lc = consistency_table()
    for i, j, k in itertools.combinations(range(n), 3):
        assert lc[rel[(i, j)], rel[(j, k)], rel[(i, k)]] == 1


def test_graphs_without_pairs_or_triplets() -> None:
    for n in (0, 1, 2):
        b = gop_marginals([GopObject(f"o{i}", "Cup") for i in range(n)], _cs({}), {}, NOW)
        assert b.beliefs.shape == (n * (n - 1) // 2, 6) and b.matrix().shape == (n, n, 6)
    assert torch.allclose(b.beliefs.sum(-1), torch.ones(1))
