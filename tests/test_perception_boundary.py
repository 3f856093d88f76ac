"""A thin object's relation decided by less than its estimate's error is a guess
(srp_kb.tasks.perception_boundary): near gaps by the 0.10 m threshold, centres by a
surface's edge; generated placements, not only the round-7 cases."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import NEAR_GAP, ObjectState
from srp_kb.tasks.perception_boundary import BOUNDARY_MARGIN, borderline, thin_class

TABLE = ObjectState("table", "Table", (0.85, 0.0, 0.0, 0.0, 0.0, math.pi / 2), (1.2, 0.8, 0.74))


def test_thin_classes_are_the_low_long_ones():
    assert thin_class("Knife") and thin_class("Fork") and thin_class("TVRemote")
    assert not thin_class("Cereal") and not thin_class("Milk") and not thin_class("NoSuchClass")


@settings(max_examples=30, deadline=None)
@given(gap=st.floats(0.0, 0.25), yaw=st.floats(-math.pi, math.pi), cls=st.sampled_from(["Knife", "Fork", "TVRemote"]),
       other=st.sampled_from(["Milk", "Coke", "Shampoo", "Cup"]))
def test_a_near_gap_within_the_margin_of_the_threshold_is_a_guess(gap, yaw, cls, other):
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    size = tuple(float(v) for v in cat.get(cls).size)
    osize = tuple(float(v) for v in cat.get(other).size)
    thin = ObjectState("t", cls, (0.8, 0.0, 0.74, 0.0, 0.0, yaw), size)
    # the other object along world y, its footprint `gap` from the thin one's
    half = footprint(thin.pose, thin.size).bounds[3]
    obj = ObjectState("o", other, (0.8, half + gap + osize[1] / 2, 0.74, 0.0, 0.0, 0.0), osize)
    true_gap = footprint(thin.pose, size).distance(footprint(obj.pose, osize))
    got = borderline([thin, obj], [TABLE])
    if abs(true_gap - NEAR_GAP) < BOUNDARY_MARGIN - 1e-3:
        assert got == ["t"]
    elif abs(true_gap - NEAR_GAP) > BOUNDARY_MARGIN + 1e-3:
        assert got == []


@settings(max_examples=30, deadline=None)
@given(off=st.floats(-0.15, 0.15), cls=st.sampled_from(["Knife", "Fork", "Spoon"]), rim=st.floats(0.015, 0.05),
       along=st.floats(-0.1, 0.1))
def test_a_centre_by_a_trays_edge_is_a_guess(off, cls, rim, along):
    """A thin object lying along the tray's long edge, its centre ``off`` from it (inside < 0 <
    outside)."""
    from srp_kb.scene.catalog import get_catalog

    size = tuple(float(v) for v in get_catalog().get(cls).size)
    tray = ObjectState("tray", "Tray", (0.85, 0.0, 0.74, 0.0, 0.0, 0.0), (0.45, 0.35, rim))
    edge = 0.35 / 2
    inside = off < 0
    z = 0.74 + (0.008 if inside else 0.0)
    thin = ObjectState("t", cls, (0.85 + along, edge + off, z, 0.0, 0.0, 0.0), size)
    got = borderline([tray, thin], [TABLE])
    if abs(off) < BOUNDARY_MARGIN - 0.005:
        assert got == ["t"]
    elif abs(off) > BOUNDARY_MARGIN + 0.005 and (inside or abs(off - size[1] / 2 - NEAR_GAP) > BOUNDARY_MARGIN + 0.005):
        assert got == []    # (outside, it is also near the tray, or not, at its footprint gap)


@settings(max_examples=25, deadline=None)
@given(gap=st.floats(0.0, 0.25), yaw=st.floats(-math.pi, math.pi), far=st.floats(0.2, 0.4))
def test_the_boundary_check_reads_the_refined_pose_not_the_merged_one(gap, yaw, far):
    """Round 8's gen_7 / gen_25: the merged views put a knife ``far`` from a milk, the pose
    chosen and refined over every frame ``gap`` from it; the extra stand follows the refined
    pose (the one the graph is decided by)."""
    import pytest

    import srp_kb.tasks.perception_views as pv
    from models.digest import EstimatedObject
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    ksize, msize = (tuple(float(v) for v in cat.get(c).size) for c in ("Knife", "Milk"))

    def est(cls, pose, size):
        return EstimatedObject(cls.lower(), cls, pose, size, {cls: 0.9}, -2.0, 0, (0, 0, 1, 1))

    def at_gap(g):
        knife = ObjectState("knife", "Knife", (0.8, 0.0, 0.74, 0.0, 0.0, yaw), ksize)
        half = footprint(knife.pose, ksize).bounds[3]
        return (0.8, half + g + msize[1] / 2, 0.74, 0.0, 0.0, 0.0)

    milk_pose = at_gap(far)
    merged = [est("Knife", (0.8, 0.0, 0.74, 0.0, 0.0, yaw), ksize), est("Milk", milk_pose, msize)]
    groups = [[m] for m in merged]
    manifest = [("knife", "Knife"), ("milk", "Milk")]
    refined = at_gap(gap)

    def refine(perceived, frames, known, config, refine_cfg):   # the milk stays, the knife "moves" closer
        shift = refined[1] - milk_pose[1]
        return [o if o.cls != "Knife" else ObjectState(o.id, o.cls, (o.pose[0], o.pose[1] - shift, *o.pose[2:]), o.size)
                for o in perceived]

    with pytest.MonkeyPatch.context() as mp:
        assert pv.boundary_guesses(groups, merged, manifest, {}, [TABLE], [], None, None)[0] == []
        mp.setattr(pv, "refine_elongated", refine)
        guesses, (objs, _) = pv.boundary_guesses(groups, merged, manifest, {}, [TABLE], [], None, None)
    by_id = {o.id: o for o in objs}
    true_gap = footprint(by_id["knife"].pose, ksize).distance(footprint(by_id["milk"].pose, msize))
    assert abs(by_id["knife"].pose[1] - (far - gap)) < 1e-9     # the naming returned is the refined one
    if abs(true_gap - NEAR_GAP) < BOUNDARY_MARGIN - 1e-3:
        assert guesses == ["knife"]
    elif abs(true_gap - NEAR_GAP) > BOUNDARY_MARGIN + 1e-3:
        assert guesses == []


def test_a_guess_at_the_merged_pose_is_still_a_guess_when_refined_clear():
    """Round 9's gen_20: borderline as merged, clear when refined (the two poses disagree by more
    than the margin): either may be right, so perception looks once more."""
    import pytest

    import srp_kb.tasks.perception_views as pv
    from models.digest import EstimatedObject
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    ksize, msize = (tuple(float(v) for v in cat.get(c).size) for c in ("Knife", "Milk"))
    knife = (0.8, 0.0, 0.74, 0.0, 0.0, 0.0)
    milk = (0.8, ksize[1] / 2 + NEAR_GAP + msize[1] / 2, 0.74, 0.0, 0.0, 0.0)      # at the near threshold
    merged = [EstimatedObject("k", "Knife", knife, ksize, {"Knife": 0.9}, -2.0, 0, (0, 0, 1, 1)),
              EstimatedObject("m", "Milk", milk, msize, {"Milk": 0.9}, -2.0, 0, (0, 0, 1, 1))]
    manifest = [("knife", "Knife"), ("milk", "Milk")]

    def refine(perceived, frames, known, config, refine_cfg):   # the knife refined 25 cm away
        return [o if o.cls != "Knife" else ObjectState(o.id, o.cls, (0.8, -0.25, *o.pose[2:]), o.size)
                for o in perceived]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pv, "refine_elongated", refine)
        guesses, (objs, _) = pv.boundary_guesses([[m] for m in merged], merged, manifest, {}, [TABLE], [], None, None)
    assert guesses == ["knife"]
    assert next(o for o in objs if o.id == "knife").pose[1] == -0.25      # the result is the refined naming
