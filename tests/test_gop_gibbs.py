"""GOP's production inference on small graphs: blocked Gibbs over the traced factors (issue 15)."""

from __future__ import annotations

import itertools

import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.gop import (
    GopConfig,
    GopObject,
    build_graph,
    gop_marginals,
    loopy_bp,
    production_marginals,
)
from models.gop_bp import contract_marginals
from models.gop_gibbs import GibbsConfig, colour_classes, gibbs_marginals, unary_log
from models.gop_model import trace_factors
from tests.test_gop_inference import NOW, graphs

FAST = GibbsConfig(chains=128, sweeps=60, burn=12)


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(g=st.integers(3, 4).flatmap(graphs))
def test_gibbs_matches_exact_on_generated_graphs(g) -> None:
    """Random F_CS tables and random (maybe contradicting) memories: the family where loopy BP
    is off by up to 0.27; the sampler stays within 0.05 of the exact marginals (the target)."""
    traced = trace_factors(g.data)
    ex = contract_marginals(traced)["R"]
    gb = gibbs_marginals(traced, GibbsConfig())  # the production setting: what srp where / find run
    assert gb.shape == ex.shape
    assert torch.allclose(gb.sum(-1), torch.ones(gb.shape[0], dtype=gb.dtype), atol=1e-6)
    assert float((gb - ex).abs().max()) <= 0.05


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 8), data=st.data())
def test_colour_classes_partition_the_variables_and_share_no_triplet(n, data) -> None:
    every = list(itertools.combinations(range(n), 3))
    chosen = data.draw(st.lists(st.sampled_from(every), unique=True, max_size=len(every)))
    pairs = {p: k for k, p in enumerate(itertools.combinations(range(n), 2))}
    scope = torch.tensor([[pairs[(i, j)], pairs[(j, k)], pairs[(i, k)]] for i, j, k in chosen],
                         dtype=torch.long).reshape(-1, 3)
    classes = colour_classes(scope, len(pairs))
    flat = torch.cat(classes).sort().values if classes else torch.zeros(0, dtype=torch.long)
    assert torch.equal(flat, torch.arange(len(pairs)))  # every variable exactly once
    colour = torch.empty(len(pairs), dtype=torch.long)
    for c, members in enumerate(classes):
        colour[members] = c
    for row in scope.tolist():
        assert len({int(colour[v]) for v in row}) == 3


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(3), seed=st.integers(0, 2**31 - 1))
def test_the_seed_fixes_the_result(g, seed) -> None:
    traced = trace_factors(g.data)
    cfg = GibbsConfig(chains=32, sweeps=20, burn=5, seed=seed)
    assert torch.equal(gibbs_marginals(traced, cfg), gibbs_marginals(traced, cfg))


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(g=graphs(2))
def test_without_triplets_the_marginals_are_the_source_mixture(g) -> None:
    """Two objects: no LC factor, so the marginal of the pair is its normalised source mixture phi."""
    traced = trace_factors(g.data)
    ex = contract_marginals(traced)["R"]
    assert torch.allclose(gibbs_marginals(traced, FAST), ex, atol=1e-9)
    assert torch.allclose(torch.softmax(unary_log(traced), -1), ex, atol=1e-9)


def test_production_path_samples_small_graphs_and_runs_bp_on_large_ones() -> None:
    classes = ["Coke", "Box", "Counter", "Table", "Sink"]
    objs = [GopObject(f"o{i}", c) for i, c in enumerate(classes)]
    cs = lambda a, r, b: 0.3 if r == "On" else 0.1  # noqa: E731
    g = build_graph(objs, cs, {}, NOW)
    cfg = GopConfig(gibbs=FAST, gibbs_objects=12)        # the sampler's setting (the default since round 11)
    assert len(objs) <= cfg.gibbs_objects
    traced = trace_factors(g.data)
    sampled = gibbs_marginals(traced, FAST)
    assert torch.equal(production_marginals(g, cfg), sampled)
    assert torch.allclose(gop_marginals(objs, cs, {}, NOW, cfg).beliefs, sampled.float())
    # above the threshold (or with the sampler off): loopy BP, as before
    off = GopConfig(gibbs_objects=0)
    assert torch.equal(production_marginals(g, GopConfig(gibbs_objects=4)), loopy_bp(g, off))
    assert torch.equal(production_marginals(g, off), loopy_bp(g, off))
    ex = contract_marginals(traced)["R"]
    assert float((sampled - ex).abs().max()) <= 0.05


def test_the_bench_names_the_production_row_by_what_production_runs() -> None:
    """``srp bench gop``'s production row says which inference the production config runs on its graphs:
    loopy BP with the sampler off, Gibbs with ``gibbs_objects`` > 0 (the default, 12)."""
    from srp_kb.bench.gop import PRODUCTION, _method_name

    assert _method_name(PRODUCTION, GopConfig(gibbs_objects=0)) == "production (loopy BP)"
    assert _method_name(PRODUCTION, GopConfig(gibbs_objects=12)) == "production (Gibbs up to 12 objects)"
    assert _method_name(PRODUCTION) == _method_name(PRODUCTION, GopConfig())
    assert GopConfig().gibbs_objects == 12
    assert _method_name((1.0, 0)) == "loopy BP"
