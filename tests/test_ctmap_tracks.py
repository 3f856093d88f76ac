"""CT-Map's data association and tracks (seed 4.4) and the depth term's rays (eq. 4.6)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from models.ctmap import ClassTable, CTMap, CTMapConfig
from models.ctmap_filter import measurement
from models.ctmap_io import centre_point
from models.ctmap_potentials import CameraView, project_boxes
from models.ctmap_tracks import Tentative, detection_roi, update_tentative
from srp_kb.scene.catalog import get_catalog
from tests.test_ctmap import _K, H, W, _look_at, _render


@pytest.fixture(scope="module")
def classes() -> ClassTable:
    return dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None)


def test_detection_roi_is_the_union_of_the_assigned_boxes() -> None:
    boxes = torch.tensor([[10.0, 20.0, 30.0, 40.0], [25.0, 5.0, 50.0, 35.0], [0.0, 0.0, 5.0, 5.0]])
    assigned = torch.tensor([[True, True, False], [False, False, False]])
    roi = detection_roi(boxes, assigned)
    assert roi.tolist() == [[10.0, 5.0, 50.0, 40.0], [0.0, 0.0, 0.0, 0.0]]


def test_centre_point_takes_the_near_surface_not_what_is_seen_through_it() -> None:
    """A table seen from above: in the middle of its box 55 % of the pixels see the floor
    far behind (through the legs), 45 % the top; the median would land on the floor."""
    K, T = _K(), torch.eye(4)
    depth = torch.full((H, W), 4.0)
    rows = torch.arange(H)
    depth[rows % 20 < 9] = 2.0  # the box's middle third spans rows 50-69: 9 of its 20 rows near
    view = CameraView(depth, K, T, 0.0)
    p = centre_point(view, torch.tensor([30.0, 30.0, 130.0, 90.0]))
    assert float(p[2]) == pytest.approx(2.0, abs=1e-4)
    assert float(view.depth[50:70, 63:97].median()) == 4.0


def _tent(classes: ClassTable, cls: str, point: list[float]) -> Tentative:
    scores = torch.zeros(len(classes.names))
    scores[classes.index(cls)] = 1.0
    return Tentative(torch.tensor([0.0, 0.0, 1.0, 1.0]), scores, 1, 0, [torch.tensor(point)])


def test_tentative_tracks_chain_within_a_size_relative_reach(classes: ClassTable) -> None:
    """A table's near-surface point may move by decimetres between frames, a cup's not."""
    K = _K()
    T = _look_at([0.0, -2.0, 1.0], [0.0, 0.0, 1.0])  # looking along +y, a wall at y = 0
    view = CameraView(torch.full((H, W), 2.0), K, T, 1.0)
    box = torch.tensor([[70.0, 50.0, 90.0, 70.0]])  # its centre point is about (0, 0, 1)
    C = len(classes.names)
    cfg = CTMapConfig()
    for cls, chained in (("Table", True), ("Cup", False)):
        tent = _tent(classes, cls, [0.25, 0.0, 1.0])  # 0.25 m from the point seen now
        scores = torch.zeros(1, C)
        scores[0, classes.index(cls)] = 0.8
        out = update_tentative([tent], view, box, scores, [0], 1, classes, cfg)
        assert (out[0].frames == 2) is chained
        assert len(out) == (1 if chained else 2)


def test_depth_rays_over_the_detection_favour_the_class_that_fills_it(classes: ClassTable) -> None:
    """Eq. 4.6 on the detection's box: a cereal box is seen; CrackerBox particles (a smaller
    box nested in it) at the same pose explain fewer of its pixels than Cereal particles."""
    K = _K()
    T = _look_at([1.2, -1.2, 1.3], [0.0, 0.0, 0.8])
    pose = torch.tensor([0.0, 0.0, 0.74, 0.0, 0.0, 0.3])
    cereal, cracker = classes.index("Cereal"), classes.index("CrackerBox")
    table = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    objs = [(table, classes.size[classes.index("Table")]), (pose, classes.size[cereal])]
    view = CameraView(_render(objs, K, T), K, T, 0.0)
    det, _ = project_boxes(pose[None], classes.size[cereal][None], view)
    scores = torch.zeros(1, len(classes.names))
    scores[0, cereal], scores[0, cracker] = 0.5, 0.5  # the detector cannot tell them apart
    m = CTMap(classes, CTMapConfig(num_particles=20), seed=0)
    m.add_object(cereal, pose, 0.0, spread=0.0)
    m.cls[0, 10:] = cracker
    log_m = measurement(m.config, m.classes, view, m.pose, m.cls, det, scores, torch.ones(1, 1, dtype=torch.bool))
    assert float(log_m[0, :10].mean()) > float(log_m[0, 10:].mean()) + 0.5
    assert math.isfinite(float(log_m.min()))
