"""Base and head primitives: ``navigate_to`` (A* + differential drive) and ``look_at``.

The base is kinematic (``Fetch.set_base_pose``). It follows the smoothed A* path as a
differential-drive robot that turns in place, then drives straight, per segment, within
the limits of the seed's experiments (5.6: 1 m/s, 1.7 rad/s); the world's clock advances
by ``distance / v_max + |turn| / w_max``. The head pans and tilts within its joint limits
at 1.57 rad/s (reference/fetch_kinematics.md), turning the base in place first when the
target lies behind the pan range, and raising the torso when the tilt range runs out.
An object the robot holds (``world.held``) rides along with the gripper.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from srp_kb.sim.camera import OPTICAL_FRAME, pose_matrix
from srp_kb.sim.occupancy import OccupancyGrid, Point, path_length
from srp_kb.sim.primitive import PrimitiveResult


@dataclass(frozen=True)
class NavConfig:
    v_max: float = 1.0          # m/s
    w_max: float = 1.7          # rad/s
    step_m: float = 0.05        # pose updates along a straight segment
    step_rad: float = 0.2       # pose updates while turning in place
    #: how far a start inside the inflated obstacles may be moved out to the nearest free cell
    escape_m: float = 0.6
    head_speed: float = 1.57    # rad/s
    torso_speed: float = 0.1    # m/s
    pan_limits: tuple[float, float] = (-1.57, 1.57)
    tilt_limits: tuple[float, float] = (-0.76, 1.45)
    torso_limits: tuple[float, float] = (0.0, 0.38615)
    look_tolerance_deg: float = 1.0


@dataclass(frozen=True)
class NavResult(PrimitiveResult):
    """A :class:`PrimitiveResult` with the distance driven (``path_m``) and every base
    pose set on the way (``poses``, (x, y, yaw) each) so that callers and tests can check them."""

    path_m: float = 0.0
    turned_rad: float = 0.0
    poses: tuple[tuple[float, float, float], ...] = ()
    waypoints: tuple[Point, ...] = ()


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def navigate_to(world: Any, goal: Sequence[float], grid: OccupancyGrid | None = None,
                config: NavConfig = NavConfig()) -> NavResult:
    """Drive the base to ``goal`` = (x, y, yaw) along an A* path; never raises for an
    unreachable goal (``ok=False`` with the reason), never hangs (A* is bounded)."""
    if len(goal) != 3 or not all(math.isfinite(float(v)) for v in goal):
        return NavResult(False, f"goal pose must be three finite numbers x y yaw, got {list(goal)}")
    gx, gy, gyaw = (float(v) for v in goal)
    grid = grid if grid is not None else OccupancyGrid.from_world(world)
    x, y, yaw = (float(v) for v in world.robot.base_pose())
    if not grid.free(gx, gy):
        near = grid.nearest_free(gx, gy, 1.0)
        hint = f"; the nearest free spot is ({near[0]:.2f}, {near[1]:.2f})" if near else ""
        return NavResult(False, f"goal ({gx:.2f}, {gy:.2f}) is inside an obstacle or within "
                                f"{grid.robot_radius:.2f} m of one{hint}")
    start: Point = (x, y)
    prefix: list[Point] = []
    if not grid.free(x, y):
        escape = grid.nearest_free(x, y, config.escape_m)
        if escape is None:
            return NavResult(False, f"the robot at ({x:.2f}, {y:.2f}) is boxed in: no free cell within {config.escape_m} m")
        prefix, start = [(x, y)], escape
    path = grid.astar(start, (gx, gy))
    if path is None:
        return NavResult(False, f"no path from ({x:.2f}, {y:.2f}) to ({gx:.2f}, {gy:.2f}): the goal is not reachable")
    waypoints = prefix + grid.smooth(path)
    return _follow(world, waypoints, gyaw, config)


class _Carry:
    """Keeps a held object (``world.held``) fixed to the gripper while the kinematic base moves."""

    def __init__(self, world: Any) -> None:
        self.world = world
        held = getattr(world, "held", None)
        self.uid: int | None = world.bodies.get(held) if held else None
        if self.uid is not None:
            cid = world.client.id
            T_grip = pose_matrix(*world.robot.link_pose("gripper_link"))
            T_obj = pose_matrix(*p.getBasePositionAndOrientation(self.uid, physicsClientId=cid))
            self.rel = np.linalg.inv(T_grip) @ T_obj

    def set_base(self, x: float, y: float, yaw: float) -> None:
        self.world.robot.set_base_pose(x, y, yaw)
        if self.uid is None:
            return
        cid = self.world.client.id
        T = pose_matrix(*self.world.robot.link_pose("gripper_link")) @ self.rel
        quat = Rotation.from_matrix(T[:3, :3]).as_quat()
        p.resetBasePositionAndOrientation(self.uid, T[:3, 3].tolist(), quat.tolist(), physicsClientId=cid)
        p.resetBaseVelocity(self.uid, [0, 0, 0], [0, 0, 0], physicsClientId=cid)


def _follow(world: Any, waypoints: list[Point], final_yaw: float, cfg: NavConfig) -> NavResult:
    """Turn-then-drive along the waypoints, setting the kinematic base pose in small steps."""
    robot = _Carry(world)
    x, y, yaw = (float(v) for v in world.robot.base_pose())
    poses: list[tuple[float, float, float]] = [(x, y, yaw)]
    dist = turned = 0.0

    def turn_to(target: float) -> None:
        nonlocal yaw, turned
        d = _wrap(target - yaw)
        n = max(1, int(math.ceil(abs(d) / cfg.step_rad)))
        for k in range(1, n + 1):
            robot.set_base(x, y, _wrap(yaw + d * k / n))
            poses.append((x, y, _wrap(yaw + d * k / n)))
        yaw = _wrap(yaw + d)
        turned += abs(d)

    for wx, wy in waypoints[1:]:
        seg = math.hypot(wx - x, wy - y)
        if seg < 1e-6:
            continue
        turn_to(math.atan2(wy - y, wx - x))
        n = max(1, int(math.ceil(seg / cfg.step_m)))
        x0, y0 = x, y
        for k in range(1, n + 1):
            px, py = x0 + (wx - x0) * k / n, y0 + (wy - y0) * k / n
            robot.set_base(px, py, yaw)
            poses.append((px, py, yaw))
        x, y = wx, wy
        dist += seg
    turn_to(final_yaw)
    t_drive, t_turn = dist / cfg.v_max, turned / cfg.w_max
    world.clock.advance(t_drive, "travel")
    world.clock.advance(t_turn, "turn")
    return NavResult(True, "", t_drive + t_turn, dist, turned, tuple(poses), tuple(waypoints))


# -- the head --------------------------------------------------------------------------------

def _joint(world: Any, name: str) -> float:
    return float(world.robot.joint_positions([name])[0])


def _set_torso(world: Any, value: float) -> None:
    world.robot.reset_joints({"torso_lift_joint": value})


def _angles(v: np.ndarray) -> tuple[float, float]:
    """(azimuth, elevation) of a world direction [3]."""
    return math.atan2(v[1], v[0]), math.atan2(v[2], math.hypot(v[0], v[1]))


def _aim(world: Any, target: np.ndarray, pan: float, tilt: float, cfg: NavConfig) -> tuple[float, float, float]:
    """Pan and tilt (clipped) that put the optical axis through ``target``, and the angle left (rad)."""
    robot = world.robot
    err = math.pi
    for _ in range(6):
        robot.set_head(pan, tilt)
        T = pose_matrix(*robot.link_pose(OPTICAL_FRAME))
        want = target - T[:3, 3]
        axis = T[:3, 2]
        az_w, el_w = _angles(want)
        az_a, el_a = _angles(axis)
        pan = float(np.clip(pan + _wrap(az_w - az_a), *cfg.pan_limits))
        tilt = float(np.clip(tilt - (el_w - el_a), *cfg.tilt_limits))
    robot.set_head(pan, tilt)
    T = pose_matrix(*robot.link_pose(OPTICAL_FRAME))
    want = target - T[:3, 3]
    err = math.acos(float(np.clip(np.dot(want / np.linalg.norm(want), T[:3, 2]), -1.0, 1.0)))
    return pan, tilt, err


def look_at(world: Any, point: Sequence[float], config: NavConfig = NavConfig()) -> PrimitiveResult:
    """Point the head camera's optical axis through a world point (pan/tilt, then base turn
    or torso when the joint limits require it); advances the clock by the motion time."""
    cfg = config
    target = np.asarray(point, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.isfinite(target).all():
        return PrimitiveResult(False, f"look_at needs a finite point x y z, got {list(point)}")
    robot = world.robot
    pan0, tilt0 = _joint(world, "head_pan_joint"), _joint(world, "head_tilt_joint")
    torso0 = _joint(world, "torso_lift_joint")
    cam = pose_matrix(*robot.link_pose(OPTICAL_FRAME))[:3, 3]
    if math.hypot(*(target[:2] - cam[:2])) < 0.05 and abs(target[2] - cam[2]) < 0.05:
        return PrimitiveResult(False, "look_at target is at the camera itself")
    duration = 0.0
    x, y, yaw = (float(v) for v in robot.base_pose())
    bearing = _wrap(math.atan2(target[1] - y, target[0] - x) - yaw)
    if abs(bearing) > cfg.pan_limits[1] - 0.1:
        _Carry(world).set_base(x, y, _wrap(yaw + bearing))
        t_turn = abs(bearing) / cfg.w_max
        world.clock.advance(t_turn, "turn")
        duration += t_turn
        guess = 0.0
    else:
        guess = pan0
    pan, tilt, err = _aim(world, target, guess, tilt0, cfg)
    torso = torso0
    if math.degrees(err) > cfg.look_tolerance_deg and tilt <= cfg.tilt_limits[0] + 1e-6 and torso0 < cfg.torso_limits[1]:
        torso = cfg.torso_limits[1]
        _set_torso(world, torso)
        pan, tilt, err = _aim(world, target, pan, tilt, cfg)
    t_head = max(abs(pan - pan0), abs(tilt - tilt0)) / cfg.head_speed
    t_torso = abs(torso - torso0) / cfg.torso_speed
    world.clock.advance(t_head + t_torso, "head")
    duration += t_head + t_torso
    if math.degrees(err) > cfg.look_tolerance_deg:
        return PrimitiveResult(False, f"cannot point the head at ({target[0]:.2f}, {target[1]:.2f}, {target[2]:.2f}): "
                                      f"{math.degrees(err):.1f} deg off at the joint limits", duration)
    return PrimitiveResult(True, "", duration)


__all__ = ["NavConfig", "NavResult", "look_at", "navigate_to", "path_length"]
