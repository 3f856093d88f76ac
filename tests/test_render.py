"""The batched ray caster against pybullet's own depth image of the same scene."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
import torch
from scipy.spatial.transform import Rotation

from models.render import DepthRenderer, euler_to_matrix, primitives_from_parts
from srp_kb.scene.shapes import parts_for_shape
from srp_kb.sim.camera import Intrinsics, look_at_matrix, render

#: (shape, size, pose) of a small cluttered table scene; a lying cylinder and a tilted box
SCENE = [
    ("table", (0.8, 1.2, 0.74), (1.0, 0.0, 0.0, 0.0, 0.0, 0.2)),
    ("box", (0.10, 0.06, 0.12), (0.9, 0.12, 0.74, 0.3, 0.5, 0.2)),
    ("cylinder", (0.066, 0.066, 0.122), (0.8, -0.15, 0.78, 1.2, 0.1, 0.0)),
    ("tray", (0.45, 0.35, 0.025), (1.1, -0.05, 0.74, 0.0, 0.0, 0.4)),
    ("open_box", (0.2, 0.15, 0.1), (1.15, 0.3, 0.74, 0.0, 0.0, -0.3)),
]


def _pybullet_body(cid: int, parts, size, pose) -> None:
    """A visual-only compound of exactly the parts (yaw-turned boxes included)."""
    off = np.array([0.0, 0.0, size[2] / 2.0])
    kw = {k: [] for k in ("shapeTypes", "radii", "halfExtents", "lengths", "visualFramePositions",
                          "visualFrameOrientations")}
    for part in parts:
        cyl = part.kind == "cylinder"
        kw["shapeTypes"].append(p.GEOM_CYLINDER if cyl else p.GEOM_BOX)
        kw["radii"].append(part.radius if cyl else 0.0)
        kw["lengths"].append(part.height if cyl else 0.0)
        kw["halfExtents"].append([0.0] * 3 if cyl else list(part.half_extents))
        kw["visualFramePositions"].append(list(np.asarray(part.centre) - off))
        kw["visualFrameOrientations"].append(list(p.getQuaternionFromEuler((0.0, 0.0, part.yaw))))
    vis = p.createVisualShapeArray(physicsClientId=cid, **kw)
    rot = Rotation.from_euler("xyz", pose[3:])
    pos = np.asarray(pose[:3]) + rot.apply(off)
    p.createMultiBody(0, -1, vis, basePosition=pos.tolist(), baseOrientation=rot.as_quat().tolist(),
                      physicsClientId=cid)


def _compare(scene, W=160, H=120):
    intr = Intrinsics.from_fov(W, H, 60.0)
    T = look_at_matrix([0.0, 0.0, 1.3], [0.95, 0.0, 0.76])
    cid = p.connect(p.DIRECT)
    try:
        for shape, size, pose in scene:
            _pybullet_body(cid, parts_for_shape(shape, size), size, pose)
        _, d_pb, _ = render(cid, T, intr)
    finally:
        p.disconnect(cid)
    r = DepthRenderer(intr, T)
    rays = r.rays(None, (H, W))
    objs = [(parts_for_shape(shape, size), pose) for shape, size, pose in scene]
    d_r = r.render_scene(objs, rays).reshape(H, W).numpy()
    return d_pb, d_r


def _silhouette_edge(hit: np.ndarray) -> np.ndarray:
    """Pixels within one pixel of a change of the hit mask."""
    edge = np.zeros_like(hit)
    for axis in (0, 1):
        diff = np.diff(hit.astype(np.int8), axis=axis) != 0
        if axis == 0:
            edge[:-1] |= diff
            edge[1:] |= diff
        else:
            edge[:, :-1] |= diff
            edge[:, 1:] |= diff
    return edge


def test_depth_matches_pybullet_within_tolerance():
    """Hit masks differ only on silhouette edges (pixel-centre rasterisation) and on <= 1.5 %
    of pixels; where both hit, >= 98 % of depths within 5 mm, median under 1 mm."""
    d_pb, d_r = _compare(SCENE)
    hit_pb, hit_r = np.isfinite(d_pb), np.isfinite(d_r)
    assert hit_pb.mean() > 0.3
    mismatch = hit_pb != hit_r
    assert mismatch.mean() <= 0.015
    assert not (mismatch & ~_silhouette_edge(hit_pb)).any()
    both = hit_pb & hit_r
    err = np.abs(d_pb[both] - d_r[both])
    assert (err < 0.005).mean() >= 0.98
    assert np.median(err) < 0.001


def test_yaw_turned_staves_of_a_bowl():
    d_pb, d_r = _compare([SCENE[0], ("bowl", (0.16, 0.16, 0.07), (0.85, 0.0, 0.74, 0.0, 0.0, 0.1))])
    both = np.isfinite(d_pb) & np.isfinite(d_r)
    assert (np.isfinite(d_pb) != np.isfinite(d_r)).mean() <= 0.015
    assert (np.abs(d_pb[both] - d_r[both]) < 0.005).mean() >= 0.98


def test_batched_render_equals_one_by_one_and_misses_are_inf():
    intr = Intrinsics.from_fov(64, 48, 60.0)
    r = DepthRenderer(intr, look_at_matrix([0.0, 0.0, 1.2], [1.0, 0.0, 0.8]))
    rays = r.rays((20, 10, 44, 38), (8, 8))
    prim = primitives_from_parts(parts_for_shape("cylinder", (0.07, 0.07, 0.12)))
    g = torch.Generator().manual_seed(0)
    poses = torch.tensor([1.0, 0.0, 0.75, 0.0, 0.0, 0.0]) + 0.05 * torch.randn(5, 6, generator=g)
    poses[4, 0] = 50.0  # far outside the view: every ray misses
    batch = r.render(poses, prim, rays)
    assert batch.shape == (5, 64)
    single = torch.stack([r.render(poses[i:i + 1], prim, rays)[0] for i in range(5)])
    assert torch.equal(batch, single)
    assert torch.isinf(batch[4]).all() and torch.isfinite(batch[0]).any()


def test_euler_matches_scipy():
    angles = np.array([[0.3, -1.2, 2.5], [math.pi / 2, 0.0, -0.7]])
    ours = euler_to_matrix(torch.tensor(angles, dtype=torch.float64)).numpy()
    assert np.allclose(ours, Rotation.from_euler("xyz", angles).as_matrix(), atol=1e-12)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_same_depth_on_cuda():
    intr = Intrinsics.from_fov(64, 48, 60.0)
    T = look_at_matrix([0.0, 0.0, 1.2], [1.0, 0.0, 0.8])
    poses = torch.tensor([[1.0, 0.0, 0.75, 0.2, 0.1, 0.3]])
    parts = parts_for_shape("bowl", (0.16, 0.16, 0.07))
    cpu = DepthRenderer(intr, T)
    gpu = DepthRenderer(intr, T, device="cuda")
    a = cpu.render(poses, parts, cpu.rays())
    b = gpu.render(poses, parts, gpu.rays()).cpu()
    assert torch.allclose(a.nan_to_num(posinf=0), b.nan_to_num(posinf=0), atol=1e-4)
