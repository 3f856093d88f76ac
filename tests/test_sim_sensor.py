"""The ``kinect`` sensor model: depth noise statistics and persistent detector confusions.

Tolerances are stated per test: sample statistics of N draws are compared with the model's
formulas within a few standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.sim.camera import KinectNoise, check_sensor
from srp_kb.sim.detector import Detector, DetectorConfig, VisibleObject


def _plane(z: float, h: int = 120, w: int = 160) -> np.ndarray:
    return np.full((h, w), z, dtype=np.float32)


@settings(max_examples=12, deadline=None)
@given(z=st.floats(0.6, 5.0), seed=st.integers(0, 2**31 - 1))
def test_axial_noise_follows_sigma_z(z: float, seed: int) -> None:
    """On a flat plane (no edges, lateral noise reads the same depth), the reading's mean is
    within 4 standard errors (+ half a quantisation step) of z and its standard deviation
    within 20 % of sqrt(sigma_z^2 + step^2 / 12) (step the disparity quantum at z)."""
    noise = KinectNoise(dropout=0.0)
    out = noise.apply(_plane(z), np.random.default_rng(seed))
    vals = out[np.isfinite(out)].astype(np.float64)
    assert vals.size > 0.95 * out.size
    fb = noise.focal_baseline
    step = z * z / fb * noise.disparity_step
    sigma = float(noise.sigma_axial(np.array(z)))
    expect = math.sqrt(sigma**2 + step**2 / 12)
    assert abs(vals.mean() - z) < 4 * expect / math.sqrt(vals.size) + 0.5 * step
    assert vals.std() == pytest.approx(expect, rel=0.2)


def test_sigma_formula_and_growth() -> None:
    noise = KinectNoise()
    assert float(noise.sigma_axial(np.array(0.4))) == pytest.approx(0.0012)
    assert float(noise.sigma_axial(np.array(3.0))) == pytest.approx(0.0012 + 0.0019 * 2.6**2)
    zs = np.linspace(0.5, 6.0, 20)
    assert np.all(np.diff(noise.sigma_axial(zs)) > 0)


def test_quantisation_levels_are_disparity_steps() -> None:
    """Without axial noise every reading is f b / (k q) for an integer k."""
    noise = KinectNoise(axial_a=0.0, axial_b=0.0, dropout=0.0)
    out = noise.apply(_plane(2.3), np.random.default_rng(0))
    fb = noise.focal_baseline
    k = fb / out[np.isfinite(out)] / noise.disparity_step
    assert np.allclose(k, np.rint(k), atol=1e-3)
    assert np.unique(np.round(out[np.isfinite(out)], 5)).size == 1


def test_missing_pixels_at_edges_and_lateral_fraying() -> None:
    """A step from 1 m to 3 m (640 x 480): about ``edge_dropout`` of the edge pixels are
    missing (+-0.1), under 2 % of the interior; lateral noise mixes the two depths only
    within a few pixels of the edge."""
    depth = np.full((480, 640), 3.0, dtype=np.float32)
    depth[:, :320] = 1.0
    noise = KinectNoise()
    out = noise.apply(depth, np.random.default_rng(1))
    edge = out[:, 319:321]
    inner = np.concatenate([out[:, :310], out[:, 330:]], axis=1)
    assert abs(np.isinf(edge).mean() - noise.edge_dropout) < 0.1
    assert np.isinf(inner).mean() < 0.02
    far_side = out[:, 330:][np.isfinite(out[:, 330:])]
    assert np.all(far_side > 2.5)
    near_edge = out[:, 320:323][np.isfinite(out[:, 320:323])]
    assert 0.0 < np.mean(near_edge < 1.5) < 0.3  # pixels read across the edge (fraying)


def test_out_of_range_is_missing_and_inf_stays_inf() -> None:
    depth = _plane(2.0)
    depth[:10] = 0.2
    depth[10:20] = np.inf
    out = KinectNoise().apply(depth, np.random.default_rng(2))
    assert np.isinf(out[:8]).all() and np.isinf(out[12:18]).all()


def test_sensor_names_are_checked() -> None:
    assert check_sensor("ideal") == "ideal"
    with pytest.raises(ValueError):
        check_sensor("lidar")
    with pytest.raises(ValueError):
        DetectorConfig(sensor="lidar")


def _visible(oid: str, cls: str, bearing: float, distance: float = 1.0) -> VisibleObject:
    return VisibleObject(oid, cls, "small", (50.0, 50.0, 80.0, 90.0), 800, 1.0, distance, bearing)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), bearing=st.floats(-math.pi, math.pi))
def test_confusions_persist_per_instance_and_view(seed: int, bearing: float) -> None:
    """Same instance, same viewpoint bin: the label distribution is the one of the bin's hash
    (confused views give the look-alike in ~persist_strength of the frames, others in
    ~fresh_scale * r), whatever the per-frame seed; within 0.1 over 300 frames."""
    cfg = DetectorConfig(fp_per_frame=0.0, tp_max=1.0, tp_at_range=1.0)
    det = Detector(cfg, seed=seed)
    obj = _visible("coke_7", "Coke", bearing)
    labels = [d.label for _ in range(300) for d in det.sample([obj], _Intr())]
    wrong = np.mean([lab != "Coke" for lab in labels])
    vbin = cfg.viewpoint_bin(bearing, 1.0)
    alikes = cfg.lookalikes("Coke")
    confused = cfg.confusion_hash("coke_7", vbin) < min(1.0, cfg.view_rate_scale * sum(alikes.values()))
    expect = cfg.confusion_probability(sum(alikes.values()), confused)
    assert abs(wrong - expect) < 0.1
    assert set(labels) <= {"Coke"} | set(alikes)
    assert len(set(labels) - {"Coke"}) <= 1  # one look-alike per instance and view


def test_confused_view_rate_matches_config() -> None:
    """Over many instances the share of confused (instance, view) pairs is
    ``min(1, view_rate_scale * r)`` within 0.05 (800 instances)."""
    cfg = DetectorConfig()
    r = sum(cfg.lookalikes("Milk").values())
    hits = [cfg.confusion_hash(f"milk_{k}", (0, 0)) < min(1.0, cfg.view_rate_scale * r) for k in range(800)]
    assert abs(np.mean(hits) - min(1.0, cfg.view_rate_scale * r)) < 0.05


def test_ideal_confusions_are_fresh_each_frame() -> None:
    cfg = DetectorConfig(sensor="ideal", fp_per_frame=0.0, tp_max=1.0, tp_at_range=1.0)
    det = Detector(cfg, seed=0)
    obj = _visible("coke_7", "Coke", 0.3)
    wrong = np.mean([d.label != "Coke" for _ in range(1000) for d in det.sample([obj], _Intr())])
    assert abs(wrong - sum(cfg.lookalikes("Coke").values())) < 0.04


class _Intr:
    width, height = 160, 120
