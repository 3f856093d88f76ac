"""A small pybullet world for the camera, detector and navigation tests.

It has the parts of ``srp_kb.sim.world.World`` those modules read (client, robot, clock,
scene with walls and rooms, bodies, object_states, id_of_body), built directly from boxes
so that the tests know the geometry exactly.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from types import SimpleNamespace

import pybullet as p
import pytest

from srp_kb.sim.client import SimClient
from srp_kb.sim.clock import SimClock
from srp_kb.sim.fetch import Fetch


@dataclass(frozen=True)
class BoxState:
    id: str
    cls: str
    pose: tuple[float, float, float, float, float, float]
    size: tuple[float, float, float]


@dataclass
class BoxWorld:
    client: SimClient
    robot: Fetch
    clock: SimClock
    scene: SimpleNamespace
    bodies: dict[str, int] = field(default_factory=dict)
    states: dict[str, BoxState] = field(default_factory=dict)

    def add_box(self, oid: str, cls: str, xyz: tuple[float, float, float], size: tuple[float, float, float],
                yaw: float = 0.0, rgba: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)) -> int:
        """A static box with its bottom-face centre at ``xyz``."""
        cid = self.client.id
        half = [s / 2 for s in size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=cid)
        uid = p.createMultiBody(0, col, vis, basePosition=[xyz[0], xyz[1], xyz[2] + size[2] / 2],
                                baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)
        self.bodies[oid] = uid
        self.states[oid] = BoxState(oid, cls, (*xyz, 0.0, 0.0, yaw), size)
        return uid

    def add_wall(self, a: tuple[float, float], b: tuple[float, float], height: float = 1.0) -> None:
        import math

        cid = self.client.id
        length = math.dist(a, b) + 0.10
        half = [length / 2, 0.05, height / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=(0.7, 0.7, 0.7, 1), physicsClientId=cid)
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        p.createMultiBody(0, col, vis, basePosition=[(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, height / 2],
                          baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)
        self.scene.walls.append(SimpleNamespace(start=a, end=b))

    def object_states(self) -> list[BoxState]:
        return list(self.states.values())

    def id_of_body(self, uid: int) -> str | None:
        return next((k for k, v in self.bodies.items() if v == uid), None)


class FakeCatalog:
    """The few classes the tests use, with the fields the detector reads."""

    def __init__(self) -> None:
        def info(name: str, size_class: str, landmark: bool = False) -> SimpleNamespace:
            return SimpleNamespace(name=name, size_class=size_class, shape="box", is_landmark=landmark)

        self.classes = {
            "Coke": info("Coke", "small"), "Sprite": info("Sprite", "small"), "Cup": info("Cup", "small"),
            "Milk": info("Milk", "small"), "Shampoo": info("Shampoo", "small"),
            "Table": info("Table", "mid", True), "Sofa": info("Sofa", "large", True),
        }
        self.object_classes = sorted(self.classes)

    def get(self, name: str) -> SimpleNamespace:
        return self.classes[name]


def make_box_world(robot_xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> BoxWorld:
    client = SimClient()
    cid = client.id
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    p.createMultiBody(0, plane, physicsClientId=cid)
    robot = Fetch(client, robot_xy_yaw)
    scene = SimpleNamespace(walls=[], rooms=[], objects=[], kind="building", name="boxes")
    return BoxWorld(client, robot, SimClock(), scene)


@pytest.fixture
def box_world() -> Iterator[BoxWorld]:
    world = make_box_world()
    yield world
    world.client.close()


@pytest.fixture
def fake_catalog() -> FakeCatalog:
    return FakeCatalog()
