"""A pybullet world built from a :class:`~srp_kb.scene.model.Scene`: floor, walls, furniture,
objects and the Fetch; ground truth read back from the physics.

Tabletop scenes: the table (and everything in the file) at its world pose, the robot at
``scene.robot`` or (0, 0, 0). Building scenes add walls (2 m high, 0.1 m thick) along
``scene.walls``. Furniture (landmark classes) is static; other objects are dynamic with the
catalog's mass. :meth:`World.settle` steps the physics until the scene is at rest;
:meth:`World.from_scene` then compares the settled world with the file
(:attr:`World.settle_warnings`): every object that moved more than ``moved_tol`` and every
relation that the settling added or removed is named.
"""

from __future__ import annotations

import colorsys
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.graph import ObjectState, SceneGraph, compute_scene_graph
from srp_kb.sim.bodies import Material, create_body, create_box, scene_pose
from srp_kb.sim.client import SimClient
from srp_kb.sim.clock import SimClock
from srp_kb.sim.faults import FaultInjection
from srp_kb.sim.fetch import Fetch

if TYPE_CHECKING:
    from srp_kb.scene.model import Scene


@dataclass(frozen=True)
class WorldConfig:
    """Physical settings of a world."""

    wall_height: float = 2.0
    wall_thickness: float = 0.1
    floor_half: float = 50.0
    object_friction: float = 0.9
    furniture_friction: float = 0.8
    #: settled when every dynamic body is below these speeds (m/s, rad/s) ...
    rest_linear: float = 0.004
    rest_angular: float = 0.03
    #: ... for this many consecutive steps
    rest_steps: int = 12
    settle_max_steps: int = 1200
    #: an object the settling moved further than this is named in a warning (m)
    moved_tol: float = 0.01
    #: objects at rest sleep (Bullet deactivation: no contact solving until something active
    #: touches them); a table of resting objects steps about 4x faster
    sleeping: bool = True


def class_colour(cls: str) -> tuple[float, float, float, float]:
    """A stable, distinct colour per class name."""
    h = int(hashlib.md5(cls.encode()).hexdigest()[:6], 16) / 0xFFFFFF
    r, g, b = colorsys.hsv_to_rgb(h, 0.55, 0.85)
    return (r, g, b, 1.0)


class World:
    """The simulated world: ``client``, ``robot`` (Fetch), ``scene``, ``clock``, ``bodies``
    (scene object id -> pybullet uid), ``rng`` (seeded), ``faults``."""

    def __init__(self, scene: Scene, *, gui: bool = False, seed: int = 0,
                 faults: FaultInjection | None = None, config: WorldConfig | None = None) -> None:
        self.config = config or WorldConfig()
        self.scene = scene
        self.catalog = get_catalog()
        self.client = SimClient(gui=gui)
        self.clock = SimClock()
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.faults = faults or FaultInjection()
        self.bodies: dict[str, int] = {}
        self.static_ids: set[str] = set()
        self.sizes: dict[str, tuple[float, float, float]] = {}
        self.classes: dict[str, str] = {}
        self.walls: list[int] = []
        self.held: str | None = None
        self.grasp_constraint: int | None = None
        #: bodies whose collisions with the finger pads are off since a release (srp_kb.sim.release)
        self.released_apart: set[int] = set()
        self.primitives_done = 0
        self.grasps = 0
        #: what the settling of :meth:`from_scene` changed (empty: the world is the file)
        self.settle_warnings: list[str] = []
        self.settled_moved: dict[str, float] = {}
        self.file_graph: SceneGraph | None = None
        self.settled_graph: SceneGraph | None = None
        self._closers: list[Callable[[], None]] = []
        try:
            self._build()
        except Exception:
            self.client.close()
            raise

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_scene(cls, scene: Scene, *, gui: bool = False, seed: int = 0, settle: bool = True,
                   faults: FaultInjection | None = None, config: WorldConfig | None = None) -> World:
        """Build the world of ``scene`` and (by default) let physics settle it."""
        world = cls(scene, gui=gui, seed=seed, faults=faults, config=config)
        if settle:
            world.settle()
            world._compare_with_file()
        return world

    def _compare_with_file(self) -> None:
        """Fill :attr:`settle_warnings` (objects moved beyond ``moved_tol``, relations changed)."""
        self.file_graph = compute_scene_graph(
            [ObjectState(o.id, o.cls, o.pose, o.size) for o in self.scene.objects], self.scene.kind,
            list(self.scene.rooms or []))
        settled = self.settled_graph = self.scene_graph()
        for st in self.object_states():
            d = float(np.linalg.norm(np.subtract(st.pose[:3], self.scene.object(st.id).pose[:3])))
            if d > self.config.moved_tol:
                self.settled_moved[st.id] = d
                self.settle_warnings.append(f"settling moved '{st.id}' by {d * 100:.1f} cm")
        before, after = set(self.file_graph.relations), set(settled.relations)
        for r in sorted(before - after):
            self.settle_warnings.append(f"after settling {r[0]}({r[1]}, {r[2]}) no longer holds")
        for r in sorted(after - before):
            self.settle_warnings.append(f"after settling {r[0]}({r[1]}, {r[2]}) holds (not in the file)")

    def settled_differs(self) -> bool:
        """Whether the settled graph's relations differ from the file's."""
        return (self.file_graph is not None and self.settled_graph is not None
                and self.file_graph.relations != self.settled_graph.relations)

    def _build(self) -> None:
        cid, cfg = self.client.id, self.config
        fh = cfg.floor_half
        self.floor = create_box(cid, (fh, fh, 0.05), (0.0, 0.0, -0.05), rgba=(0.82, 0.80, 0.76, 1.0))
        p.changeDynamics(self.floor, -1, lateralFriction=0.8, physicsClientId=cid)
        for wall in getattr(self.scene, "walls", None) or []:
            (x0, y0), (x1, y1) = wall.start, wall.end
            length = math.hypot(x1 - x0, y1 - y0)
            if length < 1e-6:
                continue
            uid = create_box(
                cid, (length / 2 + cfg.wall_thickness / 2, cfg.wall_thickness / 2, cfg.wall_height / 2),
                ((x0 + x1) / 2, (y0 + y1) / 2, cfg.wall_height / 2), yaw=math.atan2(y1 - y0, x1 - x0),
                rgba=(0.93, 0.93, 0.90, 1.0),
            )
            self.walls.append(uid)
        for obj in self.scene.objects:
            info = self.catalog.get(obj.cls)
            size = tuple(float(v) for v in obj.size)
            static = bool(info.is_landmark)
            mat = Material(
                lateral_friction=cfg.furniture_friction if static else cfg.object_friction,
                rgba=class_colour(obj.cls),
            )
            parts = self.catalog.shape_parts(obj.cls, size)
            uid = create_body(cid, parts, size, tuple(obj.pose), 0.0 if static else float(info.mass), mat)
            self.bodies[obj.id] = uid
            self.sizes[obj.id] = size
            self.classes[obj.id] = obj.cls
            if static:
                self.static_ids.add(obj.id)
            elif cfg.sleeping:
                p.changeDynamics(uid, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=cid)
        self._uid_to_id = {uid: oid for oid, uid in self.bodies.items()}
        # the loader gives a tabletop scene without robot: its default stand (srp_kb.scene.robot_pose)
        robot = self.scene.robot if self.scene.robot is not None else (0.0, 0.0, 0.0)
        self.robot = Fetch(self.client, tuple(float(v) for v in robot))
        # the base is kinematic: its wheels and casters need no contact with the floor
        for link in range(-1, p.getNumJoints(self.robot.body, physicsClientId=cid)):
            p.setCollisionFilterPair(self.robot.body, self.floor, link, -1, 0, physicsClientId=cid)

    # -- ground truth ------------------------------------------------------------------------
    def pose_of(self, obj_id: str) -> tuple[float, float, float, float, float, float]:
        """Scene pose (bottom-face centre, x y z roll pitch yaw) of one object now."""
        pos, quat = p.getBasePositionAndOrientation(self.bodies[obj_id], physicsClientId=self.client.id)
        return scene_pose(pos, quat, self.sizes[obj_id])

    def object_states(self) -> list[ObjectState]:
        """Ground truth of every scene object from the pybullet poses, in scene order."""
        return [ObjectState(id=o.id, cls=o.cls, pose=self.pose_of(o.id), size=self.sizes[o.id])
                for o in self.scene.objects]

    def scene_graph(self) -> SceneGraph:
        """The ground-truth scene graph (CONTRACT section 2) of the current poses."""
        return compute_scene_graph(self.object_states(), self.scene.kind, list(self.scene.rooms or []))

    def current_scene(self) -> Scene:
        """The scene with every object at its current simulated pose."""
        return self.scene.with_poses({s.id: s.pose for s in self.object_states()})

    def id_of_body(self, uid: int) -> str | None:
        """Scene object id of a pybullet body (None for the robot, floor, walls)."""
        return self._uid_to_id.get(int(uid))

    def wake(self, obj_id: str) -> None:
        """Wake a resting (sleeping) object before moving it other than by contact."""
        p.changeDynamics(self.bodies[obj_id], -1, activationState=p.ACTIVATION_STATE_WAKE_UP,
                         physicsClientId=self.client.id)

    def dynamic_ids(self) -> list[str]:
        return [oid for oid in self.bodies if oid not in self.static_ids]

    # -- physics -----------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps (the caller advances the clock)."""
        cid = self.client.id
        for _ in range(n):
            p.stepSimulation(physicsClientId=cid)

    def speeds(self) -> tuple[float, float]:
        """Largest linear and angular speed over the dynamic objects."""
        lin, ang = 0.0, 0.0
        for oid in self.dynamic_ids():
            v, w = p.getBaseVelocity(self.bodies[oid], physicsClientId=self.client.id)
            lin = max(lin, float(np.linalg.norm(v)))
            ang = max(ang, float(np.linalg.norm(w)))
        return lin, ang

    def settle(self, max_steps: int | None = None) -> int:
        """Step until every dynamic object is at rest (bounded); returns the steps taken."""
        cfg = self.config
        limit = cfg.settle_max_steps if max_steps is None else max_steps
        calm = 0
        steps = 0
        while steps < limit:
            self.step(1)
            steps += 1
            lin, ang = self.speeds()
            calm = calm + 1 if (lin < cfg.rest_linear and ang < cfg.rest_angular) else 0
            if calm >= cfg.rest_steps:
                break
        return steps

    # -- lifetime ----------------------------------------------------------------------------
    def on_close(self, fn: Callable[[], None]) -> None:
        """Register a clean-up (e.g. the IK solver's shadow client) run by :meth:`close`."""
        self._closers.append(fn)

    def close(self) -> None:
        while self._closers:
            self._closers.pop()()
        self.client.close()

    def __enter__(self) -> World:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
