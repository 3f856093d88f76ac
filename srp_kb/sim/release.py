"""Letting go of a placed object (seed 3.5.3: a place ends with the object resting where the
relation holds and the hand away from it).

On release the fingers open and the grasp constraint goes; a finger pad that stays pressed
on the object (the object settled against it on landing, the finger stopped short of its
opening) carries the object up by friction when the hand rises straight away, and drops it
somewhere else.  :func:`free_hand` checks the finger contacts with the released body after
the opening; while a finger still touches it, the hand moves sideways, a short straight
line along the contact normals (away from the object, the mean over the touching points of
the normal pointing from the object to the finger), then along the fingers' closing axis
and back along the approach, whichever line the IK reaches and the hand sweeps clear of the
other bodies, until no finger touches it.  Then the usual straight rise follows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

if TYPE_CHECKING:
    from srp_kb.sim.world import World


@dataclass(frozen=True)
class ReleaseConfig:
    """The sideways moves off a still-touching object (m): their lengths, tried in turn,
    and the contact distance that counts as touching."""

    shifts: tuple[float, ...] = (0.015, 0.03)
    touch: float = 0.001
    line_step: float = 0.01


def finger_contacts(world: World, uid: int, touch: float = ReleaseConfig.touch) -> list[tuple[int, np.ndarray]]:
    """(finger link, unit normal from the body towards the finger [3]) of every point where a
    finger pad lies within ``touch`` of body ``uid``."""
    robot, cid = world.robot, world.client.id
    out = []
    for f in robot.finger_links:
        for c in p.getClosestPoints(robot.body, uid, touch, linkIndexA=f, physicsClientId=cid):
            # contact normal on B (the body), pointing towards A (the finger)
            out.append((f, np.asarray(c[7], dtype=float)))
    return out


def _directions(world: World, contacts: list[tuple[int, np.ndarray]], quat: np.ndarray) -> list[np.ndarray]:
    """Horizontal unit directions to move the hand off the body: along the mean contact
    normal, then along the closing axis towards the touching finger's side, then back along
    the approach (towards the robot's base)."""
    out = []
    normal = np.mean([n for _, n in contacts], axis=0)
    normal[2] = 0.0
    if np.linalg.norm(normal) > 0.2:
        out.append(normal / np.linalg.norm(normal))
    closing = np.array(p.getMatrixFromQuaternion(quat.tolist())).reshape(3, 3)[:, 1]
    closing[2] = 0.0
    grip = np.asarray(world.robot.link_pose("gripper_link")[0], dtype=float)
    finger = np.asarray(p.getLinkState(world.robot.body, contacts[0][0], physicsClientId=world.client.id)[0])
    if np.linalg.norm(closing) > 1e-6:
        closing /= np.linalg.norm(closing)
        out.append(closing if float(np.dot(finger - grip, closing)) > 0 else -closing)
    x, y, _ = world.robot.base_pose()
    back = np.array([x - grip[0], y - grip[1], 0.0])
    if np.linalg.norm(back) > 1e-6:
        out.append(back / np.linalg.norm(back))
    return out


def free_hand(world: World, uid: int, quat: np.ndarray, opening: float,
              config: ReleaseConfig | None = None) -> bool:
    """Move the open hand sideways off body ``uid`` while a finger still touches it (module
    docstring); True when no finger touches it at the end (at once if none did)."""
    from srp_kb.sim.arm import CHAIN, collides, move_path
    from srp_kb.sim.place_motion import line_ik

    cfg = config or ReleaseConfig()
    contacts = finger_contacts(world, uid, cfg.touch)
    if not contacts:
        return True
    quat = np.asarray(quat, dtype=float)
    others = {uid}
    for d in _directions(world, contacts, quat):
        for dist in cfg.shifts:
            start = np.asarray(world.robot.link_pose("gripper_link")[0], dtype=float)
            path = line_ik(world, start, start + d * dist, quat, world.robot.joint_positions(CHAIN), cfg.line_step)
            # the hand may brush the released body (it moves away from it), nothing else
            if path is None or any(collides(world, q, others, opening) for q in path):
                continue
            move_path(world, path)
            contacts = finger_contacts(world, uid, cfg.touch)
            if not contacts:
                return True
            break
    return not contacts
