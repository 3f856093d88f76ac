"""The body the gripper acts on: the simulator's side of the perception seam.

The robot's plan names the objects by the ids its perception gave them (the manifest's ids,
same-class objects named by the robot's own convention, :mod:`srp_kb.tasks.perception_naming`);
pybullet needs a body to grasp.  A real gripper closes on whatever is at the spot the robot
believes the object to be, so the binding is physics, not perception: each perceived object
binds to the body *of its class* whose true pose (bottom-face centre) lies nearest its
perceived pose, one-to-one per class (the assignment of least summed distance), and to no
body when none lies within ``BindConfig.max_distance`` -- a grasp at an empty spot, which
then fails like any failed action (``do`` re-perceives and replans).  The object in the
gripper binds to the held body (the hand holds what it holds); landmarks (furniture) are
mapped, so they bind to themselves.

This module reads the simulator's ground truth by design; nothing in perception or planning
imports it (``srp_kb.tasks.srp`` fills ``Perception.to_world`` with it for execution only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the prefix of a perceived id that binds to no body (``unbound(id)``)
UNBOUND = "unbound:"


@dataclass(frozen=True)
class BindConfig:
    """How far from its perceived pose a body may lie and still be the one grasped (m)."""

    max_distance: float = 0.15


def unbound(obj_id: str) -> str:
    """The world id of a perceived object no body lies near (no body has it)."""
    return f"{UNBOUND}{obj_id}"


def is_unbound(world_id: str) -> bool:
    return world_id.startswith(UNBOUND)


def bind(world: Any, perceived: Sequence[Any], held: str | None = None,
         config: BindConfig = BindConfig()) -> dict[str, str]:
    """Perceived id -> simulator body id for every perceived object (module docstring):
    ``perceived`` are ObjectStates in the robot's ids, ``held`` the robot's id of the object
    in its gripper (bound to ``world.held``)."""
    from scipy.optimize import linear_sum_assignment

    cat = world.catalog
    truth = {s.id: s for s in world.object_states()}
    out: dict[str, str] = {}
    taken: set[str] = set()
    if held is not None and world.held is not None:
        out[held] = world.held
        taken.add(world.held)
    rest = [o for o in perceived if o.id not in out]
    for o in rest:
        if cat.get(o.cls).is_landmark and o.id in truth:
            out[o.id] = o.id
            taken.add(o.id)
    for cls in sorted({o.cls for o in rest if o.id not in out}):
        mine = [o for o in rest if o.cls == cls and o.id not in out]
        bodies = [s for s in truth.values() if s.cls == cls and s.id not in taken]
        for o in mine:
            out[o.id] = unbound(o.id)
        if not bodies:
            continue
        pa = np.array([o.pose[:3] for o in mine], dtype=float)
        pb = np.array([s.pose[:3] for s in bodies], dtype=float)
        dist = np.linalg.norm(pa[:, None] - pb[None], axis=-1)
        cost = np.where(dist <= config.max_distance, dist, 1e6)
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols, strict=True):
            if dist[r, c] <= config.max_distance:
                out[mine[r].id] = bodies[c].id
    return out
