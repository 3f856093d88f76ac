"""Where the search loop acts and senses: the pybullet Fetch, or a fast geometric stand-in.

:class:`SimSearchEnv` drives the pybullet world: ``navigate_to`` (A*, 1 m/s, 1.7 rad/s),
``look_at`` (head pan / tilt), ``Camera.capture`` and the simulated ``Detector`` — all on the
world's SimClock. :class:`GeometricSearchEnv` keeps the same detector noise model
(``Detector.sample``: true-positive rate by distance, range and visibility, false positives,
look-alike confusions, box jitter) but computes what the camera sees from the scene geometry
(projected bounding boxes, the wall grid for occlusion) instead of rendering, and times
travel with the same speed limits over the grid's shortest path; the search benchmark uses it
to run its hundreds of trials on two CPU cores, and says so.

Both return a :class:`models.slim.SlimObservation` (detections turned into world bearings and
ranges) and the raw detections (whose ``truth`` says whether the target really is there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from models.search_map import SearchMap
from models.slim import SeenDetection, SlimObservation
from srp_kb.scene.catalog import Catalog
from srp_kb.scene.model import Scene
from srp_kb.sim.camera import Intrinsics, look_at_matrix, project
from srp_kb.sim.detector import Detection, Detector, DetectorConfig, VisibleObject

CAMERA_HEIGHT = 1.43  # m, the Fetch head camera with the torso raised (the search posture)
SEARCH_TORSO = 0.386  # m, torso lift while searching: look down into open boxes from higher up
TORSO_SPEED = 0.1  # m/s
OBSERVATION_TIME = 0.5  # s per frame (the camera's observation time)
HEAD_SPEED = 1.0  # rad/s, head pan / tilt
V_MAX, W_MAX = 1.0, 1.7  # m/s, rad/s (seed 5.6)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def to_seen(det: Detection, intr: Intrinsics, T: np.ndarray, range_m: float | None) -> SeenDetection:
    """A detection's box as a world-frame bearing interval (columns u0, u1 through the optical centre)."""
    rays = np.array([[(u - intr.cx) / intr.fx, 0.0, 1.0] for u in (det.box[0], det.box[2])])
    world = rays @ T[:3, :3].T
    b = np.arctan2(world[:, 1], world[:, 0])
    lo, hi = float(b[1]), float(b[0])  # image u grows to the right = clockwise from above
    return SeenDetection(det.label, lo, lo + abs(_wrap(hi - lo)), range_m)


@dataclass
class StepReport:
    observation: SlimObservation
    detections: list[Detection]


class GeometricSearchEnv:
    """The world as scene geometry: ground-truth object positions, the wall grid, the detector."""

    def __init__(self, scene: Scene, catalog: Catalog, smap: SearchMap, seed: int = 0,
                 detector: DetectorConfig | None = None, width: int = 320, height: int = 240,
                 grid: Any = None) -> None:
        from srp_kb.tasks.search_setup import free_space_grid, free_space_of

        self.scene = scene
        self.catalog = catalog
        #: the one free-space model (the navigator's grid), shared with view selection
        self.grid = grid if grid is not None else free_space_grid(scene, catalog)
        self.map = smap if smap.nav is not None else smap.with_free_space(free_space_of(self.grid))
        smap = self.map
        self.detector = Detector(detector or DetectorConfig(), catalog, seed)
        self.intr = Intrinsics.from_fov(width, height, 60.0)
        self.rng = np.random.default_rng(seed + 7919)
        x, y, yaw = scene.robot or (1.0, 1.0, 0.0)
        self.pose = (*smap.nearest_free((x, y)), yaw)
        self.t = 0.0
        self.path_m = 0.0
        objs = [o for o in scene.objects]
        self.ids = [o.id for o in objs]
        self.cls = [o.cls for o in objs]
        self.centre = np.array([[o.pose[0], o.pose[1], o.pose[2] + o.size[2] / 2] for o in objs])
        self.sizes = np.array([o.size for o in objs])
        self.yaw = np.array([o.pose[5] for o in objs])
        self.inside = np.array([o.in_ is not None for o in objs])
        # open containers: (rim height, the container's smaller half extent) of what lies in one
        self.rim = np.full((len(objs), 2), np.nan)
        for k, o in enumerate(objs):
            box = scene.object(o.in_) if o.in_ is not None and o.in_ in scene.ids() else None
            if box is not None and catalog.get(box.cls).shape == "open_box":
                self.rim[k] = (box.pose[2] + box.size[2], min(box.size[0], box.size[1]) / 2)
        self.t += SEARCH_TORSO / TORSO_SPEED  # raise the torso once, as the sim env does

    def _visible_share(self, i: int, cam: np.ndarray) -> float:
        """Visible fraction of object i: over an open box's rim from the camera's height (the
        sight line grazing the near wall), else 0.7 inside a container, 1 in the open."""
        if not self.inside[i]:
            return 1.0
        rim, w = self.rim[i]
        if not np.isfinite(rim):
            return 0.7
        z0 = self.centre[i, 2] - self.sizes[i, 2] / 2
        z1 = z0 + self.sizes[i, 2]
        d = float(np.linalg.norm(self.centre[i, :2] - cam[:2]))
        slope = max(cam[2] - rim, 1e-3) / max(d - w, 1e-3)
        lowest = rim - slope * w  # the lowest point of the object over the rim
        # + 0.2: the top face, seen from above (matches the pybullet mask within ~0.15)
        return float(np.clip(0.2 + (z1 - lowest) / max(z1 - z0, 1e-6), 0.0, 1.0))

    def robot_pose(self) -> tuple[float, float, float]:
        return self.pose

    def move_to(self, x: float, y: float, yaw: float, d_nav: float) -> bool:
        """Travel to (x, y, yaw) as ``navigate_to`` would on the same grid: fail (the clock
        unchanged) when the goal is not free or not connected to the robot's free region; else
        turn, drive the grid's shortest path, turn (clock: 1 m/s, 1.7 rad/s)."""
        x0, y0, yaw0 = self.pose
        goal = torch.tensor([[x, y]], dtype=torch.float32)
        if not self.grid.free(x, y):
            return False
        d_nav = float(self.map.lookup(self.map.distance_field((x0, y0), exact=True), goal)[0])
        if not math.isfinite(d_nav):
            return False
        heading = math.atan2(y - y0, x - x0) if math.hypot(x - x0, y - y0) > 1e-3 else yaw0
        turns = abs(_wrap(heading - yaw0)) + abs(_wrap(yaw - heading))
        self.t += d_nav / V_MAX + turns / W_MAX
        self.path_m += d_nav
        self.pose = (x, y, yaw)
        return True

    def _T(self, target: tuple[float, float, float]) -> np.ndarray:
        x, y, _ = self.pose
        return look_at_matrix(np.array([x, y, CAMERA_HEIGHT]), np.asarray(target, dtype=float))

    def observe(self, target: tuple[float, float, float]) -> StepReport:
        """Point the head at ``target``, take one frame, run the detector's noise model."""
        x, y, yaw = self.pose
        pan = abs(_wrap(math.atan2(target[1] - y, target[0] - x) - yaw))
        self.t += min(pan, math.pi) / HEAD_SPEED * 0.5 + OBSERVATION_TIME
        T = self._T(target)
        cam = T[:3, 3]
        vis: list[VisibleObject] = []
        W, H = self.intr.width, self.intr.height
        d_all = np.linalg.norm(self.centre - cam, axis=1)
        near = np.nonzero(d_all < 6.0)[0]
        if near.size:
            blocked = self._blocked(cam, near)
            for k, i in enumerate(near.tolist()):
                if blocked[k]:
                    continue
                corners = self._corners(i)
                pc = (corners - T[:3, 3]) @ T[:3, :3]
                if (pc[:, 2] <= 0.05).all():
                    continue
                uv = project(corners[pc[:, 2] > 0.05], self.intr, T)
                u0, v0 = np.clip(uv.min(0), 0, [W, H])
                u1, v1 = np.clip(uv.max(0), 0, [W, H])
                if u1 - u0 < 1 or v1 - v0 < 1:
                    continue
                info = self.catalog.get(self.cls[i])
                pixels = int((u1 - u0) * (v1 - v0) * (0.45 if info.shape in ("table", "desk") else 0.8))
                visible = self._visible_share(i, cam)
                vis.append(VisibleObject(self.ids[i], self.cls[i], info.size_class, (u0, v0, u1, v1),
                                         pixels, visible, float(d_all[i])))
        dets = self.detector.sample(vis, self.intr)
        seen = []
        for d in dets:
            rng = None
            if d.truth is not None:
                i = self.ids.index(d.truth)
                rng = float(np.linalg.norm(self.centre[i, :2] - cam[:2])) + float(self.rng.normal(0, 0.08))
            else:
                rng = float(self.rng.uniform(0.5, 4.0))
            seen.append(to_seen(d, self.intr, T, rng))
        yaw_cam = math.atan2(target[1] - y, target[0] - x)
        return StepReport(SlimObservation((x, y), yaw_cam, math.radians(60.0), tuple(seen)), dets)

    def _corners(self, i: int) -> np.ndarray:
        sx, sy, sz = self.sizes[i]
        c, s = math.cos(self.yaw[i]), math.sin(self.yaw[i])
        xs = np.array([-1, 1, 1, -1, -1, 1, 1, -1]) * sx / 2
        ys = np.array([-1, -1, 1, 1, -1, -1, 1, 1]) * sy / 2
        zs = np.array([0, 0, 0, 0, 1, 1, 1, 1]) * sz
        base = self.centre[i] - np.array([0, 0, sz / 2])
        return np.stack([base[0] + c * xs - s * ys, base[1] + s * xs + c * ys, base[2] + zs], axis=1)

    def _blocked(self, cam: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Whether the sight line from ``cam`` [3] to each object ``idx`` [K] is cut (by the
        walls here; a subclass may add occluders) -> bool [K]."""
        p = torch.from_numpy(self.centre[idx, :2]).float()
        c = torch.from_numpy(np.asarray(cam[:2])).float()
        vis = self.map.visible(c, 0.0, 2 * math.pi + 0.1, p, torch.full((p.shape[0],), 1e3))
        return (~vis).numpy()

    def close(self) -> None:
        return None


class SimSearchEnv:
    """The pybullet Fetch: navigate_to, look_at, the head camera and the simulated detector."""

    def __init__(self, world: Any, catalog: Catalog, seed: int = 0, width: int = 320, height: int = 240) -> None:
        from srp_kb.sim.camera import Camera
        from srp_kb.tasks.search_setup import free_space_grid

        self.world = world
        self.catalog = catalog
        self.camera = Camera(world, width, height, 60.0)
        self.detector = Detector(DetectorConfig(), catalog, seed)
        #: the one free-space model of this world: navigation and view selection share it
        self.grid = free_space_grid(world.scene, catalog)
        self.path_m = 0.0
        # the search posture: torso up, so the head camera looks down into open boxes
        world.robot.reset_joints({"torso_lift_joint": SEARCH_TORSO})
        world.clock.advance(SEARCH_TORSO / TORSO_SPEED, "torso")

    @property
    def t(self) -> float:
        return float(self.world.clock.t)

    def robot_pose(self) -> tuple[float, float, float]:
        x, y, yaw = self.world.robot.base_pose()
        return float(x), float(y), float(yaw)

    def move_to(self, x: float, y: float, yaw: float, d_nav: float) -> bool:
        from srp_kb.sim.navigation import navigate_to

        x0, y0, _ = self.robot_pose()
        res = navigate_to(self.world, (x, y, yaw), self.grid)
        x1, y1, _ = self.robot_pose()
        self.path_m += float(getattr(res, "path_m", 0.0)) or math.hypot(x1 - x0, y1 - y0)
        return bool(res.ok)

    def observe(self, target: tuple[float, float, float]) -> StepReport:
        from srp_kb.sim.camera import backproject
        from srp_kb.sim.navigation import look_at

        look_at(self.world, target)
        frame = self.camera.capture()
        dets = self.detector.detect(frame, self.world)
        T = frame.T_world_cam
        cam = T[:3, 3]
        seen = []
        for d in dets:
            u0, v0, u1, v1 = (int(v) for v in d.box)
            patch = frame.depth[v0:max(v1, v0 + 1), u0:max(u1, u0 + 1)]
            finite = patch[np.isfinite(patch)]
            rng = None
            if finite.size:
                depth = np.full_like(frame.depth, np.inf)
                uc, vc = (u0 + u1) // 2, (v0 + v1) // 2
                depth[min(vc, depth.shape[0] - 1), min(uc, depth.shape[1] - 1)] = float(np.median(finite))
                pts = backproject(depth, frame.intrinsics, T)
                if len(pts):
                    rng = float(np.linalg.norm(pts[0, :2] - cam[:2]))
            seen.append(to_seen(d, frame.intrinsics, T, rng))
        axis = T[:3, 2]
        yaw_cam = math.atan2(axis[1], axis[0])
        return StepReport(SlimObservation((float(cam[0]), float(cam[1])), yaw_cam, math.radians(60.0), tuple(seen)), dets)

    def close(self) -> None:
        self.world.close()
