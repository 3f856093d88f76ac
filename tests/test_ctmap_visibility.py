"""CT-Map's occlusion-aware in-view count (models.ctmap_existence.in_view_weight, seed 4.3.2).

A frame is evidence against an object only where the object would have been visible. Property
tests over generated scenes (rendered by tests/test_ctmap.py's box ray caster): an object behind
a generated occluder (a slab between the camera and it) that is never detected keeps its
existence, frame after frame; the same object in plain view, never detected, loses it; a
detected object's frame counts whole whatever the depth says; the miss term and the count share
one notion of visible (models.ctmap_render.visible_share).
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap import ClassTable, CTMap, CTMapConfig
from models.ctmap_existence import in_view_weight
from models.ctmap_potentials import CameraView, project_boxes
from models.ctmap_render import render_shape, visible_share
from srp_kb.scene.catalog import get_catalog
from tests.test_ctmap import _K, _look_at, _render

SMALL = ["Coke", "Cup", "Pringles", "Mug", "Cereal", "Milk", "Shampoo", "Bowl"]
_CLASSES: list[ClassTable] = []


def _table() -> ClassTable:
    if not _CLASSES:
        _CLASSES.append(dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None))
    return _CLASSES[0]


def _scene(cls: str, dist: float, bearing: float, height: float, yaw: float, t: float, occluded: bool):
    """The object at (0, 0, 0) seen from ``dist`` at ``bearing`` and ``height``; with ``occluded`` a
    slab across the line of sight at ``t`` of the way from the camera, tall and wide enough to hide
    every ray to the object. Returns (view, object pose [6], class index)."""
    ct = _table()
    c = ct.index(cls)
    size = ct.size[c]
    pose = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, yaw])
    eye = [dist * math.cos(bearing), dist * math.sin(bearing), height]
    T = _look_at(eye, [0.0, 0.0, float(size[2]) / 2])
    objs = [(pose, size)]
    if occluded:
        at = [(1 - t) * eye[0], (1 - t) * eye[1]]
        tall = height * (1 - t) + t * float(size[2]) + 0.15  # above the ray to the object's top there
        wide = 2 * float(size[:2].norm()) + 0.3
        objs.append((torch.tensor([at[0], at[1], 0.0, 0.0, 0.0, bearing]), torch.tensor([0.04, wide, tall])))
    K = _K()
    return CameraView(_render(objs, K, T), K, T, 0.0), pose, c


scenes = st.tuples(st.sampled_from(SMALL), st.floats(1.0, 2.0), st.floats(-3.1, 3.1), st.floats(0.8, 1.5),
                   st.floats(-3.1, 3.1), st.floats(0.3, 0.7))


@settings(max_examples=30, deadline=None)
@given(scenes)
def test_a_frame_counts_by_what_the_depth_leaves_visible(sc) -> None:
    cls, dist, bearing, height, yaw, t = sc
    ct = _table()
    cfg = CTMapConfig()
    out = {}
    for occluded in (False, True):
        view, pose, c = _scene(cls, dist, bearing, height, yaw, t, occluded)
        P, C = pose[None], torch.tensor([c])
        boxes, _ = project_boxes(P, ct.size[C], view)
        share = visible_share(*render_shape(P, C, boxes, view, cfg.ray_grid, ct))
        w = in_view_weight(P, C, torch.tensor([True]), torch.tensor([False]), view, ct, cfg.ray_grid,
                           cfg.visible_min, cfg.visible_full)
        det = in_view_weight(P, C, torch.tensor([True]), torch.tensor([True]), view, ct, cfg.ray_grid,
                             cfg.visible_min, cfg.visible_full)
        out_of_view = in_view_weight(P, C, torch.tensor([False]), torch.tensor([False]), view, ct, cfg.ray_grid,
                                     cfg.visible_min, cfg.visible_full)
        out[occluded] = (float(share[0]), float(w[0]))
        assert float(det[0]) == 1.0  # a detection is evidence of visibility, whatever the estimate renders
        assert float(out_of_view[0]) == 0.0
    assert out[False][0] > 0.95 and out[False][1] == pytest.approx(1.0)
    assert out[True][0] < 0.05 and out[True][1] == 0.0


def _undetected(occluded: bool, sc, frames: int) -> tuple[float, float]:
    """A mapped object (one detection), then ``frames`` frames in which it is not detected. (existence
    before, after)."""
    cls, dist, bearing, height, yaw, t = sc
    ct = _table()
    view, pose, c = _scene(cls, dist, bearing, height, yaw, t, occluded)
    m = CTMap(ct, CTMapConfig(num_particles=60, use_context=False, furniture_extent=0), seed=0)
    m.add_object(c, pose, 0.0, spread=0.005)
    before = m.estimates()[0].existence
    for k in range(frames):
        m.step(dataclasses.replace(view, time=1.0 + k), torch.zeros(0, 4), torch.zeros(0, len(ct.names)))
    return before, m.estimates()[0].existence


@settings(max_examples=12, deadline=None)
@given(scenes)
def test_an_object_behind_an_occluder_keeps_its_existence(sc) -> None:
    before, after = _undetected(True, sc, 6)
    assert after == pytest.approx(before, abs=1e-6)


@settings(max_examples=12, deadline=None)
@given(scenes)
def test_an_object_in_plain_view_never_detected_loses_it(sc) -> None:
    before, after = _undetected(False, sc, 6)
    assert after < 0.5 * before
    assert after == pytest.approx(2.0 / 9.0, abs=0.02)  # (1 + 1) / (1 + 6 + 2): every frame a miss


def test_frustum_only_count_is_one_setting_away() -> None:
    """``occlusion_aware_existence=False``: the frustum alone (round 9), the hidden object loses too."""
    sc = ("Coke", 1.5, 0.3, 1.2, 0.0, 0.5)
    ct = _table()
    view, pose, c = _scene(*sc, occluded=True)
    m = CTMap(ct, CTMapConfig(num_particles=60, use_context=False, furniture_extent=0,
                              occlusion_aware_existence=False), seed=0)
    m.add_object(c, pose, 0.0, spread=0.005)
    for k in range(6):
        m.step(dataclasses.replace(view, time=1.0 + k), torch.zeros(0, 4), torch.zeros(0, len(ct.names)))
    assert m.estimates()[0].existence == pytest.approx(2.0 / 9.0, abs=0.02)
