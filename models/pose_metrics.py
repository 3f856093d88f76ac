"""Object models for pose estimation and pose error that ignores symmetry (seed 3.6.1).

An object is correctly localised when its translation error is within delta-t and its
rotation error within delta-theta (figure 3.7).  Translation error is the distance between
the centres of the estimated and true bounding boxes (independent of which face the frame
sits on).  Rotation error is the geodesic angle |log(R_est^T R_true)|, minimised over the
shape's symmetries: "For rotationally symmetric objects, the rotation error about the
symmetric axis is ignored" (3.6.1) -- for catalog symmetry "z" only the angle between the
z axes counts (and a plain cylinder is also symmetric end over end); a plain box is
symmetric under half turns about its three axes, which no depth image can tell apart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

Pose6 = tuple[float, float, float, float, float, float]
Size3 = tuple[float, float, float]


@dataclass(frozen=True)
class ObjectModel:
    """What DIGEST and the baselines know of a class: its shape's parts at a size."""

    cls: str
    shape: str
    size: Size3
    symmetry: str | None
    parts: tuple


@lru_cache(maxsize=256)
def object_model(cls: str, size: Size3 | None = None) -> ObjectModel:
    """The catalog model of ``cls`` (default size when ``size`` is None)."""
    from srp_kb.scene.catalog import get_catalog

    info = get_catalog().get(cls)
    sz = tuple(float(v) for v in (size or info.size))
    parts = tuple(get_catalog().shape_parts(cls, sz))
    return ObjectModel(cls, info.shape, sz, info.symmetry, parts)


def centre_of(pose: Sequence[float], size: Sequence[float]) -> np.ndarray:
    """World position [3] of the bounding-box centre of an object at scene pose ``pose``."""
    rot = Rotation.from_euler("xyz", pose[3:6])
    return np.asarray(pose[:3], dtype=float) + rot.apply([0.0, 0.0, float(size[2]) / 2.0])


def _symmetries(shape: str, symmetry: str | None) -> list[np.ndarray]:
    eye = np.eye(3)
    flips = [eye, np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    if symmetry == "z":
        return [eye, flips[1]] if shape == "cylinder" else [eye]
    return flips if shape == "box" else [eye]


def rotation_error_deg(est: Sequence[float], true: Sequence[float], shape: str, symmetry: str | None) -> float:
    """Rotation error in degrees, ignoring the symmetries of the shape (module docstring)."""
    Re = Rotation.from_euler("xyz", est[3:6]).as_matrix()
    Rt = Rotation.from_euler("xyz", true[3:6]).as_matrix()
    best = math.pi
    for S in _symmetries(shape, symmetry):
        Rs = Rt @ S
        if symmetry == "z":
            cos = float(np.clip(Re[:, 2] @ Rs[:, 2], -1.0, 1.0))
            best = min(best, math.acos(cos))
        else:
            cos = float(np.clip((np.trace(Re.T @ Rs) - 1.0) / 2.0, -1.0, 1.0))
            best = min(best, math.acos(cos))
    return math.degrees(best)


def translation_error(est: Sequence[float], true: Sequence[float], size: Sequence[float]) -> float:
    """Distance (m) between the estimated and the true bounding-box centres."""
    return float(np.linalg.norm(centre_of(est, size) - centre_of(true, size)))


def pose_errors(est: Sequence[float], true: Sequence[float], model: ObjectModel) -> tuple[float, float]:
    """(translation error m, rotation error deg) of one estimate."""
    return translation_error(est, true, model.size), rotation_error_deg(est, true, model.shape, model.symmetry)


def accuracy(errors: Sequence[tuple[float, float]], dt: float, dtheta_deg: float, total: int | None = None) -> float:
    """Fraction of objects with translation error <= dt and rotation error <= dtheta
    (figure 3.7); ``total`` counts missed objects (no estimate) as wrong."""
    n = len(errors) if total is None else total
    if n == 0:
        return 0.0
    ok = sum(1 for t, r in errors if t <= dt and r <= dtheta_deg)
    return ok / n
