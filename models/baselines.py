"""Point-cloud registration baselines for DIGEST's benchmark (seed 3.6.1: FPFH, BF-ICP), on open3d.

Each baseline gets exactly DIGEST's observation of one candidate: the depth pixels inside
the detection box, back-projected to world points, minus the points the known fixed scene
(the table) explains -- the same foreground rule DIGEST's initialisation uses.  The model is
a point cloud sampled uniformly from the surface of the class's primitive parts (the same
parts the simulator and the renderer use), in the object frame (bottom-face centre).

- ``icp``: point-to-point ICP from the crop centroid, upright, at four yaws (the best fit kept).
- ``fpfh``: FPFH features on both clouds, RANSAC global registration on feature matches,
  refined by point-to-point ICP (Rusu et al., the seed's baseline of figure 3.7).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import open3d as o3d
import torch
from scipy.spatial.transform import Rotation

from models.pose_metrics import object_model
from models.render import DepthRenderer

Pose6 = tuple[float, float, float, float, float, float]
BASELINES = ("icp", "fpfh")


@dataclass(frozen=True)
class BaselineConfig:
    voxel: float = 0.005
    model_points: int = 3000
    #: pixel stride when cropping the box
    stride: int = 2
    icp_distance: float = 0.02
    icp_iterations: int = 60
    ransac_iterations: int = 100000
    ransac_confidence: float = 0.999


@dataclass(frozen=True)
class BaselineEstimate:
    cls: str
    pose: Pose6
    fitness: float


@lru_cache(maxsize=64)
def model_cloud(cls: str, n_points: int = 3000) -> np.ndarray:
    """Points [N, 3] sampled uniformly on the surface of the class's parts (object frame)."""
    model = object_model(cls)
    mesh = o3d.geometry.TriangleMesh()
    for part in model.parts:
        hx, hy, hz = part.half_extents
        if part.kind == "cylinder":
            m = o3d.geometry.TriangleMesh.create_cylinder(radius=hx, height=2 * hz, resolution=32)
        else:
            m = o3d.geometry.TriangleMesh.create_box(2 * hx, 2 * hy, 2 * hz)
            m.translate((-hx, -hy, -hz))
        m.rotate(Rotation.from_euler("z", getattr(part, "yaw", 0.0)).as_matrix(), center=(0.0, 0.0, 0.0))
        m.translate(tuple(part.centre))
        mesh += m
    pcd = mesh.sample_points_uniformly(number_of_points=n_points, seed=0) if _has_seed() else \
        mesh.sample_points_uniformly(number_of_points=n_points)
    return np.asarray(pcd.points)


def _has_seed() -> bool:
    import inspect

    try:
        return "seed" in inspect.signature(o3d.geometry.TriangleMesh.sample_points_uniformly).parameters
    except (TypeError, ValueError):
        return False


def crop_points(frame: Any, box: Sequence[float], fixed: Sequence[tuple[Any, Pose6]] = (),
                stride: int = 2) -> np.ndarray:
    """World points [N, 3] of the box's depth pixels that the fixed scene does not explain."""
    W, H = frame.intrinsics.width, frame.intrinsics.height
    u0, v0, u1, v1 = box
    w = max(1, int(math.ceil((u1 - u0) / stride)))
    h = max(1, int(math.ceil((v1 - v0) / stride)))
    r = DepthRenderer(frame.intrinsics, frame.T_world_cam)
    rays = r.rays((max(0.0, u0), max(0.0, v0), min(float(W), u1), min(float(H), v1)), (h, w))
    z = r.observed(frame.depth, rays)
    bg = r.render_scene(list(fixed), rays) if fixed else torch.full_like(z, math.inf)
    # what the fixed scene explains within the depth noise (kinect: 3 sigma_z + a disparity step)
    b = torch.nan_to_num(bg, posinf=1e9)
    bz = b.clamp(max=10.0)
    margin = 0.01 + 3 * (0.0012 + 0.0019 * (bz - 0.4) ** 2) + bz**2 / 43.5 * 0.125
    keep = torch.isfinite(z) & (z < b - margin)
    pts = rays.origin[None, :] + z[keep, None] * rays.dirs[keep]
    return pts.numpy().astype(np.float64)


def _pcd(points: np.ndarray, voxel: float) -> o3d.geometry.PointCloud:
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd = pcd.voxel_down_sample(voxel)
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=voxel * 3, max_nn=30))
    return pcd


def _pose(T: np.ndarray) -> Pose6:
    r, p, y = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    return (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), float(r), float(p), float(y))


def _icp(src: o3d.geometry.PointCloud, tgt: o3d.geometry.PointCloud, init: np.ndarray,
         config: BaselineConfig) -> Any:
    return o3d.pipelines.registration.registration_icp(
        src, tgt, config.icp_distance, init,
        o3d.pipelines.registration.TransformationEstimationPointToPoint(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=config.icp_iterations))


def estimate_icp(points: np.ndarray, cls: str, config: BaselineConfig = BaselineConfig()) -> BaselineEstimate:
    """ICP from the crop centroid (upright, yaw 0/90/180/270 deg; the best fitness kept)."""
    model = object_model(cls)
    src = _pcd(model_cloud(cls, config.model_points), config.voxel)
    if len(points) < 5:
        c = points.mean(0) if len(points) else np.zeros(3)
        return BaselineEstimate(cls, (float(c[0]), float(c[1]), float(c[2]), 0.0, 0.0, 0.0), 0.0)
    tgt = _pcd(points, config.voxel)
    centroid = points.mean(0)
    best = None
    for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        T0 = np.eye(4)
        T0[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
        T0[:3, 3] = centroid - np.array([0.0, 0.0, model.size[2] / 2.0])
        res = _icp(src, tgt, T0, config)
        key = (res.fitness, -res.inlier_rmse)
        if best is None or key > best[0]:
            best = (key, res)
    res = best[1]
    return BaselineEstimate(cls, _pose(np.asarray(res.transformation)), float(res.fitness))


def estimate_fpfh(points: np.ndarray, cls: str, config: BaselineConfig = BaselineConfig(),
                  seed: int = 0) -> BaselineEstimate:
    """FPFH + RANSAC global registration on feature matches, refined by ICP."""
    reg = o3d.pipelines.registration
    if hasattr(o3d.utility, "random"):
        o3d.utility.random.seed(int(seed))
    if len(points) < 10:
        return estimate_icp(points, cls, config)
    v = config.voxel
    src = _pcd(model_cloud(cls, config.model_points), v)
    tgt = _pcd(points, v)
    feat = o3d.geometry.KDTreeSearchParamHybrid(radius=v * 5, max_nn=100)
    f_src = reg.compute_fpfh_feature(src, feat)
    f_tgt = reg.compute_fpfh_feature(tgt, feat)
    dist = v * 1.5
    res = reg.registration_ransac_based_on_feature_matching(
        src, tgt, f_src, f_tgt, True, dist, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
        reg.RANSACConvergenceCriteria(config.ransac_iterations, config.ransac_confidence))
    refined = _icp(src, tgt, np.asarray(res.transformation), config)
    return BaselineEstimate(cls, _pose(np.asarray(refined.transformation)), float(refined.fitness))


def estimate(method: str, frame: Any, box: Sequence[float], cls: str, fixed: Sequence[tuple[Any, Pose6]] = (),
             config: BaselineConfig = BaselineConfig(), seed: int = 0) -> BaselineEstimate:
    """One baseline (``"icp"`` or ``"fpfh"``) on the detection box of one candidate."""
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)  # nothing but the CLI prints
    pts = crop_points(frame, box, fixed, config.stride)
    if method == "icp":
        return estimate_icp(pts, cls, config)
    if method == "fpfh":
        return estimate_fpfh(pts, cls, config, seed)
    raise ValueError(f"unknown baseline '{method}'; choose one of {', '.join(BASELINES)}")
