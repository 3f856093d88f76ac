"""The Fetch robot in pybullet, from the project's own primitive-geometry URDF (fetch.urdf).

The base is kinematic: it is loaded fixed and moved with ``set_base_pose`` (the navigation
code advances the clock for the travel). Every other joint is position-controlled with the
effort and velocity limits of the URDF; the two fingers are driven as one opening.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pybullet as p

from srp_kb.sim.client import SimClient

#: the seven arm joints, shoulder to wrist
ARM_JOINTS: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
FINGER_JOINTS: tuple[str, str] = ("r_gripper_finger_joint", "l_gripper_finger_joint")
FINGER_LINKS: tuple[str, str] = ("r_gripper_finger_link", "l_gripper_finger_link")
#: the vendor teleop tuck pose: torso 0.05, arm shoulder_pan ... wrist_roll
TUCK_ARM: tuple[float, ...] = (1.32, 1.40, -0.2, 1.72, 0.0, 1.66, 0.0)
TUCK_TORSO = 0.05
#: drive wheel radius minus axle height: the base origin rides this far above the floor
BASE_Z = 0.0603 - 0.055325
#: largest gripper opening (two fingers of 0.05 m travel each)
MAX_OPENING = 0.10
#: navigation limits of the seed's experiments (5.6)
BASE_SPEED = 1.0
BASE_TURN_RATE = 1.7


def urdf_path() -> Path:
    """Path of the shipped fetch.urdf (package data of srp_kb.sim)."""
    return Path(str(resources.files("srp_kb.sim").joinpath("fetch.urdf")))


@dataclass(frozen=True)
class JointInfo:
    """One joint of the model: pybullet index, type and limits from the URDF."""

    name: str
    index: int
    kind: int  # p.JOINT_REVOLUTE / p.JOINT_PRISMATIC / p.JOINT_FIXED
    lower: float
    upper: float
    effort: float
    velocity: float
    child_link: str

    @property
    def movable(self) -> bool:
        return self.kind != p.JOINT_FIXED

    @property
    def bounded(self) -> bool:
        return self.movable and self.upper > self.lower


class Fetch:
    """A Fetch loaded into a :class:`SimClient`.

    ``body`` is the pybullet uid; ``joints`` maps joint names to :class:`JointInfo`;
    link names map to the same indices (pybullet's link i is joint i's child).
    """

    def __init__(self, client: SimClient, base: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.client = client
        cid = client.id
        x, y, yaw = base
        self.body: int = p.loadURDF(
            str(urdf_path()),
            basePosition=(x, y, BASE_Z),
            baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            useFixedBase=True,
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        self.joints: dict[str, JointInfo] = {}
        self._links: dict[str, int] = {"base_link": -1}
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, j, physicsClientId=cid)
            ji = JointInfo(
                name=info[1].decode(),
                index=j,
                kind=info[2],
                lower=float(info[8]),
                upper=float(info[9]),
                effort=float(info[10]),
                velocity=float(info[11]),
                child_link=info[12].decode(),
            )
            self.joints[ji.name] = ji
            self._links[ji.child_link] = j
        # the URDF's joint damping (5 N m s/rad on the roll joints, 100 N s/m on the fingers) is
        # applied explicitly by pybullet and is unstable on those light links at 240 Hz; the
        # position motors damp the joints instead
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            p.changeDynamics(self.body, j, jointDamping=0.0, physicsClientId=cid)
        self.movable: list[JointInfo] = [j for j in self.joints.values() if j.movable]
        self.arm: list[JointInfo] = [self.joints[n] for n in ARM_JOINTS]
        self.torso: JointInfo = self.joints["torso_lift_joint"]
        self.gripper_link: int = self._links["gripper_link"]
        self.finger_links: tuple[int, int] = (self._links[FINGER_LINKS[0]], self._links[FINGER_LINKS[1]])
        self._targets: dict[str, float] = {}
        self.reset_joints(
            {"torso_lift_joint": TUCK_TORSO, **dict(zip(ARM_JOINTS, TUCK_ARM, strict=True))}
        )
        self.set_gripper(MAX_OPENING, instant=True)

    # -- names -------------------------------------------------------------------------------
    def joint_index(self, name: str) -> int:
        """pybullet index of a joint (or, for convenience, of a link) by name."""
        if name in self.joints:
            return self.joints[name].index
        if name in self._links:
            return self._links[name]
        from srp_kb.errors import UnknownNameError

        raise UnknownNameError("Fetch joint", name, list(self.joints) + list(self._links))

    def link_index(self, name: str) -> int:
        """pybullet link index by link name (-1 for base_link)."""
        if name not in self._links:
            from srp_kb.errors import UnknownNameError

            raise UnknownNameError("Fetch link", name, self._links)
        return self._links[name]

    # -- base --------------------------------------------------------------------------------
    def base_pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) of base_link in the world."""
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client.id)
        yaw = p.getEulerFromQuaternion(orn)[2]
        return float(pos[0]), float(pos[1]), float(yaw)

    def set_base_pose(self, x: float, y: float, yaw: float) -> None:
        """Move the kinematic base (the caller advances the clock for the travel)."""
        p.resetBasePositionAndOrientation(
            self.body, (x, y, BASE_Z), p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            physicsClientId=self.client.id,
        )

    # -- links -------------------------------------------------------------------------------
    def link_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World pose of a link's URDF frame: (position [3], quaternion xyzw [4])."""
        idx = self.link_index(name)
        if idx < 0:
            pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client.id)
            pos = (pos[0], pos[1], pos[2])
        else:
            st = p.getLinkState(self.body, idx, computeForwardKinematics=True, physicsClientId=self.client.id)
            pos, orn = st[4], st[5]
        return np.asarray(pos, dtype=float), np.asarray(orn, dtype=float)

    # -- joints ------------------------------------------------------------------------------
    def joint_positions(self, names: list[str] | tuple[str, ...] | None = None) -> np.ndarray:
        """Current positions of the named joints (all movable joints when None), shape [J]."""
        infos = self.movable if names is None else [self.joints[n] for n in names]
        states = p.getJointStates(self.body, [j.index for j in infos], physicsClientId=self.client.id)
        return np.array([s[0] for s in states], dtype=float)

    def clamp(self, name: str, value: float) -> float:
        j = self.joints[name]
        return min(max(float(value), j.lower), j.upper) if j.bounded else float(value)

    def reset_joints(self, values: dict[str, float]) -> None:
        """Set joint positions instantly (scene set-up only) and hold them with the motors."""
        for name, v in values.items():
            v = self.clamp(name, v)
            p.resetJointState(self.body, self.joints[name].index, v, 0.0, physicsClientId=self.client.id)
            self._targets[name] = v
        self.hold()

    def command(self, targets: dict[str, float], velocities: dict[str, float] | None = None) -> None:
        """Position-control targets for some joints (within limits); others keep theirs."""
        for name, v in targets.items():
            self._targets[name] = self.clamp(name, v)
        cid = self.client.id
        for name in targets:
            j = self.joints[name]
            kwargs = {"targetVelocity": velocities[name]} if velocities and name in velocities else {}
            p.setJointMotorControl2(
                self.body, j.index, p.POSITION_CONTROL, targetPosition=self._targets[name],
                force=j.effort, maxVelocity=j.velocity, positionGain=0.2, velocityGain=1.0,
                physicsClientId=cid, **kwargs,
            )

    def hold(self) -> None:
        """Hold every movable joint at its last target (current position if none)."""
        current = dict(zip([j.name for j in self.movable], self.joint_positions(), strict=True))
        targets = {j.name: self._targets.get(j.name, current[j.name]) for j in self.movable}
        self.command(targets)

    def targets(self) -> dict[str, float]:
        return dict(self._targets)

    # -- head and gripper --------------------------------------------------------------------
    def set_head(self, pan: float, tilt: float) -> None:
        """Point the head (instantly; look_at advances the clock for the motion)."""
        self.reset_joints({"head_pan_joint": pan, "head_tilt_joint": tilt})

    def set_gripper(self, opening: float, instant: bool = False, force: float | None = None) -> None:
        """Drive both fingers to one opening (m between the pads, 0 .. 0.10): each to opening/2."""
        half = float(np.clip(opening, 0.0, MAX_OPENING)) / 2.0
        values = {FINGER_JOINTS[0]: half, FINGER_JOINTS[1]: half}
        if instant:
            self.reset_joints(values)
            return
        for name, v in values.items():
            self._targets[name] = v
            j = self.joints[name]
            p.setJointMotorControl2(
                self.body, j.index, p.POSITION_CONTROL, targetPosition=v,
                force=j.effort if force is None else force, maxVelocity=j.velocity,
                physicsClientId=self.client.id,
            )

    def gripper_opening(self) -> float:
        """Current opening between the pads (sum of the two finger travels)."""
        return float(self.joint_positions(FINGER_JOINTS).sum())


def yaw_towards(frm: tuple[float, float], to: tuple[float, float]) -> float:
    """Heading (rad) from one point to another in the plane."""
    return math.atan2(to[1] - frm[1], to[0] - frm[0])
