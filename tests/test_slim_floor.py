"""The ontology's floor under a remembered prior (``models.slim_floor``, ``SlimFilter.set_floor``): the
target's refreshed prior is the mixture (1 - lambda) p(. | B_GOP) + lambda p(. | B_CS), and the
negative evidence of eq. 5.2 updates it as Bayes updates a mixture prior."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT, R_ON
from models.search_map import MapObstacle, MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_floor import build_floor, mix_log

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS, [MapObstacle((2.0, 2.0), (1.2, 0.8)), MapObstacle((8.0, 2.5), (1.0, 0.6))])
HFOV = math.radians(60)
TABLE, COUNTER = (2.0, 2.0), (8.0, 2.5)


def _rel(on_table: float, on_counter: float) -> torch.Tensor:
    """B(R) of a cup (0), a table (1) and a counter (2): the cup On each with the given belief."""
    rel = torch.zeros(3, 3, 6)
    rel[..., R_DISJOINT] = 1.0
    for j, p in ((1, on_table), (2, on_counter)):
        rel[0, j] = torch.tensor([0.0, p, 0.0, 0.0, 0.0, 1.0 - p])
        rel[j, 0] = torch.tensor([0.0, 0.0, 0.0, p, 0.0, 1.0 - p])
    return rel


def _filter(rel: torch.Tensor, floor: torch.Tensor | None = None, share: float = 0.25, seed: int = 0) -> SlimFilter:
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), 1.5, far_m=0.0),
            SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0, pinned=True),
            SlimObject("counter", "Counter", (1.0, 0.6, 0.9), 4.0, pinned=True)]
    f = SlimFilter(objs, SMAP, rel, torch.ones(3, 2), SlimConfig(memory_floor=share), seed=seed)
    f.set_prior(1, TABLE, 0.01)
    f.set_prior(2, COUNTER, 0.01)
    if floor is not None:
        f.set_floor(floor, share)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))  # no view: the context only
    return f


def _mass(f: SlimFilter, xy: tuple[float, float], r: float = 0.45) -> float:
    g = f.memory_log_posterior(0)
    p = (g - g.max()).exp()
    near = (f._cells_xy - torch.tensor(xy)).norm(dim=-1) < r
    return float(p[near].sum() / p.sum())


logs = st.lists(st.floats(-30.0, 5.0), min_size=2, max_size=12)


@settings(max_examples=30, deadline=None)
@given(a=logs, b=logs, share=st.floats(0.01, 0.99))
def test_mix_log_is_the_normalised_mixture(a: list, b: list, share: float) -> None:
    k = min(len(a), len(b))
    la, lb = torch.tensor(a[:k], dtype=torch.float64), torch.tensor(b[:k], dtype=torch.float64)
    got = mix_log(la, lb, share).exp()
    want = (1 - share) * la.exp() / la.exp().sum() + share * lb.exp() / lb.exp().sum()
    assert torch.allclose(got, want, rtol=1e-9, atol=1e-12)
    assert math.isclose(float(got.sum()), 1.0, rel_tol=1e-9)


def test_share_outside_the_unit_interval_is_refused() -> None:
    with pytest.raises(ValueError):
        build_floor(_rel(0.5, 0.5), torch.ones(3, 2), 50.0, 1.0, 0.2, 0.05, 0.3)


@settings(max_examples=10, deadline=None)
@given(p_t=st.floats(0.25, 0.9), p_c=st.floats(0.25, 0.9), share=st.floats(0.05, 0.6), seed=st.integers(0, 99))
def test_a_floor_equal_to_the_beliefs_changes_nothing(p_t: float, p_c: float, share: float, seed: int) -> None:
    """B_CS = B_GOP (no memories): the mixture of two equal parts is the prior without a floor."""
    rel = _rel(p_t, p_c)
    a, b = _filter(rel, seed=seed), _filter(rel, rel, share, seed=seed)
    ga, gb = a.memory_log_posterior(0), b.memory_log_posterior(0)
    ok = torch.isfinite(ga)
    assert torch.equal(ok, torch.isfinite(gb))
    pa, pb = (ga[ok] - ga[ok].logsumexp(0)).exp(), (gb[ok] - gb[ok].logsumexp(0)).exp()
    assert torch.allclose(pa, pb, atol=1e-6)


@settings(max_examples=10, deadline=None)
@given(p_c=st.floats(0.3, 0.9), share=st.floats(0.1, 0.5), seed=st.integers(0, 99))
@example(p_c=0.36, share=0.25, seed=3)
def test_a_place_the_memory_dropped_keeps_its_floor(p_c: float, share: float, seed: int) -> None:
    """The memory puts the cup on the table only (the counter's edge gone: 1 - B(Disjoint) <= 0.2);
    the ontology also puts it on the counter. Without the floor the counter holds next to nothing;
    with it at least ``share`` times the share the ontology's prior alone gives it."""
    memory, onto = _rel(0.9, 0.1), _rel(0.4, p_c)
    bare, floored, cs = _filter(memory, seed=seed), _filter(memory, onto, share, seed=seed), _filter(onto, seed=seed)
    assert _mass(bare, COUNTER) < 0.01
    assert _mass(floored, COUNTER) >= share * _mass(cs, COUNTER) - 1e-4
    assert _mass(floored, TABLE) > _mass(cs, TABLE)  # the memory still leads


TABLE_VIEWS = [(3.3, 2.0, math.pi), (0.7, 2.0, 0.0), (2.0, 3.3, -math.pi / 2), (2.0, 0.7, math.pi / 2)]


def _normalised(g: torch.Tensor) -> torch.Tensor:
    ok = torch.isfinite(g)
    out = torch.zeros_like(g)
    out[ok] = (g[ok] - g[ok].logsumexp(0)).exp()
    return out


@settings(max_examples=5, deadline=None)
@given(share=st.floats(0.1, 0.5), seed=st.integers(0, 99), looks=st.integers(1, 3))
def test_views_update_the_mixture_as_bayes_does(share: float, seed: int, looks: int) -> None:
    """Empty views of the table, where the memory put the cup: the floored posterior is
    ((1 - lambda) p_GOP + lambda p_CS) x the views' misses, normalised (each part's prior taken from a
    filter without a floor), so the ontology's part gains weight by how much of the memory's mass the
    views refuted, and the counter ends up with more than its prior share."""
    memory, onto = _rel(0.9, 0.1), _rel(0.4, 0.5)
    f, a, b = _filter(memory, onto, share, seed=seed), _filter(memory, seed=seed), _filter(onto, seed=seed)
    pa, pb = _normalised(a.memory_log_posterior(0)), _normalised(b.memory_log_posterior(0))
    before = _mass(f, COUNTER)
    for g in (f, a, b):
        for x, y, yaw in TABLE_VIEWS * looks:
            g.step(SlimObservation((x, y), yaw, HFOV, ()))
    la = a.memory_log_posterior(0)
    ok = torch.isfinite(la)
    # the views' misses per cell: the posterior of the floor-less filter over its prior
    miss = torch.zeros_like(la)
    miss[ok] = la[ok] - torch.log(pa[ok].clamp_min(1e-300))
    want = torch.zeros_like(la)
    want[ok] = ((1 - share) * pa[ok] + share * pb[ok]) * (miss[ok] - miss[ok].max()).exp()
    want = want / want.sum()
    got = _normalised(f.memory_log_posterior(0))
    assert float((got - want).abs().sum()) < 0.02
    after = _mass(f, COUNTER)
    assert after > 2 * before
    f.refresh(0)  # the redrawn particles follow the posterior: some now lie on the counter
    assert float(((f.particles[0] - torch.tensor(COUNTER)).norm(dim=-1) < 0.45).float().mean()) > 0.05


def test_no_floor_without_context() -> None:
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), 1.5), SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0),
            SlimObject("counter", "Counter", (1.0, 0.6, 0.9), 4.0)]
    f = SlimFilter(objs, SMAP, _rel(0.9, 0.1), torch.ones(3, 2), SlimConfig(context=False), seed=0)
    f.set_floor(_rel(0.4, 0.5), 0.25)
    assert f._floor is None
    assert R_ON == 1


class _Memory:
    """A KB stand-in answering ``pair_memory`` with the given LT counts (search ids)."""

    def __init__(self, counts: dict[tuple[str, str], dict[str, int]]) -> None:
        self.counts = counts

    def pair_memory(self, pairs: list[tuple[str, str]]) -> dict:
        from datetime import UTC, datetime

        from srp_kb.kb.records import PairMemory

        when = datetime(2026, 11, 1, tzinfo=UTC)
        return {p: PairMemory(dict(self.counts[p]), {r: when for r in self.counts[p]}) for p in pairs if p in self.counts}


@settings(max_examples=4, deadline=None)
@given(n=st.integers(1, 9), w_lt=st.sampled_from([0.0, 50.0]))
def test_prepare_sets_a_floor_only_when_memories_moved_the_beliefs(n: int, w_lt: float) -> None:
    """The lounge: no KB or an empty memory -> no floor (the unfamiliar search unchanged); a memory read
    with w_lt = w_st = 0 (CS only) -> none; a memory read by GOP -> the floor is GOP with no memories."""
    from datetime import UTC, datetime

    import numpy as np

    from models.gop import GopConfig
    from srp_kb.paths import scenes_dir
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import load_scene, resolve_placements
    from srp_kb.tasks.search_setup import make_filter, prepare

    cat = get_catalog()
    world = resolve_placements(load_scene(scenes_dir() / "building" / "lounge.yaml"), np.random.default_rng(0))
    now = datetime(2026, 12, 1, tzinfo=UTC)
    assert prepare(world, cat, "Coke", "ids", None, now).floor_beliefs is None
    assert prepare(world, cat, "Coke", "ids", _Memory({}), now).floor_beliefs is None
    kb = _Memory({("coke", "table"): {"On": n}})
    gop = GopConfig(w_lt=w_lt, w_st=0.0)
    setup = prepare(world, cat, "Coke", "ids", kb, now, gop)
    if w_lt == 0.0:
        assert setup.floor_beliefs is None
        return
    bare = prepare(world, cat, "Coke", "ids", None, now, gop)
    assert torch.allclose(setup.floor_beliefs.beliefs, bare.beliefs.beliefs)
    assert not torch.allclose(setup.beliefs.beliefs, bare.beliefs.beliefs)
    on, off = SlimConfig(memory_floor=0.25), SlimConfig(memory_floor=0.0)
    assert make_filter(setup, "ids", "known-dynamic", 0, config=on)._floor is not None
    assert getattr(make_filter(setup, "ids", "known-dynamic", 0, config=off), "_floor", None) is None
    assert getattr(make_filter(bare, "ids", "known-dynamic", 0, config=on), "_floor", None) is None
