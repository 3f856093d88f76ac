"""Grasp frames in any resting pose, tilted approaches and base stands along a table edge
(issue 13: a lying box gripped across its short side, a grasp beside a taller neighbour,
stands chosen by reach around the whole table)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from srp_kb.scene.catalog import get_catalog
from srp_kb.sim.arm import top_down
from srp_kb.sim.fetch import MAX_OPENING
from srp_kb.sim.grasps import grasp_candidates, grasp_frame
from srp_kb.sim.occupancy import OccupancyGrid
from srp_kb.sim.reach import MAX_TRAVEL, RADII, stand_candidates, travel_time

angles = st.floats(-math.pi, math.pi, allow_nan=False)
lengths = st.floats(0.015, 0.25, allow_nan=False)


class _Objects:
    """The few world attributes a grasp frame reads (poses, sizes, classes, the catalog)."""

    def __init__(self, objects: dict[str, tuple[str, tuple[float, ...], tuple[float, float, float]]]) -> None:
        self.catalog = get_catalog()
        self.classes = {k: v[0] for k, v in objects.items()}
        self.poses = {k: v[1] for k, v in objects.items()}
        self.sizes = {k: v[2] for k, v in objects.items()}
        self.held = None

    def pose_of(self, oid: str) -> tuple[float, ...]:
        return self.poses[oid]

    def dynamic_ids(self) -> list[str]:
        return list(self.poses)


def _corners(pose: tuple[float, ...], size: tuple[float, float, float]) -> np.ndarray:
    """World corners [8, 3] of a box whose frame is its bottom face's centre."""
    r = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    sx, sy, sz = size
    local = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (0.0, sz)])
    return np.asarray(pose[:3]) + local @ r.T


@st.composite
def resting_boxes(draw: st.DrawFn) -> tuple[tuple[float, ...], tuple[float, float, float]]:
    """A box upright, or lying on one of its sides (roll or pitch a quarter turn), any yaw."""
    size = (draw(lengths), draw(lengths), draw(lengths))
    rest = draw(st.sampled_from([(0.0, 0.0), (math.pi / 2, 0.0), (-math.pi / 2, 0.0), (0.0, math.pi / 2)]))
    pose = (draw(st.floats(-2, 2)), draw(st.floats(-2, 2)), 0.74, rest[0], rest[1], draw(angles))
    return pose, size


@given(resting_boxes())
@settings(max_examples=150, deadline=None)
def test_fingers_close_across_the_narrow_horizontal_side(box: tuple) -> None:
    pose, size = box
    world = _Objects({"box": ("Milk", pose, size)})
    frame = grasp_frame(world, "box")
    corners = _corners(pose, size)
    # the box's middle is the grasp centre
    assert np.allclose(frame.centre, corners.mean(axis=0), atol=1e-6)
    yaw, width = frame.yaws[0]
    closing = np.array([-math.sin(yaw), math.cos(yaw)])
    across = np.array([math.cos(yaw), math.sin(yaw)])
    span_closing = np.ptp(corners[:, :2] @ closing)
    span_across = np.ptp(corners[:, :2] @ across)
    assert math.isclose(span_closing, width, abs_tol=1e-6)
    assert width <= span_across + 1e-6           # the narrower of the two horizontal sides
    assert math.isclose(frame.width, width)
    # the long axis is horizontal and spans the wide side
    assert abs(frame.long_axis[2]) < 1e-9
    assert math.isclose(np.ptp(corners[:, :2] @ frame.long_axis[:2]), 2 * frame.half_long, abs_tol=1e-6)
    # quarter turns only where the wide side fits the gripper too
    assert (len(frame.yaws) == 4) == (2 * frame.half_long < MAX_OPENING - 0.01)


@given(angles, st.floats(-0.8, 0.8))
@settings(max_examples=100, deadline=None)
def test_tilted_top_down_leans_about_the_closing_axis(yaw: float, tilt: float) -> None:
    r = Rotation.from_quat(top_down(yaw, tilt)).as_matrix()
    approach, closing = r[:, 0], r[:, 1]
    want = np.array([math.sin(tilt) * math.cos(yaw), math.sin(tilt) * math.sin(yaw), -math.cos(tilt)])
    assert np.allclose(approach, want, atol=1e-9)
    assert np.allclose(closing, [-math.sin(yaw), math.cos(yaw), 0.0], atol=1e-9)


@given(resting_boxes(), angles, st.floats(0.06, 0.18), st.floats(0.28, 0.4))
@settings(max_examples=100, deadline=None)
def test_tilted_approaches_lean_the_wrist_away_from_a_taller_neighbour(box: tuple, bearing: float,
                                                                       dist: float, tall: float) -> None:
    pose, size = box
    centre = grasp_frame(_Objects({"box": ("Milk", pose, size)}), "box").centre   # the box's middle
    nx, ny = centre[0] + dist * math.cos(bearing), centre[1] + dist * math.sin(bearing)
    world = _Objects({"box": ("Milk", pose, size),
                      "tall": ("Milk", (nx, ny, 0.74, 0.0, 0.0, 0.0), (0.07, 0.07, tall))})
    frame = grasp_frame(world, "box")
    cands = grasp_candidates(world, "box", frame)
    assert cands[0][3] == 0.0                       # straight down first
    n = np.array([nx, ny]) - frame.centre[:2]
    n /= np.linalg.norm(n)
    tilted = [c for c in cands if c[3] != 0.0]
    # a yaw whose palm faces the neighbour (not one whose fingers open towards it) leans
    leanable = any(abs(math.cos(y) * n[0] + math.sin(y) * n[1]) > 0.5 for y, _w in frame.yaws)
    assert bool(tilted) == leanable
    for _point, yaw, _width, tilt in tilted:
        approach = Rotation.from_quat(top_down(yaw, tilt)).as_matrix()[:, 0]
        # the approach comes in towards the neighbour: the wrist, back along it, leans away
        assert float(approach[:2] @ n) > 0.2


@st.composite
def tables(draw: st.DrawFn) -> tuple[np.ndarray, float, float, float, float, float]:
    """An occupancy grid with one rotated table, and a point on it within reach of an edge."""
    length, depth = draw(st.floats(0.8, 1.8)), draw(st.floats(0.6, 0.9))
    yaw = draw(angles)
    u, v = draw(st.floats(-0.5, 0.5)) * length, -depth / 2 + draw(st.floats(0.03, 0.42))
    res = 0.025
    n = 160
    xs = (np.arange(n) + 0.5) * res - n * res / 2
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    c, s = math.cos(yaw), math.sin(yaw)
    lu, lv = c * gx + s * gy, -s * gx + c * gy
    occupied = (np.abs(lu) <= length / 2) & (np.abs(lv) <= depth / 2)
    px, py = c * u - s * v, s * u + c * v
    return occupied, px, py, yaw, length, depth


@given(tables(), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), angles)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_stands_face_the_point_on_free_ground_closest_first(table: tuple, sx: float, sy: float,
                                                            syaw: float) -> None:
    occupied, px, py, _yaw, _length, _depth = table
    n, res = occupied.shape[0], 0.025
    grid = OccupancyGrid(occupied, (-n * res / 2, -n * res / 2), res, 0.28)
    start = (sx, sy, syaw)
    poses = stand_candidates(None, np.array([px, py]), start, grid)
    # the brute-force reference: some approach ray has a free spot within the base's own
    # travel from the start (MAX_TRAVEL; a stand further away needs navigate_to first)
    def usable(x: float, y: float) -> bool:
        return grid.free(x, y) and math.hypot(x - sx, y - sy) <= MAX_TRAVEL - 1e-6
    rays = 2 * math.pi * np.arange(48) / 48
    if any(usable(px - r * math.cos(a), py - r * math.sin(a)) for r in RADII for a in rays):
        assert poses, "a point within 0.45 m of a table edge has a stand within travel"
    costs = [travel_time(start, q) for q in poses]
    assert costs == sorted(costs)
    for x, y, a in poses:
        assert grid.free(x, y)
        assert math.hypot(x - sx, y - sy) <= MAX_TRAVEL + 1e-9
        d = math.hypot(px - x, py - y)
        assert RADII[0] - 1e-6 <= d <= RADII[-1] + 1e-6
        assert abs(math.remainder(math.atan2(py - y, px - x) - a, 2 * math.pi)) < 1e-6   # faces the point
        # the closest free spot on its ray: every shorter radius is blocked
        for r in RADII[d - 1e-6 > RADII]:
            x2, y2 = px - r * math.cos(a), py - r * math.sin(a)
            assert not grid.free(x2, y2) or math.hypot(x2 - sx, y2 - sy) > MAX_TRAVEL - 1e-6
    assert len({round(q[2], 6) for q in poses}) == len(poses)       # one per approach direction
