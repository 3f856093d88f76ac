"""The box agreement of CT-Map's measurement term l (models.ctmap_filter.box_agreement, round 6)."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap_filter import box_agreement
from models.ctmap_potentials import CameraView, project_boxes
from tests.test_ctmap import _K, H, W, _look_at

side = st.floats(1.0, 200.0)
corner = st.floats(0.0, 300.0)


@st.composite
def boxes(draw, count: int):
    out = []
    for _ in range(count):
        u0, v0 = draw(corner), draw(corner)
        out.append([u0, v0, u0 + draw(side), v0 + draw(side)])
    return torch.tensor(out)


@settings(max_examples=60, deadline=None)
@given(a=st.integers(1, 4).flatmap(boxes), b=st.integers(1, 4).flatmap(boxes))
def test_side_agreement_is_a_stricter_area_agreement(a, b) -> None:
    area = box_agreement(a, b, sides=False)
    sides = box_agreement(a, b, sides=True)
    assert sides.shape == area.shape == (a.shape[0], b.shape[0])
    assert bool(((sides >= 0) & (sides <= 1 + 1e-6)).all())
    assert bool((sides <= area + 1e-5).all())  # never kinder than the areas' ratio
    assert torch.allclose(sides, box_agreement(b, a, sides=True).T)  # symmetric
    assert torch.allclose(box_agreement(a, a, sides=True).diagonal(), torch.ones(a.shape[0]))


@settings(max_examples=40, deadline=None)
@given(w=side, h=side, k=st.floats(1.5, 10.0))
def test_the_same_area_in_the_wrong_aspect_is_penalised(w, h, k) -> None:
    """A box and its transpose-like reshaping (w k, h / k) have the same area: the areas'
    ratio cannot tell them apart, the per-side agreement drops by k^2."""
    a = torch.tensor([[0.0, 0.0, w, h]])
    b = torch.tensor([[0.0, 0.0, w * k, h / k]])
    assert math.isclose(float(box_agreement(a, b, sides=False)), 1.0, rel_tol=1e-4)
    assert math.isclose(float(box_agreement(a, b, sides=True)), 1 / k**2, rel_tol=1e-3)


@settings(max_examples=20, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi), dist=st.floats(1.2, 2.0), bearing=st.floats(-math.pi, math.pi))
def test_a_fork_turned_a_quarter_projects_a_box_the_side_agreement_rejects(yaw, dist, bearing) -> None:
    """A 0.2 x 0.02 m fork seen from 1.2-2 m: its particle turned by 90 degrees projects a box of
    a different aspect; the per-side agreement with the true box is lower than the areas' ratio
    whenever the two boxes differ in shape (and 1 at the true yaw)."""
    K = _K()
    eye = [dist * math.cos(bearing), dist * math.sin(bearing), 1.3]
    view = CameraView(torch.full((H, W), float("inf")), K, _look_at(eye, [0.0, 0.0, 0.74]), 0.0)
    size = torch.tensor([[0.2, 0.02, 0.01]]).expand(2, 3)
    pose = torch.tensor([[0.0, 0.0, 0.74, 0.0, 0.0, yaw], [0.0, 0.0, 0.74, 0.0, 0.0, yaw + math.pi / 2]])
    b, _ = project_boxes(pose, size, view)
    truth = b[:1]
    sides, area = box_agreement(b, truth, sides=True)[:, 0], box_agreement(b, truth)[:, 0]
    assert math.isclose(float(sides[0]), 1.0, rel_tol=1e-5)
    assert float(sides[1]) <= float(area[1]) + 1e-6
