"""Fractional and conditioned (clamped) BP on the factors traced from the GOP model (issue 15)."""

from __future__ import annotations

import string
from datetime import datetime, timedelta

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.gop import RELATIONS, GopConfig, GopObject, PairMemory, bp_run, build_graph, loopy_bp
from models.gop_bp import contract_marginals, run_bp
from models.gop_clamp import bethe_log_z, clamped_bp
from models.gop_model import TracedFactors, trace_factors

NOW = datetime(2026, 11, 1, 12, 0)
CLASSES = ("Coke", "Box", "Counter", "Table", "Sink", "Cup")


@st.composite
def graphs(draw, n: int, triplets: list[tuple[int, int, int]] | None = None):
    """A GOP graph of ``n`` objects with a random F_CS table and random (maybe contradicting) memories."""
    objs = [GopObject(f"o{i}", draw(st.sampled_from(CLASSES))) for i in range(n)]
    cs_values = draw(st.lists(st.floats(0.0, 1.0), min_size=6 * len(CLASSES) ** 2, max_size=6 * len(CLASSES) ** 2))

    def commonsense(a: str, r: str, b: str) -> float:
        return cs_values[(CLASSES.index(a) * len(CLASSES) + CLASSES.index(b)) * 6 + RELATIONS.index(r)]

    memory = {}
    for a, b in draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=3)):
        if a != b:
            rel = draw(st.sampled_from(RELATIONS))
            memory[(f"o{a}", f"o{b}")] = PairMemory({rel: draw(st.integers(1, 9))},
                                                    {rel: NOW - timedelta(minutes=draw(st.floats(0.0, 120.0)))})
    return build_graph(objs, commonsense, memory, NOW, triplets=triplets)


def exact_log_z(traced: TracedFactors) -> float:
    """log of the sum over every joint value of the product of every traced table (one einsum)."""
    letters = iter(string.ascii_letters)
    sym: dict[tuple[str, int], str] = {}
    terms, ops = [], []
    for name, lp in traced.variables.items():
        for k in range(lp.shape[0]):
            sym[(name, k)] = next(letters)
            terms.append(sym[(name, k)])
            ops.append(lp[k].exp())
    for f in traced.factors:
        for e, row in enumerate(torch.stack([i for _, i in f.scope], -1).tolist()):
            terms.append("".join(sym[(name, k)] for (name, _), k in zip(f.scope, row, strict=True)))
            ops.append(f.table.exp() if f.shared else f.table[e].exp())
    return float(torch.einsum(",".join(terms) + "->", *ops).log())


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(3), rho=st.sampled_from([1.0, 0.85, 0.6]))
def test_bethe_free_energy_is_exact_on_a_tree(g, rho) -> None:
    """One triplet: a tree-shaped factor graph, where BP (any rho: trees keep rho = 1) is exact and
    the Bethe log Z is the log partition function."""
    traced = trace_factors(g.data)
    run = run_bp(traced, 300, 0.5, 1e-10, torch.float64, rho)
    assert run.converged and run.state.rhos == [1.0] * len(run.state.rhos)
    assert float(bethe_log_z(run.state)[0]) == pytest.approx(exact_log_z(traced), abs=1e-6)
    assert torch.allclose(run.marginals["R"], contract_marginals(traced)["R"], atol=1e-6)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(4))
def test_clamping_a_loop_cutset_is_exact(g) -> None:
    """Four objects: conditioned on R_01, R_02, R_03 the triplets through object 0 are unary and
    the one left, (1, 2, 3), is a tree: conditioned loopy BP (rho = 1) is exact, and so are the
    mixture weights (each conditioned Bethe log Z is the conditioned log Z)."""
    traced = trace_factors(g.data)
    cut = torch.tensor([g.index(0, j)[0] for j in (1, 2, 3)])
    ex = contract_marginals(traced)["R"]
    run = clamped_bp(traced, 3, "R", 300, 0.5, 1e-9, torch.float64, 1.0, chosen=cut)
    assert torch.allclose(run.marginals["R"], ex, atol=1e-5)


@settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(4))
def test_fractional_bp_is_a_distribution_and_differs_from_bp_only_on_loops(g) -> None:
    traced = trace_factors(g.data)
    plain = run_bp(traced, 200, 0.5, 1e-7, torch.float64, 1.0)
    frac = run_bp(traced, 200, 0.5, 1e-7, torch.float64, 0.85)
    b = frac.marginals["R"]
    assert torch.allclose(b.sum(-1), torch.ones(b.shape[0], dtype=b.dtype)) and bool((b >= 0).all())
    # LC triplets get rho, the pendant CS / LT / ST factors on S_ij keep 1
    assert sorted(frac.state.rhos) == [0.85, 1.0] and plain.state.rhos == [1.0, 1.0]


def test_bp_run_reports_iterations_and_rejects_a_bad_rho() -> None:
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(["Coke", "Box", "Counter", "Table"])]
    g = build_graph(objs, lambda a, r, b: 0.2 if r == "On" else 0.1, {}, NOW)
    cfg = GopConfig(rho=1.0, clamp=0)  # plain loopy BP: one run
    run = bp_run(g, cfg)
    assert 1 <= run.iterations <= cfg.iterations and run.converged and run.delta < cfg.tol
    assert torch.equal(run.marginals["R"], loopy_bp(g, cfg))
    # the default (fractional, conditioned within its budget): the unconditioned run plus the conditioned union
    default = GopConfig()
    run = bp_run(g, default)
    assert 2 <= run.iterations <= 2 * default.iterations and run.converged
    assert torch.allclose(run.marginals["R"].sum(-1), torch.ones(run.marginals["R"].shape[0], dtype=run.marginals["R"].dtype), atol=1e-5)
    with pytest.raises(ValueError, match="rho"):
        loopy_bp(g, GopConfig(rho=0.0))
    # the conditioned variant through the public config: a distribution per pair
    b = loopy_bp(g, GopConfig(clamp=1))
    assert torch.allclose(b.sum(-1), torch.ones(b.shape[0]), atol=1e-5)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(4), ceiling=st.integers(0, 4), budget=st.integers(1, 20000))
def test_budget_clamp_conditions_on_what_the_budget_buys(g, ceiling, budget) -> None:
    """``clamp_budget``: BP is conditioned on the most pair variables k <= ``clamp`` whose 6^k
    conditioned copies of the graph's F factors stay within the budget, and the public config
    runs exactly that conditioned BP (plain BP when not even one fits)."""
    from models.gop_clamp import budget_clamp

    traced = trace_factors(g.data)
    factors = sum(f.count for f in traced.factors)
    k = budget_clamp(traced, ceiling, budget)
    assert 0 <= k <= ceiling and 6**k * factors <= max(budget, factors)
    assert k == ceiling or 6 ** (k + 1) * factors > budget
    cfg = GopConfig(clamp=ceiling, clamp_budget=budget, rho=0.85)
    fixed = GopConfig(clamp=k, rho=0.85)
    assert torch.allclose(loopy_bp(g, cfg), loopy_bp(g, fixed))
