"""Camera geometry against known boxes; look_at against the Fetch head."""

from __future__ import annotations

import math

import numpy as np
import pytest

from srp_kb.sim.camera import (
    Camera,
    Intrinsics,
    backproject,
    depth_from_buffer,
    look_at_matrix,
    project,
)
from srp_kb.sim.navigation import look_at


def test_intrinsics_follow_the_field_of_view() -> None:
    intr = Intrinsics.from_fov(640, 480, 60.0)
    assert intr.fx == pytest.approx(320.0 / math.tan(math.radians(30.0)))
    assert intr.fy == intr.fx
    assert (intr.cx, intr.cy) == (320.0, 239.0)  # where TinyRenderer centres the image
    assert intr.vfov_deg == pytest.approx(46.83, abs=0.01)  # reference section 5
    assert np.allclose(intr.K(), [[intr.fx, 0, 320.0], [0, intr.fy, 239.0], [0, 0, 1]])
    with pytest.raises(ValueError):
        Intrinsics.from_fov(1, 480)


def test_depth_buffer_conversion_is_metric() -> None:
    near, far = 0.1, 10.0
    z = np.array([0.1, 0.5, 2.0, 9.0])
    d = (far + near - 2 * far * near / z) / (far - near) * 0.5 + 0.5  # OpenGL depth of z
    assert np.allclose(depth_from_buffer(d[None], near, far)[0], z, rtol=1e-5)
    assert np.isinf(depth_from_buffer(np.ones((1, 1)), near, far)).all()


def test_box_face_backprojects_to_its_plane(box_world) -> None:
    box_world.robot.set_base_pose(-10.0, 0.0, 0.0)  # out of the free camera's view
    uid = box_world.add_box("wall_box", "Table", (3.5, 0.0, 0.0), (1.0, 1.0, 1.0))
    cam = Camera(box_world, 160, 120, observation_time=0.5, sensor="ideal")  # the renderer's geometry
    T = look_at_matrix([0.0, 0.0, 0.5], [1.0, 0.0, 0.5])
    frame = cam.capture(T)
    assert frame.rgb.shape == (120, 160, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.dtype == np.float32 and frame.seg.dtype == np.int32
    assert box_world.clock.t == pytest.approx(0.5) and frame.time == pytest.approx(0.5)
    on_box = frame.seg == uid
    assert on_box.sum() > 1000
    pts = backproject(np.where(on_box, frame.depth, np.inf), frame.intrinsics, T)
    assert np.allclose(pts[:, 0], 3.0, atol=2e-3)          # the near face is the plane x = 3
    assert pts[:, 1].min() > -0.52 and pts[:, 1].max() < 0.52
    assert pts[:, 2].min() > -0.02 and pts[:, 2].max() < 1.02
    # the sky is inf, the middle pixel 3 m along the axis
    assert np.isinf(frame.depth[0, 0]) and frame.seg[0, 0] == -1
    assert frame.depth[59, 80] == pytest.approx(3.0, abs=2e-3)


def test_known_points_project_to_the_right_pixels(box_world) -> None:
    box_world.robot.set_base_pose(-10.0, 0.0, 0.0)
    uid = box_world.add_box("b", "Table", (3.0, 0.0, 0.0), (0.2, 1.0, 1.0))
    intr = Intrinsics.from_fov(160, 120)
    T = look_at_matrix([0.0, 0.0, 0.5], [1.0, 0.0, 0.5])
    uv = project(np.array([[2.9, -0.5, 0.5], [2.9, 0.5, 0.5], [2.9, 0.0, 1.0], [5.0, 0.0, 0.5], [-1, 0, 0.5]]), intr, T)
    f = intr.fx
    assert uv[0] == pytest.approx([80.0 + f * 0.5 / 2.9, 59.0])   # -y is to the right
    assert uv[1] == pytest.approx([80.0 - f * 0.5 / 2.9, 59.0])
    assert uv[2] == pytest.approx([80.0, 59.0 - f * 0.5 / 2.9])   # up is -v
    assert uv[3] == pytest.approx([80.0, 59.0])
    assert np.isnan(uv[4]).all()                                 # behind the camera
    seg = Camera(box_world, 160, 120).capture(T).seg
    cols = np.nonzero(seg[59] == uid)[0]
    # the mask holds the pixels whose centres fall inside the projected face
    assert uv[1, 0] <= cols.min() <= uv[1, 0] + 1 and uv[0, 0] - 1 <= cols.max() <= uv[0, 0]
    # a centred square's mask is centred on the principal point
    assert cols.mean() == pytest.approx(intr.cx, abs=0.5)
    # round trip: back-projecting a pixel at its depth gives the point
    d = np.full((120, 160), np.inf, dtype=np.float32)
    d[30, 100] = 2.0
    p3 = backproject(d, intr, T)
    assert project(p3, intr, T)[0] == pytest.approx([100.0, 30.0])


def test_head_camera_looks_at_a_point(box_world) -> None:
    uid = box_world.add_box("target", "Coke", (1.5, 0.6, 0.5), (0.1, 0.1, 0.1))
    t0 = box_world.clock.t
    res = look_at(box_world, (1.5, 0.6, 0.55))
    assert res.ok, res.reason
    assert box_world.clock.t - t0 == pytest.approx(res.duration) and res.duration > 0
    frame = Camera(box_world, 160, 120).capture()
    assert frame.seg[58:61, 79:82].ravel().tolist() == [uid] * 9   # the target is in the middle
    axis = frame.optical_axis
    want = np.array([1.5, 0.6, 0.55]) - frame.camera_position
    assert math.degrees(math.acos(axis @ want / np.linalg.norm(want))) < 1.0
    # a point behind the robot turns the base first
    res = look_at(box_world, (-2.0, -0.3, 0.2))
    assert res.ok, res.reason
    assert abs(box_world.robot.base_pose()[2]) > 2.0
    assert box_world.clock.spent["turn"] > 0


def test_look_at_limits_raise_the_torso_then_fail_with_a_reason(box_world) -> None:
    robot = box_world.robot
    torso0 = float(robot.joint_positions(["torso_lift_joint"])[0])
    # high up ahead: beyond the tilt range from the tucked torso, reachable with the torso raised
    res = look_at(box_world, (1.2, 0.0, 2.3))
    torso1 = float(robot.joint_positions(["torso_lift_joint"])[0])
    assert torso1 > torso0 + 0.3
    assert res.ok, res.reason
    assert box_world.clock.spent["head"] >= (torso1 - torso0) / 0.1
    # straight above the head: no joint setting can look there
    cam = Camera(box_world, 64, 48).pose()[:3, 3]
    res = look_at(box_world, (cam[0] + 0.05, cam[1], cam[2] + 3.0))
    assert not res.ok and "joint limits" in res.reason
    res = look_at(box_world, (float("inf"), 0.0, 0.0))
    assert not res.ok and "finite" in res.reason
