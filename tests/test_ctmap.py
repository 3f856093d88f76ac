"""CT-Map (seed chapter 4): persistence, convergence on a seeded sequence, context correction.

The sequences here are rendered by a small torch box ray caster (floor plus the objects'
bounding boxes, the catalog's sizes) and detections are drawn from the projected boxes with
stated noise, so that the filter is tested on its own, fast; ``tests/test_map_cli.py`` runs
it on the pybullet world.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from models.ctmap import ClassTable, CTMap, CTMapConfig
from models.ctmap_potentials import CameraView, project_boxes, rotation_matrices
from srp_kb.scene.catalog import get_catalog

W, H = 160, 120


@pytest.fixture(scope="module")
def classes() -> ClassTable:
    return dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None)


def _K() -> torch.Tensor:
    f = W / 2 / math.tan(math.radians(30))
    return torch.tensor([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1.0]])


def _look_at(eye: list[float], target: list[float]) -> torch.Tensor:
    e, t = torch.tensor(eye), torch.tensor(target)
    z = (t - e) / (t - e).norm()
    x = torch.linalg.cross(z, torch.tensor([0.0, 0.0, -1.0]))
    x = x / x.norm()
    T = torch.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, torch.linalg.cross(z, x), z, e
    return T


def _render(objs: list[tuple[torch.Tensor, torch.Tensor]], K: torch.Tensor, T: torch.Tensor) -> torch.Tensor:
    """Depth [H, W] of the floor (z = 0) and the boxes (pose [6], size [3])."""
    v, u = torch.meshgrid(torch.arange(H) + 0.5, torch.arange(W) + 0.5, indexing="ij")
    d = torch.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], torch.ones_like(u)], -1).reshape(-1, 3)
    dw, o = d @ T[:3, :3].T, T[:3, 3]
    best = torch.where(dw[:, 2] < -1e-6, -o[2] / dw[:, 2], torch.full((H * W,), float("inf")))
    for pose, size in objs:
        R = rotation_matrices(pose[3:][None])[0]
        ol, dl = R.T @ (o - pose[:3]), dw @ R
        dl = torch.where(dl.abs() < 1e-9, torch.full_like(dl, 1e-9), dl)
        lo = torch.tensor([-size[0] / 2, -size[1] / 2, 0.0])
        hi = torch.tensor([size[0] / 2, size[1] / 2, size[2]])
        t1, t2 = (lo - ol) / dl, (hi - ol) / dl
        tmin, tmax = torch.minimum(t1, t2).amax(-1), torch.maximum(t1, t2).amin(-1)
        hit = (tmax >= tmin) & (tmin > 0.05) & (tmin < best)
        best = torch.where(hit, tmin, best)
    return best.reshape(H, W)


def _run(classes: ClassTable, truth: list[tuple[str, list[float]]], config: CTMapConfig, seed: int,
         frames: int = 24, confuse: dict[str, dict[str, float]] | None = None) -> CTMap:
    """Stream an arc of frames around a table; ``confuse`` gives fixed score vectors per class."""
    g = torch.Generator().manual_seed(seed)
    C = len(classes.names)
    objs = [(torch.tensor(p), classes.size[classes.index(c)]) for c, p in truth]
    poses, sizes = torch.stack([o[0] for o in objs]), torch.stack([o[1] for o in objs])
    K = _K()
    m = CTMap(classes, config, seed=seed)
    for f in range(frames):
        a = -2.0 + 1.0 * f / (frames - 1)
        T = _look_at([1.9 * math.cos(a), 1.9 * math.sin(a), 1.3], [0.0, 0.0, 0.7])
        view = CameraView(_render(objs, K, T), K, T, float(f))
        boxes, vis = project_boxes(poses, sizes, view)
        scores = torch.zeros(len(truth), C)
        for i, (c, _) in enumerate(truth):
            for name, p in (confuse or {}).get(c, {c: 0.75}).items():
                scores[i, classes.index(name)] = p
            scores[i] += 0.2 * torch.rand(C, generator=g) / C
        keep = vis & (torch.rand(len(truth), generator=g) < 0.9)  # 10 % missed detections
        jitter = torch.randn(int(keep.sum()), 4, generator=g) * 0.03 * (boxes[keep, 2:] - boxes[keep, :2]).repeat(1, 2)
        m.step(view, boxes[keep] + jitter, scores[keep])
    return m


def _match(m: CTMap, truth: list[tuple[str, list[float]]]) -> list[tuple[str, str, float]]:
    """(true class, mapped class, position error) per true object, nearest map object."""
    est = m.estimates()
    out = []
    for c, p in truth:
        e = min(est, key=lambda e: math.dist(e.pose[:3], p[:3]))
        out.append((c, e.cls, math.dist(e.pose[:3], p[:3])))
    return out


def test_p_stay_follows_eq_4_3(classes: ClassTable) -> None:
    m = CTMap(classes, CTMapConfig(), seed=0)
    mu = torch.tensor(3600.0)
    assert float(m.p_stay(torch.tensor(0.0), mu)) == pytest.approx(1.0)
    assert float(m.p_stay(mu, mu)) == pytest.approx(0.5 + 0.5 * math.exp(-1.0))
    assert float(m.p_stay(torch.tensor(1e9), mu)) == pytest.approx(0.5)
    m2 = CTMap(classes, CTMapConfig(r1=0.2, r2=0.8), seed=0)
    assert float(m2.p_stay(mu, mu)) == pytest.approx(0.2 + 0.8 * math.exp(-1.0))


def test_out_of_view_particles_move_with_total_probability_one_minus_p_stay(classes: ClassTable) -> None:
    """Over many unobserved frames the moved share matches 1 - p_stay(dt) (eq. 4.3, 4.4)."""
    cfg = CTMapConfig(num_particles=1000, iterations_per_frame=1, use_context=False)
    m = CTMap(classes, cfg, seed=3)
    table = classes.index("Table")
    cup = classes.index("Cup")
    m.add_object(table, torch.tensor([5.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.0, spread=0.0)
    m.add_object(cup, torch.tensor([0.0, 0.0, 0.74, 0.0, 0.0, 0.0]), 0.0, spread=0.0)
    K = _K()
    T = _look_at([0.0, -20.0, 1.3], [0.0, -40.0, 0.5])  # looking away: both out of view
    mu = float(classes.mu[cup])
    for k in range(1, 11):
        view = CameraView(torch.full((H, W), float("inf")), K, T, k * mu / 10)
        m.step(view, torch.zeros(0, 4), torch.zeros(0, len(classes.names)))
    moved = (m.pose[1, :, 0] - 5.0).abs() < 1.0
    expected = 1 - (0.5 + 0.5 * math.exp(-1.0))
    assert float(moved.float().mean()) == pytest.approx(expected, abs=0.05)
    # the table has nowhere to move to (the cup supports nothing): it only jitters (eq. 4.2)
    assert float(((m.pose[0, :, 0] - 5.0).abs() > 1.0).float().mean()) < 0.01


def test_seeded_sequence_converges_to_classes_and_poses(classes: ClassTable) -> None:
    truth = [
        ("Table", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("Cereal", [-0.25, 0.1, 0.74, 0.0, 0.0, 0.3]),
        ("Bowl", [0.2, -0.15, 0.74, 0.0, 0.0, 0.0]),
        ("Milk", [0.3, 0.2, 0.74, 0.0, 0.0, 0.0]),
    ]
    m = _run(classes, truth, CTMapConfig(num_particles=60), seed=5)
    for true_cls, cls, err in _match(m, truth):
        assert cls == true_cls
        assert err < (0.3 if true_cls == "Table" else 0.06), (true_cls, err)
    # reproducible: same seed, same map
    again = _run(classes, truth, CTMapConfig(num_particles=60), seed=5)
    assert [e.pose for e in again.estimates()] == [e.pose for e in m.estimates()]


def test_context_corrects_milk_into_shampoo(classes: ClassTable) -> None:
    """Fig. 4.4 row 2: scored Milk 0.5 / Shampoo 0.3 in every frame, among toiletries;
    T-Map keeps Milk, CT-Map (context) says Shampoo."""
    truth = [
        ("Table", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("Shampoo", [0.0, 0.05, 0.74, 0.0, 0.0, 0.0]),
        ("Loofah", [-0.25, -0.1, 0.74, 0.0, 0.0, 0.0]),
        ("Loofah", [0.28, 0.12, 0.74, 0.0, 0.0, 0.0]),
    ]
    confuse = {"Shampoo": {"Milk": 0.5, "Shampoo": 0.3}}
    results = {}
    for name, ctx in (("T-Map", False), ("CT-Map", True)):
        m = _run(classes, truth, CTMapConfig(num_particles=60, use_context=ctx), seed=7, frames=30, confuse=confuse)
        results[name] = _match(m, truth)[1][1]
    assert results == {"T-Map": "Milk", "CT-Map": "Shampoo"}
