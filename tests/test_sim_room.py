"""Room left beside a place for near partners still to come (srp_kb.sim.place_room).

Regression of gen_25 (generated tasks, seed 0): the knife was put near the plate on a
crowded tray where no spot near it was left for the shampoo of the later near(shampoo,
knife) goal; the clearing what-if found nothing to move (the only other object on the tray,
the plate, carries the cup), and five replans swapped the two places around. Candidate
places are now ranked by whether each waiting near partner still fits beside them."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from srp_kb.sim.place_room import outline, room_for

GAP = (0.015, 0.085)


def _rect(cx: float, cy: float, hx: float, hy: float):
    return box(cx - hx, cy - hy, cx + hx, cy + hy)


sizes = st.tuples(st.floats(0.01, 0.10), st.floats(0.01, 0.10))


@settings(max_examples=6, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.2, 0.2)), min_size=1, max_size=6),
       sizes, sizes, st.lists(st.tuples(st.floats(-0.4, 0.4), st.floats(-0.3, 0.3), sizes), max_size=4),
       st.integers(0, 2**31 - 1))
def test_room_found_is_real_and_obstacles_never_add_room(centres, held, waiting, obstacles, seed) -> None:
    """On random surfaces, candidates and obstacles: a candidate with room is one where the
    draw found a free spot (checked again by brute force over a fine grid: some pose of the
    waiting object inside the surface, in the near ring, off the obstacles exists), and one
    more obstacle never adds room (the same draws: the rng reseeded)."""
    inner = _rect(0.0, 0.0, 0.45, 0.32)
    fps = shapely.polygons([np.asarray(_rect(x, y, *held).exterior.coords) for x, y in centres])
    shape = outline(_rect(0.0, 0.0, *waiting))
    obs = [_rect(x, y, *s) for x, y, s in obstacles]
    full = room_for(fps, [shape], inner, obs, GAP, 0.01, np.random.default_rng(seed))
    fewer = room_for(fps, [shape], inner, obs[:-1], GAP, 0.01, np.random.default_rng(seed))
    assert full.shape == (len(centres),) and set(full.tolist()) <= {0, 1}
    assert np.all(full <= fewer)
    for fp, has in zip(fps, full, strict=True):
        if not has:
            continue
        xs, ys = np.meshgrid(np.linspace(-0.45, 0.45, 91), np.linspace(-0.32, 0.32, 65))
        found = False
        for turn in (0.0, np.pi / 2):
            c, s = np.cos(turn), np.sin(turn)
            local = shape @ np.array([[c, s], [-s, c]])
            ring = np.concatenate([local, local[:1]])
            polys = shapely.polygons(np.stack([xs.ravel()[:, None] + ring[None, :, 0],
                                               ys.ravel()[:, None] + ring[None, :, 1]], axis=-1))
            ok = shapely.within(polys, inner) & ~shapely.intersects(polys, fp.buffer(0.01))
            d = shapely.distance(polys, fp)
            ok &= (d >= GAP[0] - 0.011) & (d <= GAP[1] + 0.011)
            for o in obs:
                ok &= ~shapely.intersects(polys, o.buffer(-0.006))
            found |= bool(ok.any())
        assert found


@settings(max_examples=5, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(-0.05, 0.05), sizes, st.integers(0, 2**31 - 1))
def test_a_walled_in_candidate_has_no_room_and_an_open_one_has(x, y, waiting, seed) -> None:
    """A candidate in the middle of an open table has room for a small partner; the same
    candidate with every side walled off by obstacles inside the near ring has none."""
    inner = _rect(0.0, 0.0, 0.6, 0.4)
    fp = _rect(x, y, 0.04, 0.03)
    fps = shapely.polygons([np.asarray(fp.exterior.coords)])
    shape = outline(_rect(0.0, 0.0, *(min(v, 0.04) for v in waiting)))
    rng = np.random.default_rng(seed)
    assert room_for(fps, [shape], inner, [], GAP, 0.01, rng)[0] == 1
    wall = _rect(x, y, 0.04 + 0.2, 0.03 + 0.2).difference(_rect(x, y, 0.04 + 0.012, 0.03 + 0.012))
    assert room_for(fps, [shape], inner, [wall], GAP, 0.01, rng)[0] == 0


@settings(max_examples=5, deadline=None)
@given(st.floats(0.075, 0.10), st.floats(0.0, 0.03), st.integers(0, 2**31 - 1))
def test_two_partners_that_fit_only_one_at_a_time_are_not_both_counted(a, slack, seed) -> None:
    """gen_25's tray: beside the candidate there is room for one of two waiting squares but
    not both (a strip too low to stack them, too short within the near gap to put them side
    by side): the joint count is never 2, though each alone may fit."""
    height = a + 0.02 + slack
    inner = box(0.0, 0.0, 0.6, height)
    fps = shapely.polygons([np.asarray(box(0.0, 0.0, 0.05, height).exterior.coords)])
    sq = outline(_rect(0.0, 0.0, a / 2, a / 2))
    both = room_for(fps, [sq, sq], inner, [], GAP, 0.01, np.random.default_rng(seed))[0]
    one = room_for(fps, [sq], inner, [], GAP, 0.01, np.random.default_rng(seed))[0]
    assert both <= 1 and one <= 1
