"""Arm kinematics and motion of the Fetch: IK with joint limits (torso included), verified by
forward kinematics on a shadow copy of the robot, and joint-space moves executed by stepping
the physics under position control within the joint velocity limits."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from srp_kb.sim.client import SimClient
from srp_kb.sim.fetch import ARM_JOINTS, FINGER_JOINTS, Fetch

if TYPE_CHECKING:
    from srp_kb.sim.world import World

#: the IK chain: torso then the seven arm joints
CHAIN: tuple[str, ...] = ("torso_lift_joint", *ARM_JOINTS)
#: a pose with the gripper pointing down over the front of the robot (null-space rest pose)
READY: tuple[float, ...] = (0.30, 0.0, 0.45, 0.0, 1.70, 0.0, 1.0, 0.0)
#: torso up, arm raised beside the robot (left), out of the camera's way
SIDE: tuple[float, ...] = (0.386, 1.32, -0.4, 0.0, 1.9, 0.0, 1.2, 0.0)
#: upper arm raised, gripper level and forward at z 1.23: nothing hangs below the wrist, so
#: the arm can swing between the front and the side above everything on a table
HIGH: tuple[float, ...] = (0.386, 0.0, -1.2, 0.0, 2.2, 0.0, -1.0, 0.0)
HIGH_SIDE: tuple[float, ...] = (0.386, 1.32, -1.2, 0.0, 2.2, 0.0, -1.0, 0.0)
#: the same two poses beside the robot's right (the shoulder pan mirrored): the stow used
#: when lowering the arm on the left would sweep through an object just put down there
SIDE_RIGHT: tuple[float, ...] = (0.386, -1.32, -0.4, 0.0, 1.9, 0.0, 1.2, 0.0)
HIGH_SIDE_RIGHT: tuple[float, ...] = (0.386, -1.32, -1.2, 0.0, 2.2, 0.0, -1.0, 0.0)
#: torso up, gripper pointing down 0.55 m ahead at z 1.0
CARRY: tuple[float, ...] = (0.386, 0.0, -1.15, 0.0, 1.8, 0.0, 0.93, 0.0)


@dataclass(frozen=True)
class ArmConfig:
    """IK and motion settings."""

    pos_tol: float = 0.006      # m, FK check of an IK solution
    ang_tol: float = 0.06       # rad
    restarts: int = 6
    speed_scale: float = 0.9    # fraction of each joint's velocity limit used
    min_duration: float = 0.15  # s
    track_tol: float = 0.03     # rad / m, final tracking error allowed
    abort_tol: float = 0.12     # rad / m, tracking error that means the arm is blocked
    converge_tol: float = 0.003  # rad / m, wait (up to settle_time) until this close at the end
    settle_time: float = 0.5    # s of extra steps to converge


def top_down(yaw: float, tilt: float = 0.0) -> np.ndarray:
    """Quaternion (xyzw) of gripper_link with its x (approach) axis pointing down, rotated ``yaw``
    about the world z axis (the fingers close along the rotated y axis, (-sin yaw, cos yaw)).
    With ``tilt`` (rad) the approach leans about the closing axis: it points along
    (sin tilt cos yaw, sin tilt sin yaw, -cos tilt), so the wrist above leans the other way."""
    return Rotation.from_euler("ZY", [yaw, math.pi / 2 - tilt]).as_quat()


def quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle (rad) between two unit quaternions."""
    d = abs(float(np.dot(a, b)))
    return 2.0 * math.acos(min(1.0, d))


class ArmIK:
    """IK for gripper_link over :data:`CHAIN` on a shadow Fetch in its own DIRECT client.

    ``solve`` returns joint values [8] inside the limits whose FK lands within
    ``pos_tol`` / ``ang_tol`` of the target, or None.
    """

    def __init__(self, robot: Fetch, config: ArmConfig | None = None, seed: int = 0) -> None:
        self.config = config or ArmConfig()
        self.client = SimClient()
        self.shadow = Fetch(self.client)
        self.real = robot
        self.rng = np.random.default_rng(seed)
        dofs = self.shadow.movable
        self._dof_names = [j.name for j in dofs]
        self._chain_pos = [self._dof_names.index(n) for n in CHAIN]
        self._infos = [self.shadow.joints[n] for n in CHAIN]
        self._dof_index = [j.index for j in dofs]
        self._bounded = np.array([i.bounded for i in self._infos])
        self._lower = np.array([i.lower if i.bounded else -np.inf for i in self._infos])
        self._upper = np.array([i.upper if i.bounded else np.inf for i in self._infos])
        #: IK iterations done, and the count at which solve gives up (srp_kb.sim.budget)
        self.work = 0
        self.limit: int | None = None

    def close(self) -> None:
        self.client.close()

    def _clamp(self, q: np.ndarray) -> np.ndarray:
        return np.where(self._bounded, np.clip(q, self._lower, self._upper), q)

    def _set(self, q: np.ndarray) -> None:
        for info, v in zip(self._infos, q, strict=True):
            p.resetJointState(self.shadow.body, info.index, float(v), physicsClientId=self.client.id)

    def fk(self, q: np.ndarray, base: tuple[float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """gripper_link pose (pos [3], quat [4]) at chain values ``q`` [8]."""
        if base is not None:
            self.shadow.set_base_pose(*base)
        self._set(q)
        return self.shadow.link_pose("gripper_link")

    def _pybullet_seed(self, pos: np.ndarray, quat: np.ndarray, start: np.ndarray) -> np.ndarray:
        """pybullet's own (limit-free) IK from ``start``, clamped: a good first seed."""
        self._set(start)
        sol = p.calculateInverseKinematics(
            self.shadow.body, self.shadow.gripper_link, pos.tolist(), list(map(float, quat)),
            maxNumIterations=100, residualThreshold=1e-4, physicsClientId=self.client.id)
        return self._clamp(np.array(sol, dtype=float)[self._chain_pos])

    def seeds(self, current: np.ndarray) -> list[np.ndarray]:
        out = [current.copy(), np.array(READY)]
        for _ in range(self.config.restarts - 2):
            q = np.array(READY) + self.rng.normal(0.0, 0.5, size=len(CHAIN))
            q[0] = self.rng.uniform(0.0, 0.38)
            out.append(self._clamp(q))
        return out

    def _jacobian(self, local: list[float]) -> np.ndarray:
        """[6, 8] Jacobian of gripper_link (linear; angular) over the chain at the shadow's state."""
        q_all = [s[0] for s in p.getJointStates(self.shadow.body, self._dof_index, physicsClientId=self.client.id)]
        zero = [0.0] * len(q_all)
        lin, ang = p.calculateJacobian(self.shadow.body, self.shadow.gripper_link, local, q_all, zero, zero,
                                       physicsClientId=self.client.id)
        # pybullet gives the Jacobian of a fixed-base body in its base frame: rotate it into the
        # world frame of the targets (else IK fails once the base yaws past a quarter turn)
        _, orn = p.getBasePositionAndOrientation(self.shadow.body, physicsClientId=self.client.id)
        r = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.vstack([r @ np.asarray(lin)[:, self._chain_pos], r @ np.asarray(ang)[:, self._chain_pos]])

    def solve(self, pos: np.ndarray, quat: np.ndarray, base: tuple[float, float, float] | None = None,
              current: np.ndarray | None = None) -> np.ndarray | None:
        """Joint values [8] reaching gripper pose (pos, quat) from ``base`` (x, y, yaw), or None.

        Damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 e, clamped to the joint limits
        after every step, with a small null-space pull towards the seed; several seeds.
        """
        cfg = self.config
        base = base if base is not None else self.real.base_pose()
        if not _within_reach(np.asarray(pos, dtype=float), np.asarray(quat, dtype=float), base):
            return None
        if self.limit is not None and self.work >= self.limit:   # the caller's budget is spent
            return None
        self.shadow.set_base_pose(*base)
        cur = current if current is not None else self.real.joint_positions(CHAIN)
        pos = np.asarray(pos, dtype=float)
        r_target = Rotation.from_quat(np.asarray(quat, dtype=float))
        st = p.getLinkState(self.shadow.body, self.shadow.gripper_link, physicsClientId=self.client.id)
        local = Rotation.from_quat(st[1]).inv().apply(np.asarray(st[4]) - np.asarray(st[0])).tolist()
        best: tuple[float, np.ndarray] | None = None
        lam2 = 0.02**2
        q_t = r_target.as_quat()
        n = len(CHAIN)
        eye6 = np.eye(6)
        seeds = [cur.copy(), np.array(CARRY), np.array(READY), self._pybullet_seed(pos, q_t, cur),
                 self._pybullet_seed(pos, q_t, np.array(READY)), *self.seeds(cur)[2:]]
        tries_after_success = 2
        for seed in seeds:
            if self.limit is not None and self.work >= self.limit:
                break
            if best is not None:
                if tries_after_success == 0:
                    break
                tries_after_success -= 1
            q = seed.copy()
            best_err, since = math.inf, 0
            for _ in range(150):
                if self.limit is not None and self.work >= self.limit:
                    break
                self.work += 1
                fpos, fq = self.fk(q)
                e = np.concatenate([pos - fpos, _rot_error(q_t, fq)])
                if np.linalg.norm(e[:3]) < cfg.pos_tol / 3 and np.linalg.norm(e[3:]) < cfg.ang_tol / 3:
                    break
                err = float(np.linalg.norm(e[:3]) + 0.2 * np.linalg.norm(e[3:]))
                best_err, since = (err, 0) if err < best_err - 1e-4 else (best_err, since + 1)
                if since > 12:  # stuck (a limit or out of reach)
                    break
                jac = self._jacobian(local)
                free = np.ones(n, dtype=bool)
                pull = 0.02 * (seed - q)
                for _pass in range(3):  # active set: joints pushed past a limit drop out
                    jf = jac * free
                    z = pull * free
                    try:
                        sol = np.linalg.solve(jf @ jf.T + lam2 * eye6, np.stack([e, jf @ z], axis=1))
                    except np.linalg.LinAlgError:   # a degenerate Jacobian: this seed is given up
                        sol = None
                        break
                    dq = jf.T @ sol[:, 0] + z - jf.T @ sol[:, 1]  # task step + null-space pull
                    nxt = q + dq
                    over = self._bounded & ((nxt < self._lower) | (nxt > self._upper))
                    if not over.any():
                        break
                    free &= ~over
                if sol is None or not np.all(np.isfinite(dq)):
                    break
                step = float(np.abs(dq).max())
                if step > 0.4:
                    dq *= 0.4 / step
                q = self._clamp(q + dq)
            fpos, fq = self.fk(q)
            if np.linalg.norm(fpos - pos) < cfg.pos_tol and quat_angle(fq, q_t) < cfg.ang_tol:
                q = _unwrap_to(q, cur, self._bounded)
                cost = float(np.abs(q - cur).sum())
                if best is None or cost < best[0]:
                    best = (cost, q)
                if cost < 1.0:
                    break
        return None if best is None else best[1]


#: shoulder_pan axis in the base frame (x), and what the arm can reach from it horizontally:
#: 1.096 m at the zero pose, 0.79 m plus the wrist offset when the gripper points down
PAN_AXIS_X = 0.03265
REACH = 1.11
REACH_DOWN = 0.86


def _within_reach(pos: np.ndarray, quat: np.ndarray, base: tuple[float, float, float]) -> bool:
    """Cheap necessary condition for an IK solution (skips hopeless solves)."""
    x, y, yaw = base
    ax, ay = x + PAN_AXIS_X * math.cos(yaw), y + PAN_AXIS_X * math.sin(yaw)
    horizontal = math.hypot(pos[0] - ax, pos[1] - ay)
    approach = Rotation.from_quat(quat).apply([1.0, 0.0, 0.0])
    limit = REACH_DOWN if approach[2] < -0.9 else REACH
    return horizontal <= limit and 0.2 <= pos[2] <= 1.9


def _unwrap_to(q: np.ndarray, ref: np.ndarray, bounded: np.ndarray) -> np.ndarray:
    """Continuous joints of ``q`` moved by whole turns to lie within pi of ``ref``."""
    wrapped = ref + np.remainder(q - ref + math.pi, 2 * math.pi) - math.pi
    return np.where(bounded, q, wrapped)


def _rot_error(q_target: np.ndarray, q_now: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame) taking orientation ``q_now`` to ``q_target`` (xyzw)."""
    x1, y1, z1, w1 = q_target
    x2, y2, z2, w2 = -q_now[0], -q_now[1], -q_now[2], q_now[3]  # conjugate
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    v = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    if w < 0:
        v, w = -v, -w
    norm = float(np.linalg.norm(v))
    return v * (2.0 * math.atan2(norm, w) / norm) if norm > 1e-12 else 2.0 * v


def ik_of(world: World) -> ArmIK:
    """The world's IK solver (created on first use, closed with the world)."""
    ik = getattr(world, "_arm_ik", None)
    if ik is None:
        ik = ArmIK(world.robot, seed=world.seed)
        world._arm_ik = ik
        world.on_close(ik.close)
    return ik


def _unwrap(q_target: np.ndarray, q_now: np.ndarray, robot: Fetch) -> np.ndarray:
    out = q_target.copy()
    for k, name in enumerate(CHAIN):
        if not robot.joints[name].bounded:
            out[k] = q_now[k] + (q_target[k] - q_now[k] + math.pi) % (2 * math.pi) - math.pi
    return out


def move_chain(world: World, q_target: np.ndarray, config: ArmConfig | None = None,
               what: str = "arm") -> tuple[bool, float]:
    """Move torso + arm to ``q_target`` [8] (see :func:`move_path`)."""
    return move_path(world, [np.asarray(q_target, dtype=float)], config, what)


def move_path(world: World, waypoints: list[np.ndarray], config: ArmConfig | None = None,
              what: str = "arm") -> tuple[bool, float]:
    """Move torso + arm through joint-space ``waypoints`` (each [8]) in one smooth motion by
    stepping the physics under position control: the path is piecewise linear in joint space,
    timed by a cubic law whose peak speed keeps every joint within its velocity limit; the
    clock advances by the motion time. Returns (reached the last waypoint, seconds)."""
    cfg = config or ArmConfig()
    robot = world.robot
    dt = world.client.time_step
    q = robot.joint_positions(CHAIN)
    pts = [q]
    for w in waypoints:
        pts.append(_unwrap(np.asarray(w, dtype=float), pts[-1], robot))
    pts_a = np.stack(pts)  # [K + 1, 8]
    vmax = np.array([robot.joints[n].velocity for n in CHAIN]) * cfg.speed_scale
    seg = np.max(np.abs(np.diff(pts_a, axis=0)) / vmax, axis=1)  # [K] seconds at full speed
    total = float(seg.sum())
    # a cubic time law peaks at 1.5x the mean speed
    duration = max(cfg.min_duration, 1.5 * total)
    cum = np.concatenate([[0.0], np.cumsum(seg)]) / max(total, 1e-9)  # [K + 1] path fraction
    steps = max(1, math.ceil(duration / dt))
    for k in range(1, steps + 1):
        s = k / steps
        u = 3 * s * s - 2 * s * s * s
        i = min(int(np.searchsorted(cum, u, side="right")) - 1, len(seg) - 1)
        frac = 0.0 if seg[i] <= 0 else (u - cum[i]) / (cum[i + 1] - cum[i])
        target = pts_a[i] + (pts_a[i + 1] - pts_a[i]) * min(max(frac, 0.0), 1.0)
        robot.command(dict(zip(CHAIN, target.tolist(), strict=True)))
        world.step(1)
        if k % 8 == 0 and np.abs(robot.joint_positions(CHAIN) - target).max() > cfg.abort_tol:
            # blocked by a collision: stop where the arm is instead of pushing on
            here = robot.joint_positions(CHAIN)
            robot.command(dict(zip(CHAIN, here.tolist(), strict=True)))
            world.clock.advance(k * dt, what)
            return False, k * dt
    q1 = pts_a[-1]
    robot.command(dict(zip(CHAIN, q1.tolist(), strict=True)))
    extra = 0
    for _ in range(int(cfg.settle_time / dt)):
        if np.abs(robot.joint_positions(CHAIN) - q1).max() < cfg.converge_tol:
            break
        world.step(1)
        extra += 1
    t = (steps + extra) * dt
    world.clock.advance(t, what)
    err = float(np.abs(robot.joint_positions(CHAIN) - q1).max())
    return err < cfg.track_tol, t


#: links checked for collisions at a planned grasp or place configuration
HAND_LINKS = ("gripper_link", "r_gripper_finger_link", "l_gripper_finger_link", "wrist_roll_link",
              "wrist_flex_link", "forearm_roll_link")


#: every arm link below the shoulder: a stow lowers the elbow and upper arm beside the robot
ARM_LINKS = (*HAND_LINKS, "elbow_flex_link", "upperarm_roll_link", "shoulder_lift_link")


def collides(world: World, q: np.ndarray, ignore: set[int], opening: float | None = None,
             margin: float = 0.003, links: tuple[str, ...] = HAND_LINKS) -> bool:
    """Whether the ``links`` (default the hand and forearm) at chain values ``q`` [8] (fingers
    at ``opening``) would touch any object or wall other than the bodies in ``ignore``. The
    joints are set for the query only and restored at once (no physics step happens in
    between)."""
    robot, cid = world.robot, world.client.id
    names = list(CHAIN) + (list(FINGER_JOINTS) if opening is not None else [])
    idx = [robot.joints[n].index for n in names]
    saved = p.getJointStates(robot.body, idx, physicsClientId=cid)
    values = list(q) + ([opening / 2, opening / 2] if opening is not None else [])
    for i, v in zip(idx, values, strict=True):
        p.resetJointState(robot.body, i, float(v), physicsClientId=cid)
    link_ids = [robot.link_index(n) for n in links]
    others = [uid for uid in world.bodies.values() if uid not in ignore] + list(world.walls)
    hit = any(p.getClosestPoints(robot.body, uid, margin, linkIndexA=link, physicsClientId=cid)
              for uid in others for link in link_ids)
    for i, st in zip(idx, saved, strict=True):
        p.resetJointState(robot.body, i, st[0], st[1], physicsClientId=cid)
    return hit


def unstow(world: World) -> bool:
    """From the tuck or a side pose, raise the arm and bring it to :data:`HIGH` in front."""
    q = world.robot.joint_positions(CHAIN)
    if q[1] > 1.0:  # tucked or beside the robot
        return move_path(world, [np.array(HIGH_SIDE), np.array(HIGH)])[0]
    if q[1] < -1.0:  # stowed on the right
        return move_path(world, [np.array(HIGH_SIDE_RIGHT), np.array(HIGH)])[0]
    return True


def stow(world: World) -> bool:
    """Clear the camera's view: up to :data:`HIGH`, swing to the side, down to :data:`SIDE`,
    on the first route of :data:`srp_kb.sim.carry.STOW_ROUTES` that touches nothing
    (:func:`srp_kb.sim.carry.clear_stow`)."""
    from srp_kb.sim.carry import clear_stow

    return move_path(world, clear_stow(world))[0]


def to_carry(world: World) -> bool:
    """Bring the arm to :data:`CARRY` (through :data:`HIGH` when it is tucked)."""
    unstow(world)
    return move_chain(world, np.array(CARRY))[0]


def move_gripper(world: World, opening: float, force: float | None = None, max_time: float = 1.5,
                 contact_body: int | None = None) -> tuple[bool, float]:
    """Drive the fingers to ``opening`` (stepping, clock advanced). With ``contact_body`` stop as
    soon as both finger links touch that body and returns whether they did."""
    robot = world.robot
    dt = world.client.time_step
    robot.set_gripper(opening, force=force)
    steps = 0
    touched = False
    still = 0
    last = robot.gripper_opening()
    while steps * dt < max_time:
        world.step(1)
        steps += 1
        now = robot.gripper_opening()
        if contact_body is not None and all(
            p.getContactPoints(robot.body, contact_body, linkIndexA=f, physicsClientId=world.client.id)
            for f in robot.finger_links
        ):
            touched = True
            still = still + 1 if abs(now - last) < 1e-4 else 0
            if still >= 5:
                break
        elif abs(now - opening) < 2e-3:
            break
        last = now
    t = steps * dt
    world.clock.advance(t, "gripper")
    return touched if contact_body is not None else abs(robot.gripper_opening() - opening) < 5e-3, t
