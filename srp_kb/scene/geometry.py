"""Oriented-box geometry of scene objects: rotations, corners, footprints, heights, contact.

Poses are x y z roll pitch yaw (extrinsic XYZ, ``Rotation.from_euler("xyz", ...)``) of the
frame at the centre of the bottom face of the bounding box; boxes span
``[-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz]`` in that frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from srp_kb.scene.shapes import Part

_UNIT = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)])


def rotation(pose: Sequence[float]) -> np.ndarray:
    """The 3x3 world rotation of ``pose``: Rz(yaw) Ry(pitch) Rx(roll).

    Equal to ``Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()`` (extrinsic
    XYZ), written out because it is called in tight loops.
    """
    cr, sr = math.cos(pose[3]), math.sin(pose[3])
    cp, sp = math.cos(pose[4]), math.sin(pose[4])
    cy, sy = math.cos(pose[5]), math.sin(pose[5])
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rotation_scipy(pose: Sequence[float]) -> np.ndarray:
    """The same rotation through scipy (a reference for tests)."""
    from scipy.spatial.transform import (
        Rotation,  # not at the top: scipy.spatial costs ~1 s to import
    )

    return Rotation.from_euler("xyz", [pose[3], pose[4], pose[5]]).as_matrix()


def obb_corners(pose: Sequence[float], size: Sequence[float]) -> np.ndarray:
    """The 8 world corners of the bounding box, shape [8, 3]."""
    local = _UNIT * np.asarray(size, dtype=float)
    return local @ rotation(pose).T + np.asarray(pose[:3], dtype=float)


def footprint(pose: Sequence[float], size: Sequence[float]) -> Polygon:
    """The box's projection on the ground plane (a convex polygon; lying objects work)."""
    return footprint_of_corners(obb_corners(pose, size))


def footprint_of_corners(corners: np.ndarray) -> Polygon:
    """The ground-plane convex hull of box corners [8, 3]."""
    hull = shapely.convex_hull(shapely.multipoints(corners[:, :2]))
    if not isinstance(hull, Polygon):  # degenerate (zero-size) box: a tiny square
        return hull.buffer(1e-6, cap_style="square")
    return hull


def z_range(pose: Sequence[float], size: Sequence[float]) -> tuple[float, float]:
    """(bottom, top) world heights of the oriented box."""
    z = obb_corners(pose, size)[:, 2]
    return float(z.min()), float(z.max())


def world_point(pose: Sequence[float], local_xyz: Sequence[float]) -> np.ndarray:
    """A point given in the object frame, in world coordinates, shape [3]."""
    return rotation(pose) @ np.asarray(local_xyz, dtype=float) + np.asarray(pose[:3], dtype=float)


def part_boxes(pose: Sequence[float], parts: Sequence[Part]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """World oriented boxes (centre [3], axes [3, 3] as columns, half extents [3]) of parts.

    Cylinders are taken as their bounding boxes (conservative for contact tests).
    """
    r_obj = rotation(pose)
    origin = np.asarray(pose[:3], dtype=float)
    boxes = []
    for part in parts:
        c, s = np.cos(part.yaw), np.sin(part.yaw)
        r_part = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        boxes.append((r_obj @ np.asarray(part.centre) + origin, r_obj @ r_part,
                      np.asarray(part.half_extents, dtype=float)))
    return boxes


def penetration_depth(a: tuple[np.ndarray, np.ndarray, np.ndarray],
                      b: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    """Depth of overlap of two oriented boxes by the separating-axis test (<= 0: apart).

    The smallest overlap of the projections on the 15 candidate axes (3 + 3 face normals,
    9 edge cross products), which is the translation needed to separate them along that axis.
    """
    ca, ra, ha = a
    cb, rb, hb = b
    cross = np.cross(ra.T[:, None, :], rb.T[None, :, :]).reshape(9, 3)
    norm = np.sqrt((cross * cross).sum(axis=1))
    keep = norm > 1e-9
    ax = np.concatenate([ra.T, rb.T, cross[keep] / norm[keep, None]])  # [K, 3]
    d = np.abs(ax @ (cb - ca))
    rad_a = np.abs(ax @ ra) @ ha
    rad_b = np.abs(ax @ rb) @ hb
    return float(np.min(rad_a + rad_b - d))
