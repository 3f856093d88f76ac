"""Merging DIGEST's estimates across views and stands (srp_kb.tasks.perception_digest._merge):
one object seen from several viewpoints is one estimate with the label of most averaged
belief; objects side by side or stacked stay apart."""

from __future__ import annotations

import math
from dataclasses import replace

from hypothesis import example, given, settings
from hypothesis import strategies as st


def _lying(cls, size, xy, yaw, belief, lik=0.0):
    from models.digest import EstimatedObject

    return EstimatedObject(cls.lower(), cls, (xy[0], xy[1], 0.74, 0.0, 0.0, yaw), size, belief, lik, 0, (0, 0, 1, 1))


@given(st.floats(-0.6, 0.6), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi), st.floats(-0.008, 0.008),
       st.floats(-0.008, 0.008), st.floats(0.001, 0.04), st.integers(2, 3))
@settings(max_examples=40, deadline=None)
@example(0.0, 0.0, math.pi / 2, 0.008, 0.0, 0.01, 3)  # the third spoon view is off the fork's box sideways
def test_a_persistent_look_alike_label_is_outvoted_by_the_other_viewpoints(x, y, yaw, dx, dy, fork_mass, good):
    """One viewpoint labels a spoon a fork (the kinect detector's persistent confusion) and gives
    the spoon hardly any mass; the views from two or three other stands label it a spoon: one estimate, a
    spoon with the spoon model's size, whatever the fork estimate's size and offset."""
    from srp_kb.tasks.perception_digest import _merge

    spoon, fork = (0.075, 0.02, 0.012), (0.18, 0.025, 0.015)
    views = [_lying("Fork", fork, (x + dx, y + dy), yaw, {"Fork": 0.9, "Spoon": fork_mass}, -0.5)]
    views += [_lying("Spoon", spoon, (x - dx * k / 3, y + dy * k / 3), yaw, {"Spoon": 0.85, "Fork": 0.12}, -1.0 - k)
              for k in range(good)]
    merged = _merge(views, 0.06)
    assert len(merged) == 1 and merged[0].cls == "Spoon" and merged[0].size == spoon, merged


@given(st.floats(-0.6, 0.6), st.floats(-math.pi, math.pi), st.floats(0.071, 0.12), st.floats(0.03, 0.06),
       st.sampled_from([("Milk", (0.07, 0.07, 0.2)), ("Coke", (0.066, 0.066, 0.122))]))
@settings(max_examples=40, deadline=None)
def test_two_objects_side_by_side_or_stacked_are_never_merged(x, yaw, gap, fork_gap, case):
    """Two milk boxes standing 7-12 cm apart (centres), a fork and a knife lying side by side
    3-6 cm apart, a cup on a plate: separate objects after the merge, each seen from two views."""
    from srp_kb.tasks.perception_digest import _merge

    cls, size = case
    c, s = math.cos(yaw), math.sin(yaw)
    a = [_lying(cls, size, (x, 0.0), yaw, {cls: 0.8}, -1.0), _lying(cls, size, (x + 0.004, 0.003), yaw, {cls: 0.7}, -2.0)]
    b = [_lying(cls, size, (x + c * gap, s * gap), yaw, {cls: 0.8}, -1.5)]
    assert len(_merge(a + b, 0.06)) == 2
    fork = _lying("Fork", (0.18, 0.025, 0.015), (x, 0.2), yaw, {"Fork": 0.8, "Knife": 0.1}, -1.0)
    knife = _lying("Knife", (0.2, 0.02, 0.012), (x - s * fork_gap, 0.2 + c * fork_gap), yaw,
                   {"Knife": 0.8, "Fork": 0.1}, -1.2)
    assert sorted(m.cls for m in _merge([fork, knife], 0.06)) == ["Fork", "Knife"]
    plate = _lying("Plate", (0.2, 0.09, 0.015), (x, -0.2), yaw, {"Plate": 0.8}, -1.0)
    cup = replace(_lying("Cup", (0.08, 0.08, 0.1), (x, -0.2), 0.0, {"Cup": 0.8, "Plate": 0.05}, -1.1),
                  pose=(x, -0.2, 0.755, 0.0, 0.0, 0.0))
    assert sorted(m.cls for m in _merge([plate, cup], 0.06)) == ["Cup", "Plate"]


@given(st.floats(-0.6, 0.6), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi), st.floats(-0.15, 0.15),
       st.floats(-0.1, 0.1), st.floats(-math.pi, math.pi), st.lists(st.floats(0.02, 0.06), min_size=2, max_size=5),
       st.sampled_from([("Fork", (0.18, 0.025, 0.015)), ("Knife", (0.2, 0.02, 0.012)), ("Spoon", (0.075, 0.02, 0.012))]))
@settings(max_examples=40, deadline=None)
def test_what_lies_on_a_tray_is_not_merged_with_the_tray(x, y, yaw, fx, fy, fyaw, masses, small):
    """gen_12: tray views whose score vectors give the fork lying on the tray 2-6% (the
    detector's background mass) overlap the fork's volume entirely; the fork stays one object
    and the tray's views all stay the tray's, not the fork's (the tray then was named from the
    one view left over, 39 cm off)."""
    from srp_kb.tasks.perception_digest import merge_groups

    cls, size = small
    tray = (0.5, 0.35, 0.023)
    c, s = math.cos(yaw), math.sin(yaw)
    at = (x + c * fx - s * fy, y + s * fx + c * fy)
    views = [_lying(cls, size, at, fyaw, {cls: 0.8}, -0.7), _lying(cls, size, at, fyaw, {cls: 0.7}, -2.4)]
    views += [replace(_lying("Tray", tray, (x + 0.01 * k, y - 0.01 * k), yaw, {"Tray": 0.7, cls: m}, -1.8 - 0.1 * k),
                      pose=(x + 0.01 * k, y - 0.01 * k, 0.738, 0.0, 0.0, yaw)) for k, m in enumerate(masses)]
    merged, groups = merge_groups(views, 0.06)
    assert sorted(m.cls for m in merged) == sorted([cls, "Tray"])
    assert sorted(sorted(v.cls for v in g) for g in groups) == sorted([[cls, cls], ["Tray"] * len(masses)])



@given(st.floats(-0.6, 0.6), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi), st.floats(0.0, 0.07),
       st.floats(-0.15, 0.15), st.floats(-0.004, 0.004), st.booleans())
@settings(max_examples=40, deadline=None)
def test_one_fork_seen_as_a_knife_offset_along_its_length_is_one_object(x, y, axis, along, dyaw, side, first):
    """One view labels the fork a knife (look-alikes) and puts it up to 7 cm further along its
    length, turned up to 0.15 rad (one view's depth of a thin object says little about where
    along it the object lies): one object, not a fork and a knife."""
    from srp_kb.tasks.perception_digest import merge_groups

    c, s = math.cos(axis), math.sin(axis)
    fork = _lying("Fork", (0.18, 0.025, 0.015), (x, y), axis, {"Fork": 0.73, "Knife": 0.07}, -2.0)
    knife = _lying("Knife", (0.2, 0.02, 0.012), (x + c * along - s * side, y + s * along + c * side), axis + dyaw,
                   {"Knife": 0.66, "Fork": 0.29}, -1.3 if first else -2.5)
    merged, _ = merge_groups([fork, knife], 0.06)
    assert len(merged) == 1, merged


def test_gen_20s_fork_seen_as_a_knife_is_one_object():
    """gen_20's estimates: the fork from one view, the same fork labelled a knife from another
    11 cm along it (the knife slot then went to it and the real knife, on the tray, was lost)."""
    from srp_kb.tasks.perception_digest import merge_groups

    fork = replace(_lying("Fork", (0.18, 0.025, 0.015), (0.051, -0.189), -0.964, {"Fork": 0.73, "Knife": 0.07}, -2.06),
                   pose=(0.051, -0.189, 0.738, 0.001, 0.001, -0.964))
    knife = replace(_lying("Knife", (0.2, 0.02, 0.012), (0.128, -0.27), 2.494, {"Fork": 0.29, "Knife": 0.66}, -1.26),
                    pose=(0.128, -0.27, 0.741, 0.0, 0.0, 2.494))
    merged, _ = merge_groups([fork, knife], 0.06)
    assert [m.cls for m in merged] == ["Fork"]
