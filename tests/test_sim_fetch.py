"""The Fetch model: URDF structure, zero-pose forward kinematics (reference section 4), client."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from srp_kb.errors import InputError
from srp_kb.sim.client import SimClient
from srp_kb.sim.fetch import ARM_JOINTS, BASE_Z, FINGER_JOINTS, Fetch

#: world positions at zero configuration, base at the origin (fetch_kinematics.md section 4)
ZERO_POSE = {
    "shoulder_pan_link": (0.0326, 0.0, 0.7260),
    "shoulder_lift_link": (0.1496, 0.0, 0.7860),
    "elbow_flex_link": (0.5016, 0.0, 0.7860),
    "wrist_flex_link": (0.8231, 0.0, 0.7860),
    "wrist_roll_link": (0.9616, 0.0, 0.7860),
    "gripper_link": (1.1281, 0.0, 0.7860),
    "head_pan_link": (-0.0337, 0.0, 0.9804),
    "head_tilt_link": (0.1088, 0.0, 1.0384),
    "head_camera_rgb_frame": (0.1638, 0.020, 1.0609),
    "head_camera_depth_frame": (0.1638, 0.045, 1.0609),
    "torso_lift_link": (-0.0869, 0.0, 0.3774),
    "laser_link": (0.235, 0.0, 0.2878),
}
TORSO_UP = {"shoulder_lift_link": 1.1722, "gripper_link": 1.1722, "head_camera_rgb_frame": 1.4471}


@pytest.fixture
def fetch():
    with SimClient() as client:
        robot = Fetch(client)
        robot.reset_joints({n: 0.0 for n in ("torso_lift_joint", "head_pan_joint", "head_tilt_joint", *ARM_JOINTS)})
        robot.set_gripper(0.0, instant=True)
        yield robot


def _base_frame(robot: Fetch, name: str) -> np.ndarray:
    pos, _ = robot.link_pose(name)
    return pos - np.array([0.0, 0.0, BASE_Z])


def test_zero_pose_forward_kinematics(fetch: Fetch) -> None:
    for name, expected in ZERO_POSE.items():
        np.testing.assert_allclose(_base_frame(fetch, name), expected, atol=0.003, err_msg=name)


def test_torso_up_forward_kinematics(fetch: Fetch) -> None:
    fetch.reset_joints({"torso_lift_joint": 0.38615})
    for name, z in TORSO_UP.items():
        assert abs(_base_frame(fetch, name)[2] - z) < 0.003, name


def test_optical_frame_looks_along_x(fetch: Fetch) -> None:
    _, q = fetch.link_pose("head_camera_rgb_optical_frame")
    rot = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
    np.testing.assert_allclose(rot[:, 2], (1, 0, 0), atol=1e-6)  # optical z forward
    np.testing.assert_allclose(rot[:, 0], (0, -1, 0), atol=1e-6)  # x right
    np.testing.assert_allclose(rot[:, 1], (0, 0, -1), atol=1e-6)  # y down


def test_joint_limits_and_names(fetch: Fetch) -> None:
    j = fetch.joints
    assert j["torso_lift_joint"].upper == pytest.approx(0.38615)
    assert j["shoulder_pan_joint"].lower == pytest.approx(-1.6056)
    assert j["elbow_flex_joint"].upper == pytest.approx(2.251)
    assert j["head_tilt_joint"].lower == pytest.approx(-0.76)
    assert not j["upperarm_roll_joint"].bounded  # continuous
    for name in ("head_camera_rgb_optical_frame", "head_camera_depth_optical_frame", "gripper_link"):
        fetch.link_index(name)
    # limits are enforced when commanding
    fetch.command({"torso_lift_joint": 2.0})
    assert fetch.targets()["torso_lift_joint"] == pytest.approx(0.38615)


def test_gripper_is_one_opening(fetch: Fetch) -> None:
    fetch.set_gripper(0.06)
    for _ in range(240):
        p.stepSimulation(physicsClientId=fetch.client.id)
    a, b = fetch.joint_positions(FINGER_JOINTS)
    assert a == pytest.approx(0.03, abs=1e-3) and b == pytest.approx(0.03, abs=1e-3)
    assert fetch.gripper_opening() == pytest.approx(0.06, abs=2e-3)
    # pads move symmetrically about gripper_link's origin (the grasp point)
    r, _ = fetch.link_pose("r_gripper_finger_link")
    left, _ = fetch.link_pose("l_gripper_finger_link")
    g, _ = fetch.link_pose("gripper_link")
    assert np.linalg.norm(r - g) == pytest.approx(np.linalg.norm(left - g), abs=1e-4)


def test_holds_pose_against_gravity(fetch: Fetch) -> None:
    before, _ = fetch.link_pose("gripper_link")
    for _ in range(480):
        p.stepSimulation(physicsClientId=fetch.client.id)
    after, _ = fetch.link_pose("gripper_link")
    assert np.linalg.norm(after - before) < 0.01


def test_base_pose_round_trip(fetch: Fetch) -> None:
    fetch.set_base_pose(1.0, -2.0, 0.5)
    x, y, yaw = fetch.base_pose()
    assert (x, y, yaw) == pytest.approx((1.0, -2.0, 0.5), abs=1e-6)


def test_gui_without_display_is_input_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(InputError, match="display"):
        SimClient(gui=True)
