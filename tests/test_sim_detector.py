"""The simulated detector: visibility from the mask, and measured rates against the configured ones.

Tolerances: a rate measured over n Bernoulli trials is held to the configured p within
4 standard errors, 4 sqrt(p (1 - p) / n), plus 0.005 (about one false alarm in 10^4 runs
of the suite per check).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from srp_kb.sim.camera import Camera, look_at_matrix
from srp_kb.sim.detector import Detector, DetectorConfig, VisibleObject


def _tol(p: float, n: int) -> float:
    return 4.0 * math.sqrt(max(p * (1.0 - p), 1e-12) / n) + 0.005


def _visible(oid: str, cls: str, size_class: str, distance: float, visible: float = 1.0) -> VisibleObject:
    return VisibleObject(oid, cls, size_class, (40.0, 30.0, 60.0, 70.0), 800, visible, distance)


def test_true_positive_rate_falls_with_distance_and_is_zero_beyond_range(fake_catalog) -> None:
    cfg = DetectorConfig(fp_per_frame=0.0)
    det = Detector(cfg, fake_catalog, seed=7)
    n = 1500
    for size_class, cls, distances in [("small", "Cup", (0.4, 1.5, 2.4, 2.6)), ("large", "Sofa", (1.0, 4.9, 5.2))]:
        R = cfg.range_of(size_class)
        rates = []
        for d in distances:
            objs = [_visible("x", cls, size_class, d)]
            hits = sum(len(det.sample(objs, _intr())) for _ in range(n))
            want = float(cfg.tp_probability(np.array([d]), np.array([1.0]), [size_class])[0])
            rate = hits / n
            rates.append(rate)
            assert abs(rate - want) <= _tol(want, n), (size_class, d, rate, want)
            if d > R:
                assert hits == 0
        assert rates == sorted(rates, reverse=True)
    assert cfg.range_of("small") == 2.5 and cfg.range_of("mid") == 4.0 and cfg.range_of("large") == 5.0


def test_occlusion_lowers_the_rate(fake_catalog) -> None:
    cfg = DetectorConfig(fp_per_frame=0.0)
    det = Detector(cfg, fake_catalog, seed=8)
    n = 1500
    for vis in (1.0, 0.4, 0.1):
        objs = [_visible("x", "Cup", "small", 1.0, vis)]
        rate = sum(len(det.sample(objs, _intr())) for _ in range(n)) / n
        want = float(cfg.tp_probability(np.array([1.0]), np.array([vis]), ["small"])[0])
        assert abs(rate - want) <= _tol(want, n)
    assert cfg.tp_probability(np.array([1.0]), np.array([0.1]), ["small"])[0] == 0.0


def test_false_positive_and_confusion_rates(fake_catalog) -> None:
    cfg = DetectorConfig(fp_per_frame=0.3, tp_max=1.0, sensor="ideal")  # fresh per-frame confusions
    det = Detector(cfg, fake_catalog, seed=9)
    n = 2500
    fps = confused = tps = 0
    for _ in range(n):
        for d in det.sample([_visible("coke_1", "Coke", "small", 0.5)], _intr()):
            if d.truth is None:
                fps += 1
                assert 0.3 <= d.score <= 0.7
            else:
                tps += 1
                confused += d.label == "Sprite"
                assert d.label in ("Coke", "Sprite")
    assert abs(fps / n - 0.3) <= 4 * math.sqrt(0.3 / n) + 0.005        # Poisson mean
    assert abs(confused / tps - 0.15) <= _tol(0.15, tps)
    # no look-alike listed for Cup here: never confused
    assert all(d.label == "Cup" for _ in range(300) for d in det.sample([_visible("c", "Cup", "small", 0.5)], _intr()) if d.truth)


def test_scores_are_soft_and_boxes_jitter(fake_catalog) -> None:
    det = Detector(DetectorConfig(fp_per_frame=0.0, tp_max=1.0), fake_catalog, seed=3)
    classes = fake_catalog.object_classes
    offsets = []
    for _ in range(400):
        (d,) = det.sample([_visible("m", "Milk", "small", 0.5)], _intr())
        assert d.scores.shape == (len(classes),) and d.scores.sum() <= 1.0 + 1e-9 and (d.scores >= 0).all()
        assert classes[int(np.argmax(d.scores))] == d.label and d.scores.max() == d.score
        other = "Shampoo" if d.label == "Milk" else "Milk"
        rest = np.delete(d.scores, [classes.index(d.label), classes.index(other)])
        assert d.scores[classes.index(other)] > rest.max()          # the look-alike gets mass
        offsets.append(np.array(d.box) - np.array([40.0, 30.0, 60.0, 70.0]))
    sd = np.array(offsets).std(axis=0)
    assert sd == pytest.approx([0.05 * 20, 0.05 * 40, 0.05 * 20, 0.05 * 40], rel=0.2)


def test_seeded_detections_repeat(fake_catalog) -> None:
    objs = [_visible("a", "Coke", "small", 1.0), _visible("b", "Table", "mid", 3.0, 0.7)]

    def run(seed: int) -> list:
        det = Detector(DetectorConfig(), fake_catalog, seed=seed)
        return [(d.label, d.box, d.truth, d.scores.tolist()) for _ in range(50) for d in det.sample(objs, _intr())]

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_visibility_from_a_rendered_mask(box_world, fake_catalog) -> None:
    box_world.robot.set_base_pose(-10.0, 0.0, 0.0)
    box_world.add_box("coke_near", "Coke", (1.5, 0.4, 0.3), (0.2, 0.2, 0.4))
    box_world.add_box("coke_hidden", "Coke", (2.2, -0.3, 0.3), (0.2, 0.4, 0.4))
    box_world.add_box("screen", "Table", (1.9, -0.4, 0.0), (0.05, 0.4, 1.0))   # hides half of coke_hidden
    box_world.add_box("coke_far", "Coke", (3.5, 1.2, 0.3), (0.2, 0.2, 0.4))     # beyond 2.5 m
    T = look_at_matrix([0.0, 0.0, 0.6], [1.0, 0.0, 0.5])
    frame = Camera(box_world, 320, 240).capture(T)
    det = Detector(DetectorConfig(fp_per_frame=0.0), fake_catalog, seed=1)
    vis = {o.id: o for o in det.visible(frame, box_world)}
    assert set(vis) == {"coke_near", "coke_hidden", "screen", "coke_far"}
    assert vis["coke_near"].visible == pytest.approx(1.0, abs=0.08)
    assert 0.3 < vis["coke_hidden"].visible < 0.75
    assert vis["coke_near"].distance == pytest.approx(math.dist((0, 0, 0.6), (1.5, 0.4, 0.5)), abs=1e-6)
    seg_box = np.nonzero(frame.seg == box_world.bodies["coke_near"])
    assert vis["coke_near"].box == (seg_box[1].min(), seg_box[0].min(), seg_box[1].max() + 1, seg_box[0].max() + 1)
    counts = {k: 0 for k in vis}
    seen = det.visible(frame, box_world)
    for _ in range(300):
        for d in det.sample(seen, frame.intrinsics):
            counts[d.truth] += 1
    assert all(d.truth in vis for d in det.detect(frame, box_world))
    assert counts["coke_far"] == 0
    assert counts["coke_near"] > counts["coke_hidden"] > 0


def _intr():
    from srp_kb.sim.camera import Intrinsics

    return Intrinsics.from_fov(160, 120)


def test_an_object_cut_off_by_the_image_border_counts_as_visible(box_world, fake_catalog) -> None:
    box_world.robot.set_base_pose(-10.0, 0.0, 0.0)
    box_world.add_box("sofa", "Sofa", (1.2, 0.8, 0.0), (0.6, 2.0, 1.0))   # its left part is out of view
    T = look_at_matrix([0.0, 0.0, 0.6], [1.0, 0.0, 0.6])
    frame = Camera(box_world, 160, 120).capture(T)
    (obj,) = Detector(DetectorConfig(), fake_catalog, seed=0).visible(frame, box_world)
    assert obj.box[0] == 0.0                          # touches the left border
    assert obj.visible == pytest.approx(1.0, abs=0.08)


def test_box_iou_of_image_boxes() -> None:
    from srp_kb.sim.detector import box_iou

    assert box_iou((0, 0, 2, 2), (1, 1, 3, 3)) == pytest.approx(1 / 7)
    assert box_iou((0, 0, 2, 2), (0, 0, 2, 2)) == 1.0
    assert box_iou((0, 0, 1, 1), (2, 2, 3, 3)) == 0.0
    assert box_iou((0, 0, 0, 0), (0, 0, 0, 0)) == 0.0
