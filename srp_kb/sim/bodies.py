"""pybullet bodies from the catalog's primitive parts (``srp_kb.scene.catalog.shape_parts``).

Every object is one rigid compound built from exactly the parts the DIGEST depth renderer
uses: boxes, z-axis cylinders and spheres given in the object frame (the centre of the
bottom face of the bounding box). Containers are open at the top because their parts are
(a tray is a base and four rims, a box a floor and four walls, ...). The pybullet base
frame is put at the centre of the bounding box, which is also the centre of mass, so
``body position = pose position + R(pose) @ (0, 0, sz / 2)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

Pose6 = tuple[float, float, float, float, float, float]
Size3 = tuple[float, float, float]


@dataclass(frozen=True)
class BodyPart:
    """One primitive in the object frame: ``kind`` "box" | "cylinder" | "sphere"; ``dims`` =
    half extents (box), (radius, height) (cylinder), (radius,) (sphere); ``centre`` xyz."""

    kind: str
    dims: tuple[float, ...]
    centre: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Material:
    """Contact and colour settings of one body."""

    lateral_friction: float = 0.9
    spinning_friction: float = 0.002
    rolling_friction: float = 0.0005
    restitution: float = 0.0
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)


def _vec(part: Any, *names: str) -> np.ndarray | None:
    for name in names:
        value = getattr(part, name, None)
        if value is None and isinstance(part, dict):
            value = part.get(name)
        if value is not None:
            return np.asarray(value, dtype=float).reshape(-1)
    return None


def normalise_parts(parts: Sequence[Any]) -> list[BodyPart]:
    """Catalog parts (:class:`srp_kb.scene.shapes.Part`: ``kind``, ``centre``, ``half_extents``,
    ``yaw``; cylinders also ``radius`` and ``height``, spheres ``radius``) as :class:`BodyPart`."""
    out: list[BodyPart] = []
    for part in parts:
        kind = str(getattr(part, "kind", None) or (part.get("kind") if isinstance(part, dict) else ""))
        centre = _vec(part, "centre", "center", "position")
        if centre is None:
            raise ValueError(f"part {part!r} has no centre")
        quat = (0.0, 0.0, 0.0, 1.0)
        rpy = _vec(part, "rpy")
        yaw = _vec(part, "yaw")
        if rpy is not None:
            quat = tuple(Rotation.from_euler("xyz", rpy).as_quat())
        elif yaw is not None and abs(float(yaw[0])) > 0.0:
            quat = tuple(Rotation.from_euler("z", float(yaw[0])).as_quat())
        if kind == "box":
            half = _vec(part, "half_extents", "half_extent")
            if half is None:
                full = _vec(part, "size", "extents")
                if full is None:
                    raise ValueError(f"box part {part!r} has no extents")
                half = full / 2.0
            dims = tuple(float(v) for v in half)
        elif kind == "cylinder":
            radius = float(_vec(part, "radius")[0])
            height = _vec(part, "height", "length")
            h = float(height[0]) if height is not None else 2.0 * float(_vec(part, "half_height")[0])
            dims = (radius, h)
        elif kind == "sphere":
            dims = (float(_vec(part, "radius")[0]),)
        else:
            raise ValueError(f"unknown part kind {kind!r}")
        out.append(BodyPart(kind, dims, (float(centre[0]), float(centre[1]), float(centre[2])), quat))
    return out


def centre_offset(size: Size3) -> np.ndarray:
    """Object frame (bottom-face centre) -> body frame (box centre), in the object frame."""
    return np.array([0.0, 0.0, size[2] / 2.0])


def body_position(pose: Pose6, size: Size3) -> tuple[np.ndarray, np.ndarray]:
    """pybullet base position and quaternion (xyzw) of a body with scene pose ``pose``."""
    rot = Rotation.from_euler("xyz", pose[3:6])
    pos = np.asarray(pose[:3], dtype=float) + rot.apply(centre_offset(size))
    return pos, rot.as_quat()


def scene_pose(position: Sequence[float], quat: Sequence[float], size: Size3) -> Pose6:
    """Inverse of :func:`body_position`: the scene pose (x y z roll pitch yaw) of a body."""
    rot = Rotation.from_quat(np.asarray(quat, dtype=float))
    origin = np.asarray(position, dtype=float) - rot.apply(centre_offset(size))
    r, pt, y = rot.as_euler("xyz")
    return (float(origin[0]), float(origin[1]), float(origin[2]), float(r), float(pt), float(y))


def _shape_args(parts: list[BodyPart], size: Size3) -> dict[str, list]:
    off = centre_offset(size)
    args: dict[str, list] = {k: [] for k in ("shapeTypes", "radii", "halfExtents", "lengths", "pos", "orn")}
    for part in parts:
        if part.kind == "box":
            args["shapeTypes"].append(p.GEOM_BOX)
            args["halfExtents"].append(list(part.dims))
            args["radii"].append(0.0)
            args["lengths"].append(0.0)
        elif part.kind == "cylinder":
            args["shapeTypes"].append(p.GEOM_CYLINDER)
            args["halfExtents"].append([0.0, 0.0, 0.0])
            args["radii"].append(part.dims[0])
            args["lengths"].append(part.dims[1])
        else:
            args["shapeTypes"].append(p.GEOM_SPHERE)
            args["halfExtents"].append([0.0, 0.0, 0.0])
            args["radii"].append(part.dims[0])
            args["lengths"].append(0.0)
        args["pos"].append(list(np.asarray(part.centre) - off))
        args["orn"].append(list(part.quat))
    return args


def create_body(
    client_id: int,
    parts: Sequence[Any],
    size: Size3,
    pose: Pose6,
    mass: float,
    material: Material | None = None,
) -> int:
    """One rigid compound body for ``parts`` at scene pose ``pose``; ``mass`` 0 makes it static."""
    mat = material or Material()
    bparts = normalise_parts(parts)
    if not bparts:
        raise ValueError("an object needs at least one part")
    a = _shape_args(bparts, size)
    col = p.createCollisionShapeArray(
        shapeTypes=a["shapeTypes"], radii=a["radii"], halfExtents=a["halfExtents"], lengths=a["lengths"],
        collisionFramePositions=a["pos"], collisionFrameOrientations=a["orn"], physicsClientId=client_id,
    )
    vis = p.createVisualShapeArray(
        shapeTypes=a["shapeTypes"], radii=a["radii"], halfExtents=a["halfExtents"], lengths=a["lengths"],
        visualFramePositions=a["pos"], visualFrameOrientations=a["orn"],
        rgbaColors=[list(mat.rgba)] * len(bparts), physicsClientId=client_id,
    )
    pos, quat = body_position(pose, size)
    uid = p.createMultiBody(
        baseMass=mass, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
        basePosition=pos.tolist(), baseOrientation=quat.tolist(), physicsClientId=client_id,
    )
    p.changeDynamics(
        uid, -1, lateralFriction=mat.lateral_friction, spinningFriction=mat.spinning_friction,
        rollingFriction=mat.rolling_friction, restitution=mat.restitution, physicsClientId=client_id,
    )
    if mass > 0:
        # a box inertia of the bounding box (the compound's own estimate is cruder)
        sx, sy, sz = size
        inertia = (mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12, mass * (sx**2 + sy**2) / 12)
        p.changeDynamics(uid, -1, localInertiaDiagonal=inertia, linearDamping=0.04, angularDamping=0.04,
                         physicsClientId=client_id)
    return uid


def create_box(client_id: int, half_extents: Sequence[float], position: Sequence[float], yaw: float = 0.0,
               rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0), mass: float = 0.0) -> int:
    """A plain box (walls, floor)."""
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half_extents), physicsClientId=client_id)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=list(rgba),
                              physicsClientId=client_id)
    return p.createMultiBody(
        baseMass=mass, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
        basePosition=list(position), baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw)),
        physicsClientId=client_id,
    )
