"""F_LT as the frequency of each relation among all past observations of a pair (seed 5.4.2): the
Disjoint observations a map does not write are implied by where else the objects were seen."""

from __future__ import annotations

from datetime import datetime, timedelta

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import (
    R_DISJOINT,
    R_ON,
    RELATIONS,
    GopConfig,
    GopObject,
    PairMemory,
    build_graph,
    source_tables,
)

NOW = datetime(2026, 11, 1, 12, 0)


def _cs(a: str, r: str, b: str) -> float:
    return 0.2 if r in ("On", "Proximity", "Disjoint") else 0.05


def _lt(objs: list[GopObject], memory: dict, config: GopConfig | None = None) -> torch.Tensor:
    """F_LT ``[V, 6]`` of every pair (the source mixture's LT row, normalised)."""
    _, source_log = source_tables(objs, _cs, memory, NOW, config or GopConfig())
    return source_log[:, 1].exp() / 6.0


@settings(max_examples=30, deadline=None)
@given(counts=st.lists(st.integers(0, 12), min_size=2, max_size=5), both_ways=st.booleans())
def test_a_mover_seen_on_several_supporters_has_their_frequencies(counts: list[int], both_ways: bool) -> None:
    """A target seen k_s times on supporter s (the map records On, never Disjoint): F_LT(On(t, s)) =
    k_s / sum k, whether the KB stores each observation one way or both ways round."""
    objs = [GopObject("t", "TVRemote")] + [GopObject(f"s{k}", "Counter") for k in range(len(counts))]
    memory = {}
    for k, c in enumerate(counts):
        if c:
            memory[("t", f"s{k}")] = PairMemory({"On": c}, {"On": NOW - timedelta(days=1)})
            if both_ways:
                memory[(f"s{k}", "t")] = PairMemory({"Support": c}, {"Support": NOW - timedelta(days=1)})
    lt = _lt(objs, memory)
    total = sum(counts)
    for var, c in enumerate(counts):  # the pairs (t, s_k) come first in combinations order
        if c == 0:
            # a supporter never seen (no memory of it at all): nothing is implied, F_LT is empty
            assert float(lt[var].sum()) < 1e-6
            continue
        assert abs(float(lt[var, R_ON]) - c / total) < 1e-6
        assert abs(float(lt[var, R_DISJOINT]) - (total - c) / total) < 1e-6
    # two supporters, neither ever seen lying in / on anything: their pair has no sightings to imply from
    assert float(lt[len(counts):].sum()) < 1e-6
    # without the implied observations every remembered supporter had F_LT(On) = 1
    old = _lt(objs, memory, GopConfig(implied_disjoint=False))
    for k, c in enumerate(counts):
        if c:
            assert abs(float(old[k, R_ON]) - 1.0) < 1e-6


@settings(max_examples=20, deadline=None)
@given(rel=st.sampled_from(RELATIONS), c=st.integers(1, 20))
def test_one_remembered_pair_alone_keeps_its_frequencies(rel: str, c: int) -> None:
    """Nothing is implied for a pair whose objects were seen only with each other, nor for pairs with an
    object the memory never saw (the cup below)."""
    objs = [GopObject("coke", "Coke"), GopObject("box", "Box"), GopObject("cup", "Cup")]
    memory = {("coke", "box"): PairMemory({rel: c}, {rel: NOW - timedelta(hours=2)})}
    g_new = build_graph(objs, _cs, memory, NOW, GopConfig())
    g_old = build_graph(objs, _cs, memory, NOW, GopConfig(implied_disjoint=False))
    assert torch.equal(g_new.data.source_logits, g_old.data.source_logits)
    assert torch.equal(g_new.data.source_log, g_old.data.source_log)


@settings(max_examples=15, deadline=None)
@given(on_table=st.integers(1, 12), in_box=st.integers(0, 5))
def test_nothing_is_implied_for_an_open_container(on_table: int, in_box: int) -> None:
    """What lies in a box a map may not see: a target seen on the table and maybe in the box keeps F_LT of
    its pair with the box as recorded (empty when never recorded), while the table's pair gets the box's
    sightings as Disjoint."""
    objs = [GopObject("coke", "Coke"), GopObject("table", "Table"), GopObject("box", "Box", container=True)]
    memory = {("coke", "table"): PairMemory({"On": on_table}, {})}
    if in_box:
        memory[("coke", "box")] = PairMemory({"In": in_box}, {})
    lt = _lt(objs, memory)  # pairs: (coke, table), (coke, box), (table, box)
    total = on_table + in_box
    assert abs(float(lt[0, R_ON]) - on_table / total) < 1e-6
    if in_box:
        assert abs(float(lt[1, RELATIONS.index("In")]) - 1.0) < 1e-6
    else:
        assert float(lt[1].sum()) < 1e-6


@settings(max_examples=20, deadline=None)
@given(counts=st.lists(st.integers(1, 12), min_size=1, max_size=4), extra=st.integers(1, 3))
def test_a_mapped_supporter_with_no_record_is_implied_disjoint(counts: list[int], extra: int) -> None:
    """A landmark the map holds (``GopObject.mapped``) but that no pair of the graph recorded (a
    conference room's counter the target was never seen on): F_LT(Disjoint) = 1 for the target's pair
    with it; unmapped, nothing is implied (F_LT empty); the remembered supporters keep k_s / sum k."""
    base = [GopObject("t", "TVRemote")] + [GopObject(f"s{k}", "Counter") for k in range(len(counts))]
    memory = {("t", f"s{k}"): PairMemory({"On": c}, {"On": NOW - timedelta(days=1)}) for k, c in enumerate(counts)}
    total = sum(counts)
    for mapped in (True, False):
        objs = base + [GopObject(f"far{k}", "Counter", mapped=mapped) for k in range(extra)]
        lt = _lt(objs, memory)
        n = len(objs)
        for k, c in enumerate(counts):  # pairs (t, s_k) first
            assert abs(float(lt[k, R_ON]) - c / total) < 1e-6
        for k in range(extra):
            var = len(counts) + k  # the pair (t, far_k)
            assert n - 1 == len(counts) + extra
            if mapped:
                assert abs(float(lt[var, R_DISJOINT]) - 1.0) < 1e-6
            else:
                assert float(lt[var].sum()) < 1e-6
