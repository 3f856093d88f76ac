"""A seeded cluttered-scene dataset for 6-DoF pose estimation (seed 3.6.1.2).

Each scene is a table with 3 to 7 graspable objects dropped from above in random
orientations (upright, on a side, tilted) over a compact patch of the table, so that physics
settles them into arbitrary 6-DoF poses: lying objects, objects leaning on each other and
stacks (objects dropped onto earlier ones), seen by the Fetch head camera with mutual
occlusion.  Ground truth is the settled pybullet pose of every object.  Objects that roll
off the table are left out of the evaluation and of N_c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from srp_kb.scene.model import Scene, SceneObject

#: classes of the dataset: boxes and cylinders of the grocery / kitchen kind
CLUTTER_CLASSES = ("Coke", "Sprite", "Cup", "Pringles", "Milk", "Cereal", "CrackerBox", "Popcorn",
                   "Shampoo", "Loofah")
TABLE_POSE = (0.85, 0.0, 0.0, 0.0, 0.0, math.pi / 2)
TABLE_TOP = 0.74
#: the patch of the table the objects are dropped over (world x, y ranges)
PATCH = ((0.62, 0.92), (-0.22, 0.22))
LOOK_AT = (0.78, 0.0, 0.78)


@dataclass(frozen=True)
class ClutterSpec:
    min_objects: int = 3
    max_objects: int = 7
    #: probability that an object is dropped onto an earlier one (a stack)
    p_stack: float = 0.3
    #: probability that an object starts on a side rather than upright
    p_lying: float = 0.5


def clutter_scene(seed: int, spec: ClutterSpec = ClutterSpec()) -> Scene:
    """Scene ``clutter_<seed>``: a table and 3..7 objects above it, to be dropped by physics."""
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    rng = np.random.default_rng(seed)
    n = int(rng.integers(spec.min_objects, spec.max_objects + 1))
    table = cat.get("Table")
    objects = [SceneObject(id="table", cls="Table", pose=TABLE_POSE, size=table.size)]
    placed: list[tuple[float, float]] = []
    height = TABLE_TOP + 0.02
    counts: dict[str, int] = {}
    for _ in range(n):
        cls = str(rng.choice(CLUTTER_CLASSES))
        size = cat.get(cls).size
        counts[cls] = counts.get(cls, 0) + 1
        oid = f"{cls.lower()}_{counts[cls]}"
        if placed and rng.random() < spec.p_stack:
            x, y = placed[int(rng.integers(len(placed)))]
            x, y = x + rng.normal(0, 0.01), y + rng.normal(0, 0.01)
        else:
            x = float(rng.uniform(*PATCH[0]))
            y = float(rng.uniform(*PATCH[1]))
        roll = pitch = 0.0
        if rng.random() < spec.p_lying:
            if rng.random() < 0.5:
                roll = float(rng.choice([-1.0, 1.0])) * math.pi / 2
            else:
                pitch = float(rng.choice([-1.0, 1.0])) * math.pi / 2
        roll += float(rng.normal(0, 0.15))
        pitch += float(rng.normal(0, 0.15))
        yaw = float(rng.uniform(-math.pi, math.pi))
        # drop from above everything so far: the bounding sphere clears earlier objects
        radius = 0.5 * float(np.linalg.norm(size))
        z_centre = height + radius
        from scipy.spatial.transform import Rotation

        rot = Rotation.from_euler("xyz", (roll, pitch, yaw))
        origin = np.array([x, y, z_centre]) - rot.apply([0.0, 0.0, size[2] / 2.0])
        objects.append(SceneObject(id=oid, cls=cls, pose=(float(origin[0]), float(origin[1]), float(origin[2]),
                                                          roll, pitch, yaw), size=size))
        placed.append((x, y))
        height = z_centre + radius + 0.005
    return Scene(name=f"clutter_{seed}", kind="tabletop", objects=objects, robot=(0.0, 0.0, 0.0))


def on_table(pose: tuple[float, ...], size: tuple[float, float, float]) -> bool:
    """Whether a settled object stayed on the table (its centre above the top, over it)."""
    from models.pose_metrics import centre_of

    c = centre_of(pose, size)
    return bool(c[2] > TABLE_TOP - 0.01 and 0.45 < c[0] < 1.25 and abs(c[1]) < 0.6)
