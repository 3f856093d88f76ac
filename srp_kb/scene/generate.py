"""Random tabletop tasks: a goal scene and a start scene over one object set (seeded).

Scenes no one here wrote, in the file format of CONTRACT section 1 (documents for
:func:`srp_kb.scene.loader.scene_from_dict`, or YAML files), for property tests and
``srp bench tray --generated N``. Each draw (a numpy generator; same seed, same task):

- a table of random length (``table_length``) and depth, at a random spot and yaw; its
  local x runs along its length and the robot works at its -y long edge (objects are
  drawn within ``band`` of that edge so that the arm reaches them from there);
- the robot pose given (standing ``standoff`` off the working edge, anywhere along it) or
  absent (the loader's default stand), with probability ``robot_given``;
- one tray with a random rim height (``rim``), a plate and a container (bowl or mug) each
  with probability 0.7, and small objects up to ``objects`` movable ones in all;
- the goal and the start are two arrangements of the same objects: each object draws a
  supporter among those its class can rest on (a cup on the plate: stacking; a spoon or a
  coke in the bowl: containers; the default mug is too narrow for a spoon; the goal
  favours the tray, the plate and the containers, the start the table), and a spot on it; some milk and shampoo boxes
  lie on their side; some pairs are drawn next to each other (near pairs).

Gaps between objects on one supporter are either at most ``near_max`` (near) or at least
``far_min`` (not near), never in between, so that a few millimetres of perception error
cannot flip a near relation; every footprint stays ``gap_min`` from the others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from srp_kb.errors import SceneError
from srp_kb.scene.catalog import get_catalog

#: class -> the supporter kinds it may rest on (plate/bowl/mug only when present)
SUPPORTS = {
    "Plate": ("table", "tray"), "Bowl": ("table", "tray"), "Mug": ("table", "tray"),
    "Cup": ("table", "tray", "plate"), "Coke": ("table", "tray", "bowl"), "Sprite": ("table", "tray"),
    "Spoon": ("table", "tray", "bowl"), "Fork": ("table", "tray"), "Knife": ("table", "tray"),
    "TVRemote": ("table", "tray"), "Milk": ("table", "tray"), "Shampoo": ("table", "tray"),
    "Loofah": ("table", "tray"),
}
SMALL = ("Cup", "Coke", "Sprite", "Spoon", "Fork", "Knife", "TVRemote", "Milk", "Shampoo", "Loofah")
LYING = ("Milk", "Shampoo")
#: preference weights of the supporter kinds in a goal and in a start
GOAL_WEIGHT = {"table": 1.0, "tray": 2.0, "plate": 4.0, "bowl": 4.0, "mug": 4.0}
START_WEIGHT = {"table": 4.0, "tray": 1.0, "plate": 1.0, "bowl": 1.0, "mug": 1.0}


@dataclass(frozen=True)
class GeneratorConfig:
    """Ranges of the drawn tasks (m, rad)."""

    table_length: tuple[float, float] = (1.0, 1.8)
    table_depth: tuple[float, float] = (0.7, 0.9)
    table_spot: float = 1.0
    band: float = 0.42
    edge_margin: float = 0.04
    robot_given: float = 0.5
    standoff: float = 0.45
    rim: tuple[float, float] = (0.02, 0.06)
    tray_size: tuple[tuple[float, float], tuple[float, float]] = ((0.36, 0.5), (0.28, 0.36))
    objects: tuple[int, int] = (4, 8)
    lying: float = 0.4
    near_pair: float = 0.4
    gap_min: float = 0.02
    near_max: float = 0.06
    far_min: float = 0.15
    attempts: int = 60


def _rect_gap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    """Gap between two axis-aligned rectangles (u, v, half_u, half_v); <= 0 when they overlap."""
    du = abs(a[0] - b[0]) - a[2] - b[2]
    dv = abs(a[1] - b[1]) - a[3] - b[3]
    if du > 0 and dv > 0:
        return math.hypot(du, dv)
    return max(du, dv)


class _Arranger:
    """Draws one arrangement (goal or start) of a fixed object set."""

    def __init__(self, rng: np.random.Generator, cfg: GeneratorConfig, table: dict[str, Any],
                 tray: dict[str, Any], objects: list[tuple[str, str]], weights: dict[str, float]) -> None:
        self.rng, self.cfg, self.table, self.tray = rng, cfg, table, tray
        self.objects, self.weights = objects, weights
        self.cat = get_catalog()

    def _spot(self, rects: list[tuple[float, float, float, float]], half: tuple[float, float],
              area: tuple[float, float, float, float], near: tuple[float, float, float, float] | None,
              ) -> tuple[float, float] | None:
        """A spot for a rectangle of ``half`` sizes in ``area`` (u0, u1, v0, v1) keeping the
        gap rules; next to ``near`` when given."""
        cfg = self.cfg
        for _ in range(cfg.attempts):
            if near is not None:
                side = self.rng.integers(4)
                g = self.rng.uniform(cfg.gap_min + 0.005, cfg.near_max - 0.005)
                off = self.rng.uniform(-0.5, 0.5)
                if side < 2:
                    u = near[0] + (1 if side == 0 else -1) * (near[2] + half[0] + g)
                    v = near[1] + off * (near[3] + half[1])
                else:
                    v = near[1] + (1 if side == 2 else -1) * (near[3] + half[1] + g)
                    u = near[0] + off * (near[2] + half[0])
            else:
                u = self.rng.uniform(area[0] + half[0], area[1] - half[0]) if area[1] - area[0] > 2 * half[0] else None
                v = self.rng.uniform(area[2] + half[1], area[3] - half[1]) if area[3] - area[2] > 2 * half[1] else None
                if u is None or v is None:
                    return None
            if not (area[0] + half[0] <= u <= area[1] - half[0] and area[2] + half[1] <= v <= area[3] - half[1]):
                continue
            me = (u, v, half[0], half[1])
            gaps = [_rect_gap(me, r) for r in rects]
            if all(g >= cfg.far_min or cfg.gap_min <= g <= cfg.near_max for g in gaps):
                return float(u), float(v)
        return None

    def draw(self) -> list[dict[str, Any]] | None:
        """The object entries of one arrangement (None when a draw did not fit)."""
        cfg, rng = self.cfg, self.rng
        L, D = self.table["size"][:2]
        table_area = (-L / 2 + cfg.edge_margin, L / 2 - cfg.edge_margin, -D / 2 + cfg.edge_margin,
                      -D / 2 + cfg.band)
        tsx, tsy = self.tray["size"][:2]
        tray_area = (-tsx / 2 + 0.015, tsx / 2 - 0.015, -tsy / 2 + 0.015, tsy / 2 - 0.015)
        rects: dict[str, list[tuple[float, float, float, float]]] = {"table": [], "tray": []}
        spot = self._spot([], (tsx / 2, tsy / 2), table_area, None)
        if spot is None:
            return None
        rects["table"].append((*spot, tsx / 2, tsy / 2))
        out = [{"id": "tray", "class": "Tray", "on": "table", "at": [round(spot[0], 4), round(spot[1], 4)],
                "size": self.tray["size"]}]
        present = {c for _, c in self.objects}
        used: set[str] = set()
        ids = {c.lower(): i for i, c in self.objects}
        last: dict[str, tuple[float, float, float, float]] = {}
        order = sorted(self.objects, key=lambda o: 0 if o[1] in ("Plate", "Bowl", "Mug") else 1)
        for oid, cls in order:
            kinds = [k for k in SUPPORTS[cls] if k in ("table", "tray") or
                     (k.capitalize() in present and k not in used)]
            w = np.array([self.weights[k] for k in kinds])
            kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
            if kind in ("plate", "bowl", "mug"):
                used.add(kind)
                out.append({"id": oid, "class": cls, ("on" if kind == "plate" else "in"): ids[kind]})
                continue
            size = self.cat.get(cls).size
            lying = cls in LYING and kind == "table" and rng.random() < cfg.lying
            turn = bool(rng.random() < 0.5) and kind == "table" and not lying and cls not in ("Plate", "Mug")
            hx, hy = (size[0] / 2, size[2] / 2) if lying else (size[0] / 2, size[1] / 2)
            if turn:
                hx, hy = hy, hx
            near = last.get(kind) if rng.random() < cfg.near_pair else None
            sp = self._spot(rects[kind], (hx + 0.003, hy + 0.003), table_area if kind == "table" else tray_area, near)
            if sp is None:
                return None
            rects[kind].append((*sp, hx, hy))
            last[kind] = (*sp, hx, hy)
            if lying:
                out.append({"id": oid, "class": cls, "pose": self._lying_pose(sp, size)})
            elif turn:
                out.append({"id": oid, "class": cls, "pose": self._turned_pose(sp)})
            else:
                out.append({"id": oid, "class": cls, "on": kind, "at": [round(sp[0], 4), round(sp[1], 4)]})
        return out

    def _world(self, u: float, v: float) -> tuple[float, float]:
        x, y, yaw = self.table["pose"][0], self.table["pose"][1], self.table["pose"][5]
        c, s = math.cos(yaw), math.sin(yaw)
        return x + c * u - s * v, y + s * u + c * v

    def _lying_pose(self, sp: tuple[float, float], size: tuple[float, float, float]) -> list[float]:
        """On its side on the table: roll a quarter turn (its y extent is now its height)."""
        # the frame (its bottom face's centre) lies sz/2 off the footprint's centre, towards +v
        x, y = self._world(sp[0], sp[1] + size[2] / 2)
        z = self.table["size"][2] + size[1] / 2
        return [round(x, 4), round(y, 4), round(z, 5), round(math.pi / 2, 7), 0.0, round(self.table["pose"][5], 7)]

    def _turned_pose(self, sp: tuple[float, float]) -> list[float]:
        """Upright on the table, a quarter turn about z from the table's yaw."""
        x, y = self._world(*sp)
        z = self.table["size"][2]
        return [round(x, 4), round(y, 4), round(z, 5), 0.0, 0.0, round(self.table["pose"][5] + math.pi / 2, 7)]


def _doc(name: str, table: dict[str, Any], robot: list[float] | None, objects: list[dict[str, Any]]) -> dict[str, Any]:
    doc: dict[str, Any] = {"srp_scene": 1, "name": name, "kind": "tabletop",
                           "objects": [{"id": "table", "class": "Table", "pose": table["pose"], "size": table["size"]},
                                       *objects]}
    if robot is not None:
        doc["robot"] = {"pose": robot}
    return doc


def generate_task(rng: np.random.Generator, name: str = "gen", config: GeneratorConfig | None = None,
                  ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(goal document, start document) of one random task; checked by the loader.

    :raises SceneError: when no valid pair was drawn in ``config.attempts`` tries.
    """
    from srp_kb.scene.graph import scene_graph
    from srp_kb.scene.loader import scene_from_dict

    cfg = config or GeneratorConfig()
    for _ in range(cfg.attempts):
        L = float(rng.uniform(*cfg.table_length))
        D = float(rng.uniform(*cfg.table_depth))
        yaw = float(rng.uniform(-math.pi, math.pi))
        tx, ty = (float(v) for v in rng.uniform(-cfg.table_spot, cfg.table_spot, 2))
        table = {"pose": [round(tx, 4), round(ty, 4), 0.0, 0.0, 0.0, round(yaw, 6)], "size": [round(L, 3), round(D, 3), 0.74]}
        tray = {"size": [round(float(rng.uniform(*cfg.tray_size[0])), 3), round(float(rng.uniform(*cfg.tray_size[1])), 3),
                         round(float(rng.uniform(*cfg.rim)), 4)]}
        robot = None
        if rng.random() < cfg.robot_given:
            u = float(rng.uniform(-L / 2 + 0.3, L / 2 - 0.3))
            c, s = math.cos(yaw), math.sin(yaw)
            v = -D / 2 - cfg.standoff
            robot = [round(tx + c * u - s * v, 4), round(ty + s * u + c * v, 4), round(math.remainder(yaw + math.pi / 2, 2 * math.pi), 6)]
        n = int(rng.integers(cfg.objects[0], cfg.objects[1] + 1))
        classes: list[str] = []
        for extra in ("Plate", "Bowl" if rng.random() < 0.6 else "Mug"):
            if rng.random() < 0.7 and len(classes) < n - 2:
                classes.append(extra)
        while len(classes) < n:
            classes.append(str(rng.choice(SMALL)))
        counts: dict[str, int] = {}
        objects = []
        for c in classes:
            counts[c] = counts.get(c, 0) + 1
            objects.append((f"{c.lower()}_{counts[c]}" if classes.count(c) > 1 else c.lower(), c))
        # containers and the plate are referred to by kind: one of each at most
        goal_objs = _Arranger(rng, cfg, table, tray, objects, GOAL_WEIGHT).draw()
        start_objs = _Arranger(rng, cfg, table, tray, objects, START_WEIGHT).draw()
        if goal_objs is None or start_objs is None:
            continue
        goal, start = _doc(f"{name}_goal", table, robot, goal_objs), _doc(f"{name}_start", table, robot, start_objs)
        try:
            g, s = scene_graph(scene_from_dict(goal)), scene_graph(scene_from_dict(start))
        except SceneError:
            continue
        if g.relations != s.relations:
            return goal, start
    raise SceneError(f"no valid task drawn in {cfg.attempts} attempts")


def write_task(folder: Path, index: int, seed: int, config: GeneratorConfig | None = None) -> tuple[Path, Path]:
    """Draw task ``index`` of seed ``seed`` and write ``goal_<index>.yaml`` and
    ``start_<index>.yaml`` into ``folder``."""
    from ruamel.yaml import YAML

    rng = np.random.default_rng([seed, index])
    goal, start = generate_task(rng, f"gen{index}", config)
    yaml = YAML(typ="safe", pure=True)
    yaml.default_flow_style = None
    folder.mkdir(parents=True, exist_ok=True)
    paths = folder / f"goal_{index}.yaml", folder / f"start_{index}.yaml"
    for path, doc in zip(paths, (goal, start), strict=True):
        with path.open("w", encoding="utf-8") as fh:
            yaml.dump(doc, fh)
    return paths
