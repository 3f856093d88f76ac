"""Seeded RGB-D mapping sequences for ``srp bench mapping`` (after seed 4.6's 20 sequences).

A sequence is a scene (one or two tables on the floor with 3 to 6 objects of one theme:
breakfast, snacks, tableware, bathroom, office) and a camera path (an arc at Fetch head
height around the tables, looking at their centres). :func:`make_sequence` is a pure
function of its seed. Three named cases reproduce the confusions of seed figure 4.4: see
:data:`CASES` (the benchmark runner perturbs the detector as each case says).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from srp_kb.scene.loader import scene_from_dict
from srp_kb.scene.model import Scene

#: object themes; classes that co-occur (the category context CT-Map can use)
THEMES: dict[str, tuple[str, ...]] = {
    "breakfast": ("Milk", "Cereal", "Bowl", "Cup", "Plate", "Coke"),
    "snacks": ("Pringles", "Popcorn", "CrackerBox", "Coke", "Sprite", "Milk"),
    "tableware": ("Bowl", "Cup", "Mug", "Plate", "Fork", "Knife"),
    "bathroom": ("Shampoo", "Loofah", "Loofah", "Shampoo", "Basket"),
    "office": ("Laptop", "DVD", "TVRemote", "Mug", "CoffeeMachine"),
}
SUPPORTS = ("Table", "CoffeeTable", "Desk", "Counter")


@dataclass(frozen=True)
class CameraPose:
    """A free camera: eye position and the point it looks at (world frame, metres)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]


@dataclass
class MappingSequence:
    """One mapping sequence: a scene, a camera path, and (for named cases) a perturbation."""

    name: str
    scene: Scene
    path: list[CameraPose]
    case: str | None = None
    #: case parameters, read by the benchmark runner
    params: dict[str, object] = field(default_factory=dict)


def _placements(rng: np.random.Generator, n: int, size: tuple[float, float]) -> list[tuple[float, float]]:
    """``n`` well-separated offsets on a table top of ``size`` (x, y), object frame."""
    hx, hy = 0.5 * size[0] - 0.12, 0.5 * size[1] - 0.1
    pts: list[tuple[float, float]] = []
    for _ in range(400):
        if len(pts) == n:
            break
        q = (float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)))
        if all(math.hypot(q[0] - a, q[1] - b) > 0.2 for a, b in pts):
            pts.append(q)
    return pts


def _arc(centre: tuple[float, float], radius: float, start: float, sweep: float, frames: int,
         height: float, look_z: float) -> list[CameraPose]:
    out = []
    for k in range(frames):
        a = start + sweep * k / max(frames - 1, 1)
        eye = (centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), height)
        out.append(CameraPose(eye, (centre[0], centre[1], look_z)))
    return out


def _scene(name: str, tables: list[dict], objects: list[dict]) -> Scene:
    doc = {"srp_scene": 1, "name": name, "kind": "tabletop", "objects": tables + objects,
           "robot": {"pose": [-6.0, -6.0, 0.0]}}
    return scene_from_dict(doc, f"<{name}>")


def make_sequence(seed: int, frames: int = 24) -> MappingSequence:
    """A random sequence: ``seed`` fixes the tables, the objects and the camera path."""
    rng = np.random.default_rng(seed)
    n_tables = 1 if rng.random() < 0.6 else 2
    tables, objects, centres = [], [], []
    for t in range(n_tables):
        cls = SUPPORTS[int(rng.integers(len(SUPPORTS)))] if t else "Table"
        x, y = 0.0, 1.6 * t
        tables.append({"id": f"support_{t}", "class": cls, "pose": [x, y, 0.0, 0.0, 0.0, float(rng.uniform(-0.2, 0.2))]})
        centres.append((x, y))
        theme = list(THEMES)[int(rng.integers(len(THEMES)))]
        pool = list(THEMES[theme])
        n = int(rng.integers(3, 6))
        picks = [pool[int(i)] for i in rng.choice(len(pool), size=min(n, len(pool)), replace=False)]
        size = {"Table": (1.2, 0.8), "CoffeeTable": (1.0, 0.6), "Desk": (1.4, 0.7), "Counter": (1.8, 0.6)}[cls]
        for k, (c, at) in enumerate(zip(picks, _placements(rng, len(picks), size), strict=False)):
            objects.append({"id": f"{c.lower()}_{t}_{k}", "class": c, "on": f"support_{t}", "at": list(at)})
    # an arc around each table in turn (frames split between them), at Fetch head height
    path: list[CameraPose] = []
    for t, (cx, cy) in enumerate(centres):
        n = frames // len(centres) + (frames % len(centres) if t == 0 else 0)
        radius = float(rng.uniform(1.5, 1.9))
        start = float(rng.uniform(-2.4, -0.7)) + (math.pi if t else 0.0)
        path += _arc((cx, cy), radius, start, float(rng.uniform(0.9, 1.4)), n, float(rng.uniform(1.2, 1.45)), 0.7)
    return MappingSequence(f"seq_{seed}", _scene(f"seq_{seed}", tables, objects), path)


def _case_scene(name: str, objs: list[tuple[str, str, tuple[float, float]]]) -> Scene:
    tables = [{"id": "table", "class": "Table", "pose": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}]
    objects = [{"id": oid, "class": c, "on": "table", "at": list(at)} for oid, c, at in objs]
    return _scene(name, tables, objects)


def case_bowl(frames: int = 24) -> MappingSequence:
    """Fig. 4.4 row 1: the detector calls the bowl a loofah in most frames where it sees it."""
    scene = _case_scene("case_bowl", [("bowl", "Bowl", (0.0, 0.1)), ("cup", "Cup", (-0.3, -0.15)),
                                       ("plate", "Plate", (0.3, -0.1)), ("milk", "Milk", (-0.35, 0.2))])
    path = _arc((0.0, 0.0), 1.8, -2.0, 1.1, frames, 1.3, 0.7)
    return MappingSequence("case_bowl", scene, path, "bowl", {"object": "bowl", "as": "Loofah", "rate": 0.45, "score": 0.55})


def case_shampoo(frames: int = 24) -> MappingSequence:
    """Fig. 4.4 row 2: the shampoo is always scored as milk first, shampoo second; the
    geometry cannot tell them apart, its bathroom neighbours can."""
    scene = _case_scene("case_shampoo", [("shampoo", "Shampoo", (0.0, 0.05)), ("loofah_a", "Loofah", (-0.3, -0.1)),
                                          ("loofah_b", "Loofah", (0.3, 0.15)), ("basket", "Basket", (0.25, -0.2))])
    path = _arc((0.0, 0.0), 1.8, -2.0, 1.1, frames, 1.3, 0.7)
    return MappingSequence("case_shampoo", scene, path, "shampoo", {"object": "shampoo", "as": "Milk", "rate": 1.0, "score": 0.5, "true_score": 0.3})


def case_table(frames: int = 24) -> MappingSequence:
    """Fig. 4.4 row 3: a second pass over the scene in which the detector never fires on the
    table (a table cloth changed its look); the map keeps it from the first pass."""
    scene = _case_scene("case_table", [("cereal", "Cereal", (-0.2, 0.1)), ("bowl", "Bowl", (0.2, -0.1)),
                                        ("cup", "Cup", (0.35, 0.2))])
    first = _arc((0.0, 0.0), 1.9, -2.0, 1.0, frames // 2, 1.3, 0.6)
    second = _arc((0.0, 0.0), 1.9, -1.0, -1.0, frames // 2, 1.3, 0.6)
    return MappingSequence("case_table", scene, first + second, "table", {"object": "table", "miss_from": frames // 2})


#: the named cases of figure 4.4
CASES = {"bowl": case_bowl, "shampoo": case_shampoo, "table": case_table}


def benchmark_sequences(count: int, seed: int = 0, frames: int = 24) -> list[MappingSequence]:
    """``count`` random sequences from consecutive seeds after ``seed * 1000``, skipping the
    generated layouts the scene loader rejects (objects interpenetrating; ``--seed 1`` hit one)."""
    from srp_kb.errors import SrpError

    out: list[MappingSequence] = []
    for k in range(50 * count):
        if len(out) == count:
            break
        try:
            out.append(make_sequence(seed * 1000 + k, frames))
        except SrpError:
            continue
    return out
