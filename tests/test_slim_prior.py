"""The target's prior over relations (models.slim_prior, seed 5.4.1 with eq. 5.3's phi_r): a place's
share of the prior is the B(R_ij = r) of the relation that puts it there, a missing neighbour is
neutral, a place two neighbours share is not counted twice, and the filter's refreshed prior is it."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT
from models.search_map import MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_prior import proximity_sigma, relation_mixture, relation_weights

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (12, 0), (12, 6), (0, 6)))]
WALLS = [((0, 0), (12, 0)), ((12, 0), (12, 6)), ((12, 6), (0, 6)), ((0, 6), (0, 0))]
SMAP = SearchMap.build(ROOMS, WALLS, [])
#: well separated spots for the neighbours' footprints (0.6 x 0.4 m tables)
SPOTS = [(2.0, 1.5), (6.0, 1.5), (10.0, 1.5), (2.0, 4.5), (6.0, 4.5), (10.0, 4.5)]
HALF = (0.3, 0.2)
MARGIN = 0.05


def _cells() -> tuple[torch.Tensor, torch.Tensor]:
    """The room's cell centres ``[K, 2]`` and a uniform room prior on them ``[K]``."""
    h, w = SMAP.shape
    rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    xy = SMAP.cell_centres(rows, cols).reshape(-1, 2)
    ok = ((SMAP.room >= 0) & ~SMAP.walls).reshape(-1)
    return xy[ok], torch.ones(int(ok.sum()))


def _belief(b_on: float, b_prox: float = 0.0) -> torch.Tensor:
    b = torch.zeros(6)
    b[R_ON], b[R_PROX], b[R_DISJOINT] = b_on, b_prox, 1.0 - b_on - b_prox
    return b


def _mixture(spots: list[int], beliefs: list[torch.Tensor], base: torch.Tensor | None = None,
             form: str = "share") -> torch.Tensor:
    pts, flat = _cells()
    e = len(spots)
    reps = torch.tensor([SPOTS[s] for s in spots], dtype=torch.float32).reshape(e, 1, 2)
    half_i = torch.tensor([0.03, 0.03])
    half_j = torch.tensor([HALF] * e, dtype=torch.float32).reshape(e, 2)
    sig = proximity_sigma(half_i, half_j, 0.3)
    bel = torch.stack(beliefs) if beliefs else torch.zeros(0, 6)
    return relation_mixture(pts, flat if base is None else base, half_i, reps, torch.ones(e, 1), half_j, sig, bel, MARGIN,
                            form=form)


def _foot(spot: int) -> torch.Tensor:
    pts, _ = _cells()
    c = torch.tensor(SPOTS[spot])
    return ((pts - c).abs() <= torch.tensor(HALF) + MARGIN).all(1)


beliefs_on = st.lists(st.floats(0.02, 0.95), min_size=1, max_size=5)


@settings(max_examples=10, deadline=None)
@given(b=st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6), n=st.integers(1, 6), seed=st.integers(0, 100))
def test_the_weights_split_the_related_share_by_b(b: list, n: int, seed: int) -> None:
    """p_room = prod_j B(Disjoint); the related share 1 - p_room is split over (j, r) in proportion to
    B(R_ij = r); weights and p_room sum to 1."""
    g = torch.Generator().manual_seed(seed)
    raw = torch.rand(n, 6, generator=g) * torch.tensor(b) + 1e-6
    bel = raw / raw.sum(1, keepdim=True)
    w, p_room = relation_weights(bel)
    assert math.isclose(float(w.sum() + p_room), 1.0, abs_tol=1e-5)
    assert math.isclose(float(p_room), float(torch.prod(bel[:, R_DISJOINT])), rel_tol=1e-4, abs_tol=1e-7)
    want = torch.stack([bel[:, R_IN] + bel[:, R_ON], bel[:, R_CONTAIN] + bel[:, R_SUPPORT], bel[:, R_PROX]], 1)
    assert torch.allclose(w, want * (1 - p_room) / want.sum(), atol=1e-6)


@settings(max_examples=10, deadline=None)
@given(b_on=beliefs_on)
def test_a_place_holds_the_belief_of_its_relation(b_on: list) -> None:
    """Neighbours on separate footprints, each related by On only: the prior mass on neighbour j's
    footprint is (1 - p_room) B(On_j) / sum_k B(On_k) + p_room x the room prior's share there, so
    the ratio of two places is the ratio of their beliefs, whatever the number of neighbours."""
    e = len(b_on)
    p = _mixture(list(range(e)), [_belief(b) for b in b_on])
    assert math.isclose(float(p.sum()), 1.0, abs_tol=1e-5)
    p_room = math.prod(1 - b for b in b_on)
    n_cells = p.shape[0]
    for j, b in enumerate(b_on):
        foot = _foot(j)
        want = (1 - p_room) * b / sum(b_on) + p_room * float(foot.sum()) / n_cells
        assert math.isclose(float(p[foot].sum()), want, rel_tol=1e-4, abs_tol=1e-6)


@settings(max_examples=10, deadline=None)
@given(b_on=st.lists(st.floats(0.02, 0.95), min_size=2, max_size=5), extra=st.floats(0.0, 0.9),
       prox=st.floats(0.0, 0.09), where=st.sampled_from([5, 0]))
def test_a_missing_neighbour_is_neutral(b_on: list, extra: float, prox: float, where: int) -> None:
    """Adding a neighbour (on a spot of its own, or on the spot neighbour 0 has) leaves the shares of
    the other neighbours' places in the related mass unchanged (no threshold cliff), and a
    neighbour with B(Disjoint) = 1 changes nothing at all."""
    e = len(b_on)
    bel = [_belief(b) for b in b_on]
    p_a = math.prod(1 - b for b in b_on)
    p_b = p_a * (1 - extra - prox)
    shares = []
    for p, p_room in ((_mixture(list(range(e)), bel), p_a),
                      (_mixture(list(range(e)) + [where], bel + [_belief(extra, prox)]), p_b)):
        rel = torch.tensor([float(p[_foot(j)].sum()) - p_room * float(_foot(j).sum()) / p.shape[0]
                            for j in range(1, e)])
        shares.append(rel / rel.sum())
    assert torch.allclose(shares[0], shares[1], atol=1e-4)
    without = _mixture(list(range(e)), bel)
    none = _mixture(list(range(e)) + [where], bel + [_belief(0.0)])
    assert torch.allclose(none, without, atol=1e-7)


@settings(max_examples=8, deadline=None)
@given(b_in=st.floats(0.05, 0.9), b_on=st.floats(0.05, 0.9))
def test_a_place_two_neighbours_share_is_not_counted_twice(b_in: float, b_on: float) -> None:
    """A box on a table (the same footprint): its mass is at most B(In box) + B(On table) of the
    related share plus the room's share, however large the two beliefs' density ratios."""
    p = _mixture([0, 0], [_belief(b_in), _belief(b_on)])
    p_room = (1 - b_in) * (1 - b_on)
    foot = _foot(0)
    assert float(p[foot].sum()) <= (1 - p_room) + p_room * float(foot.sum()) / p.shape[0] + 1e-5


@settings(max_examples=6, deadline=None)
@given(b_on=st.floats(0.05, 0.9), scale=st.floats(0.1, 10.0))
def test_a_place_outside_the_prior_gives_its_weight_to_the_room(b_on: float, scale: float) -> None:
    """A neighbour whose footprint has no prior mass (a room prior of 0 there) puts nothing there, and
    the mixture still sums to 1; the room prior's scale does not matter."""
    pts, flat = _cells()
    base = flat * scale
    base[_foot(0)] = 0.0
    p = _mixture([0, 1], [_belief(b_on), _belief(0.3)], base)
    assert float(p[_foot(0)].sum()) == 0.0
    assert math.isclose(float(p.sum()), 1.0, abs_tol=1e-5)


def test_the_filter_s_refreshed_prior_is_the_mixture() -> None:
    """``SlimFilter.memory_log_posterior`` with no view (``SlimConfig(context_mix=True)``, the share form): the
    room prior times nothing, mixed by :func:`relation_mixture` over the located neighbours."""
    objs = [SlimObject("cup", "Cup", (0.06, 0.06, 0.1), 1.5),
            SlimObject("t1", "Table", (0.6, 0.4, 0.75), 4.0, pinned=True),
            SlimObject("t2", "Table", (0.6, 0.4, 0.75), 4.0, pinned=True),
            SlimObject("t3", "Table", (0.6, 0.4, 0.75), 4.0, pinned=True)]
    rel = torch.zeros(4, 4, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1], rel[0, 2], rel[0, 3] = _belief(0.5, 0.1), _belief(0.15, 0.02), _belief(0.0)
    f = SlimFilter(objs, SMAP, rel, torch.ones(4, 1), SlimConfig(context_mix=True, context_form="share"), seed=0)
    for k, s in zip((1, 2, 3), (0, 1, 2), strict=True):
        f.set_prior(k, SPOTS[s], 0.0)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))
    g = f.memory_log_posterior(0)
    ok = torch.isfinite(g)
    p = (g[ok] - g[ok].max()).exp()
    p = p / p.sum()
    pts, flat = _cells()
    assert p.shape[0] == pts.shape[0]
    e0 = torch.tensor([1, 2])
    reps, rep_w = f._ctx_reps
    base = f._cell_logp[0][ok].exp()  # the filter's room prior (uniform, up to the cumsum's rounding)
    assert torch.allclose(base / base.sum(), flat / flat.sum(), rtol=1e-2)
    want = relation_mixture(f._cells_xy[ok], base, f.half[0], reps[e0], rep_w[e0], f.half[e0],
                            proximity_sigma(f.half[0], f.half[e0], f.config.proximity_sigma), rel[0, e0], MARGIN)
    assert torch.allclose(p, want, atol=1e-6)
    # the 0.15 neighbour (under 5.4.1's edge threshold 0.2) keeps its place
    assert float(p[_foot(1)].sum()) > 0.1


def _odds(spots: list[int], beliefs: list[torch.Tensor]) -> torch.Tensor:
    return _mixture(spots, beliefs, form="odds")


@settings(max_examples=10, deadline=None)
@given(b_on=st.lists(st.floats(0.02, 0.95), min_size=1, max_size=5))
def test_the_odds_form_gives_each_place_its_odds(b_on: list) -> None:
    """``form="odds"`` (eq. 5.3's product to first order): on separate footprints each place holds
    odds_j = B(On_j) / B(Disjoint_j) against the room part's 1 (plus the room's own share there)."""
    p = _odds(list(range(len(b_on))), [_belief(b) for b in b_on])
    odds = [b / (1 - b) for b in b_on]
    norm = 1 + sum(odds)
    for j, o in enumerate(odds):
        foot = _foot(j)
        want = (o + float(foot.sum()) / p.shape[0]) / norm
        assert math.isclose(float(p[foot].sum()), want, rel_tol=1e-3, abs_tol=1e-6)


@settings(max_examples=10, deadline=None)
@given(b_on=st.lists(st.floats(0.02, 0.95), min_size=1, max_size=4), extra=st.floats(0.0, 0.9),
       prox=st.floats(0.0, 0.09))
def test_in_the_odds_form_a_neighbour_changes_nothing_away_from_its_places(b_on: list, extra: float, prox: float) -> None:
    """Adding a neighbour (its own spot) leaves the ratio of the prior of any two cells away from its
    places exactly as it was: it only adds mass at its own places (no cliff, no reweighting)."""
    e = len(b_on)
    bel = [_belief(b) for b in b_on]
    a = _odds(list(range(e)), bel)
    b = _odds(list(range(e)) + [5], bel + [_belief(extra, prox)])
    pts, _ = _cells()
    away = (pts - torch.tensor(SPOTS[5])).norm(dim=1) > 3.0
    ratio = b[away] / a[away]
    assert torch.allclose(ratio, ratio.mean().expand_as(ratio), rtol=1e-4)


@settings(max_examples=8, deadline=None)
@given(b_on=st.floats(0.25, 0.9))
def test_with_one_neighbour_the_odds_form_is_eq_5_3_s_product(b_on: float) -> None:
    """One located table: the filter's product path (``context_mix=False``) and the odds form put the
    same mass on the table's footprint, up to the grid's rounding of the footprint's area."""
    objs = [SlimObject("cup", "Cup", (0.06, 0.06, 0.1), 1.5), SlimObject("t", "Table", (0.6, 0.4, 0.75), 4.0, pinned=True)]
    rel = torch.zeros(2, 2, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1], rel[1, 0] = _belief(b_on, 0.05), _belief(0.0)
    out = []
    for cfg in (SlimConfig(context_mix=False), SlimConfig(context_mix=True, context_form="odds")):
        f = SlimFilter(objs, SMAP, rel, torch.ones(2, 1), cfg, seed=0)
        f.set_prior(1, SPOTS[0], 0.0)
        f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))
        g = f.memory_log_posterior(0)
        ok = torch.isfinite(g)
        p = (g[ok] - g[ok].max()).exp()
        out.append(float((p / p.sum())[_foot(0)].sum()))
    # the product's In / On density is B / (4 hx hy) on the analytic footprint, the odds form's place is the
    # footprint's grid cells: their areas differ by the cells the footprint's edges cut (here up to ~10%)
    foot_area = float(_foot(0).sum()) * SMAP.resolution**2
    cut = abs(foot_area / (4 * (HALF[0] + MARGIN) * (HALF[1] + MARGIN)) - 1.0)
    assert math.isclose(out[0], out[1], rel_tol=cut + 0.02)


@settings(max_examples=8, deadline=None)
@given(b_in=st.floats(0.25, 0.9), b_on=st.floats(0.25, 0.9))
def test_in_the_odds_form_overlapping_places_add(b_in: float, b_on: float) -> None:
    """A box on a table (one footprint): the place holds odds_box + odds_table, not their product."""
    p = _odds([0, 0], [_belief(b_in), _belief(b_on)])
    o = b_in / (1 - b_in) + b_on / (1 - b_on)
    foot = _foot(0)
    want = (o + float(foot.sum()) / p.shape[0]) / (1 + o)
    assert math.isclose(float(p[foot].sum()), want, rel_tol=1e-3)
