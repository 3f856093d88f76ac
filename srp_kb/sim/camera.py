"""The Fetch head RGB-D camera in pybullet, and pinhole geometry.

The camera sits at ``head_camera_rgb_optical_frame`` (z forward, x right, y down; see
reference/fetch_kinematics.md section 5): 640 x 480 by default, a 60 degree horizontal
field of view and square pixels, so ``fx = fy = W / 2 / tan(hfov / 2)``. Pixel ``(u, v)``
is column ``u``, row ``v`` of the image arrays, with its centre at the integer coordinate;
the principal point is ``(W / 2, H / 2 - 1)``, where pybullet's TinyRenderer puts it (the
centroid of a centred square measured at 64 x 48, 160 x 120 and 640 x 480). Depth is metres along the optical axis, recovered from
pybullet's nonlinear depth buffer as ``z = f n / (f - (f - n) d)``; ``inf`` where the ray
meets nothing. Segmentation holds the pybullet body uid, ``-1`` for background.

Sensor models (``CameraConfig.sensor``): ``ideal`` returns the renderer's depth as it is;
``kinect`` (the default on every user path) applies :class:`KinectNoise`, a structured-light
model after Khoshelham & Elberink (2012) and Nguyen, Izadi & Lovell (2012):

- axial noise ``sigma_z(z) = a + b (z - z0)^2`` metres (a = 0.0012, b = 0.0019, z0 = 0.4);
- lateral noise: each pixel reads the depth of a neighbour displaced by ``N(0, sigma_L)``
  pixels (sigma_L = 0.8 px at 640 x 480, scaled with the resolution), which frays edges;
- quantisation in disparity: ``d = f b / z`` rounded to 1/8 pixel, so the depth step grows
  as ``z^2 / (f b) / 8`` (about 1.2 cm at 2 m, 4.5 cm at 4 m for f b = 580 px * 7.5 cm);
- missing pixels (``inf``, no reading) at depth edges (a neighbour more than ``edge_jump``
  away) with ``edge_dropout``, a sparse random dropout elsewhere, and outside the working
  range ``[min_range, max_range]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

#: the link whose frame is the camera's optical frame
OPTICAL_FRAME = "head_camera_rgb_optical_frame"

#: OpenGL cameras look along -z with y up; the optical frame looks along +z with y down
_GL_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (pixel centres at integer coordinates)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float = 60.0) -> Intrinsics:
        """Square pixels: ``fx = fy = W / 2 / tan(hfov / 2)``; principal point ``(W / 2, H / 2 - 1)``."""
        if width < 2 or height < 2:
            raise ValueError(f"image size {width} x {height} is too small")
        if not 1.0 <= hfov_deg <= 170.0:
            raise ValueError(f"horizontal field of view {hfov_deg} deg is outside 1..170")
        fx = width / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, fx, fx, width / 2.0, height / 2.0 - 1.0)

    @property
    def vfov_deg(self) -> float:
        """The vertical field of view, ``2 atan(H / 2 / fy)``."""
        return math.degrees(2.0 * math.atan(self.height / 2.0 / self.fy))

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.width / 2.0 / self.fx))

    def K(self) -> np.ndarray:
        """The 3 x 3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same field of view at another resolution."""
        return Intrinsics.from_fov(width, height, self.hfov_deg)


@dataclass
class Frame:
    """One capture. ``rgb`` uint8 [H, W, 3]; ``depth`` float32 [H, W] metres along the
    optical axis (inf where none); ``seg`` int32 [H, W] body uid (-1 none); ``T_world_cam``
    4 x 4 (optical frame); ``time`` the sim clock at capture."""

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    intrinsics: Intrinsics
    T_world_cam: np.ndarray
    time: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def camera_position(self) -> np.ndarray:
        return self.T_world_cam[:3, 3].copy()

    @property
    def optical_axis(self) -> np.ndarray:
        """Unit vector of the optical axis (camera +z) in the world, shape [3]."""
        return self.T_world_cam[:3, 2].copy()


def pose_matrix(position: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """A 4 x 4 homogeneous transform from a position [3] and a quaternion [4] (x y z w)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


def look_at_matrix(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_cam`` of an optical frame at ``eye`` whose +z passes through ``target``."""
    eye = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye
    z /= np.linalg.norm(z)
    up = np.asarray(up, dtype=float)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight up or down
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def projection_matrix(intr: Intrinsics, near: float, far: float) -> list[float]:
    """pybullet's column-major OpenGL projection for these intrinsics."""
    return list(p.computeProjectionMatrixFOV(intr.vfov_deg, intr.width / intr.height, near, far))


def view_matrix(T_world_cam: np.ndarray) -> list[float]:
    """pybullet's column-major view matrix (world -> OpenGL eye) of an optical frame."""
    T_world_gl = np.asarray(T_world_cam, dtype=float) @ _GL_FROM_OPTICAL
    return list(np.linalg.inv(T_world_gl).T.reshape(-1))


def depth_from_buffer(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Metric depth along the optical axis from the OpenGL depth buffer [H, W] in [0, 1]:
    ``z = f n / (f - (f - n) d)``; ``inf`` where ``d`` is 1 (the far plane: nothing hit)."""
    d = np.asarray(buffer, dtype=np.float64)
    z = far * near / (far - (far - near) * d)
    z[d >= 1.0 - 1e-7] = np.inf
    return z.astype(np.float32)


def render(
    client_id: int, T_world_cam: np.ndarray, intr: Intrinsics, near: float = 0.05, far: float = 20.0,
    renderer: int = p.ER_TINY_RENDERER,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render ``(rgb uint8 [H, W, 3], depth float32 [H, W], seg int32 [H, W])``."""
    _, _, rgba, buf, seg = p.getCameraImage(
        intr.width, intr.height, view_matrix(T_world_cam), projection_matrix(intr, near, far),
        renderer=renderer, physicsClientId=client_id,
    )
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(intr.height, intr.width, 4)
    depth = depth_from_buffer(np.asarray(buf).reshape(intr.height, intr.width), near, far)
    seg = np.asarray(seg, dtype=np.int32).reshape(intr.height, intr.width)
    seg = np.where(seg < 0, -1, seg & ((1 << 24) - 1)).astype(np.int32)
    return rgba[..., :3].copy(), depth, seg


SENSORS = ("ideal", "kinect")


def check_sensor(sensor: str) -> str:
    """``sensor`` if it names a sensor model, else ValueError (the CLI turns it into exit 2)."""
    if sensor not in SENSORS:
        raise ValueError(f"unknown sensor '{sensor}' (expected one of {', '.join(SENSORS)})")
    return sensor


@dataclass(frozen=True)
class KinectNoise:
    """The structured-light depth noise of the ``kinect`` sensor (module docstring)."""

    axial_a: float = 0.0012
    axial_b: float = 0.0019
    axial_z0: float = 0.4
    #: lateral noise in pixels at ``reference_width`` (scaled to the image's width)
    lateral_px: float = 0.8
    reference_width: int = 640
    #: the native sensor's focal length (px) times projector-camera baseline (m); the depth
    #: step does not depend on the resolution the image is delivered at
    focal_baseline: float = 580.0 * 0.075
    #: disparity quantisation step, pixels
    disparity_step: float = 0.125
    edge_jump: float = 0.05
    edge_dropout: float = 0.5
    dropout: float = 0.005
    min_range: float = 0.35
    max_range: float = 8.0

    def sigma_axial(self, z: np.ndarray) -> np.ndarray:
        """``sigma_z(z) = a + b (z - z0)^2`` (metres) for depths ``z`` (metres)."""
        z = np.asarray(z, dtype=np.float64)
        return self.axial_a + self.axial_b * (z - self.axial_z0) ** 2

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy reading of the ideal depth [H, W] (inf where no reading). Vectorised."""
        clean = np.asarray(depth, dtype=np.float64)
        H, W = clean.shape
        scale = W / float(self.reference_width)
        # edges of the clean image: a 4-neighbour more than edge_jump away (inf counts as far)
        far = np.where(np.isfinite(clean), clean, 1e3)
        jump = np.zeros((H, W), dtype=bool)
        dv = np.abs(far[1:] - far[:-1]) > self.edge_jump
        dh = np.abs(far[:, 1:] - far[:, :-1]) > self.edge_jump
        jump[1:] |= dv
        jump[:-1] |= dv
        jump[:, 1:] |= dh
        jump[:, :-1] |= dh
        # lateral: read a displaced neighbour
        sl = self.lateral_px * scale
        vv, uu = np.mgrid[0:H, 0:W]
        vs = np.clip(np.rint(vv + rng.normal(0.0, sl, (H, W))), 0, H - 1).astype(np.intp)
        us = np.clip(np.rint(uu + rng.normal(0.0, sl, (H, W))), 0, W - 1).astype(np.intp)
        z = clean[vs, us]
        ok = np.isfinite(z)
        zf = np.where(ok, z, 1.0)
        # axial noise, then disparity quantisation
        zf = zf + rng.normal(0.0, 1.0, (H, W)) * self.sigma_axial(zf)
        fb = self.focal_baseline  # disparity is measured at the sensor's native resolution
        disp = fb / np.maximum(zf, 1e-3)
        q = self.disparity_step
        disp = np.maximum(np.rint(disp / q) * q, q)
        zq = fb / disp
        drop = (jump & (rng.random((H, W)) < self.edge_dropout)) | (rng.random((H, W)) < self.dropout)
        drop |= (zq < self.min_range) | (zq > self.max_range)
        return np.where(ok & ~drop, zq, np.inf).astype(np.float32)


@dataclass(frozen=True)
class CameraConfig:
    """Resolution, field of view, clipping planes, the time one observation takes and the
    sensor model (``ideal`` or ``kinect``, see the module docstring)."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 60.0
    near: float = 0.05
    far: float = 20.0
    #: simulated seconds one capture costs (the robot holds still to look)
    observation_time: float = 0.5
    sensor: str = "kinect"
    kinect: KinectNoise = field(default_factory=KinectNoise)


class Camera:
    """The head camera of a World: ``capture()`` renders from the optical frame's pose.

    ``sensor`` picks the depth model (``kinect`` by default); its noise is drawn from a
    generator seeded by ``seed`` (default: the world's seed), so the same seed gives the
    same frames."""

    def __init__(
        self, world: Any, width: int = 640, height: int = 480, hfov_deg: float = 60.0, *,
        near: float = 0.05, far: float = 20.0, observation_time: float = 0.5, sensor: str = "kinect",
        seed: int | None = None,
    ) -> None:
        self.world = world
        self.config = CameraConfig(width, height, hfov_deg, near, far, observation_time, check_sensor(sensor))
        self.intrinsics = Intrinsics.from_fov(width, height, hfov_deg)
        base = int(getattr(world, "seed", 0) or 0) if seed is None else int(seed)
        self.rng = np.random.default_rng([base, 0x5E45])

    def pose(self) -> np.ndarray:
        """``T_world_cam`` (4 x 4) of the robot's head camera now."""
        pos, quat = self.world.robot.link_pose(OPTICAL_FRAME)
        return pose_matrix(pos, quat)

    def capture(self, T_world_cam: np.ndarray | None = None, *, advance_clock: bool = True) -> Frame:
        """Render RGB, depth and segmentation; advances ``world.clock`` by the observation time.

        ``T_world_cam`` overrides the head camera pose (a free-floating camera)."""
        T = self.pose() if T_world_cam is None else np.asarray(T_world_cam, dtype=float)
        cfg = self.config
        rgb, depth, seg = render(self.world.client.id, T, self.intrinsics, cfg.near, cfg.far)
        if cfg.sensor == "kinect":
            depth = cfg.kinect.apply(depth, self.rng)
        clock = getattr(self.world, "clock", None)
        if advance_clock and clock is not None and cfg.observation_time > 0:
            clock.advance(cfg.observation_time, "observe")
        t = float(clock.t) if clock is not None else 0.0
        return Frame(rgb, depth, seg, self.intrinsics, T, t, {"sensor": cfg.sensor})


def backproject(depth: np.ndarray, intrinsics: Intrinsics, T_world_cam: np.ndarray, *, stride: int = 1) -> np.ndarray:
    """World points [N, 3] of every finite depth pixel (depth [H, W]); ``stride`` subsamples.

    Pixel ``(u, v)`` with depth ``z`` is ``z K^-1 (u, v, 1)`` in the optical frame."""
    d = np.asarray(depth)[::stride, ::stride]
    vs, us = np.nonzero(np.isfinite(d))
    z = d[vs, us].astype(np.float64)
    u, v = us * stride, vs * stride
    pts = np.stack([(u - intrinsics.cx) / intrinsics.fx * z, (v - intrinsics.cy) / intrinsics.fy * z, z], axis=1)
    T = np.asarray(T_world_cam, dtype=float)
    return pts @ T[:3, :3].T + T[:3, 3]


def to_camera(points_world: np.ndarray, T_world_cam: np.ndarray) -> np.ndarray:
    """Points [N, 3] from the world into the optical frame."""
    T = np.asarray(T_world_cam, dtype=float)
    return (np.asarray(points_world, dtype=float).reshape(-1, 3) - T[:3, 3]) @ T[:3, :3]


def project(points_world: np.ndarray, intrinsics: Intrinsics, T_world_cam: np.ndarray) -> np.ndarray:
    """Pixels [N, 2] (u, v) of world points [N, 3]; NaN for points behind the camera."""
    pc = to_camera(points_world, T_world_cam)
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.fx * pc[:, 0] / z + intrinsics.cx
        v = intrinsics.fy * pc[:, 1] / z + intrinsics.cy
    uv = np.stack([u, v], axis=1)
    uv[z <= 1e-9] = np.nan
    return uv
