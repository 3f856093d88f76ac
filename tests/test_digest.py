"""DIGEST: hypotheses (eq. 3.2), one object's pose from a real simulator frame, baselines, metrics."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from models.digest import DigestConfig, candidates_from, estimate_scene, floor_object, hypotheses
from models.pose_metrics import object_model, pose_errors, rotation_error_deg

TABLE_POSE = (0.85, 0.0, 0.0, 0.0, 0.0, math.pi / 2)


def _cand(scores):
    classes = ["Coke", "Cup", "Milk"]
    dets = [SimpleNamespace(box=(0, 0, 10, 10), scores=np.array(s), label="", score=0.0) for s in scores]
    return candidates_from(dets, classes)


def test_candidates_take_the_argmax_label():
    c = _cand([[0.1, 0.7, 0.2], [0.8, 0.1, 0.05]])
    assert [x.label for x in c] == ["Cup", "Coke"]
    assert c[0].score == pytest.approx(0.7)


def test_hypotheses_are_the_combinations_of_eq_3_2():
    c = _cand([[0.9, 0, 0], [0.5, 0, 0], [0.7, 0, 0], [0.6, 0, 0]])
    hs = hypotheses(c, 3)
    assert len(hs) == math.comb(4, 3)
    assert len(set(hs)) == 4 and all(len(h) == 3 for h in hs)
    assert hs[0] == (0, 2, 3)               # the most confident combination first
    assert hypotheses(c, 6) == [(0, 1, 2, 3)]   # m < N_c: one hypothesis with all
    assert len(hypotheses(c, 2, max_hypotheses=3)) == 3
    assert hypotheses([], 2) == []


def test_rotation_error_ignores_symmetry_axes():
    up = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    turned = (0.0, 0.0, 0.0, 0.0, 0.0, 1.3)
    assert rotation_error_deg(up, turned, "cylinder", "z") == pytest.approx(0.0, abs=1e-6)
    assert rotation_error_deg(up, turned, "open_box", None) == pytest.approx(math.degrees(1.3), abs=1e-4)
    assert rotation_error_deg(up, (0, 0, 0, 0, 0, math.pi), "box", None) == pytest.approx(0.0, abs=1e-4)
    assert rotation_error_deg(up, (0, 0, 0, math.pi / 2, 0, 0), "cylinder", "z") == pytest.approx(90.0, abs=1e-4)


def _single_object_frame(cls: str, pose):
    """A real simulator frame of a table and one object, and a detection from its mask."""
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.model import Scene, SceneObject
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.navigation import look_at
    from srp_kb.sim.world import World

    cat = get_catalog()
    scene = Scene(name="one", kind="tabletop", robot=(0.0, 0.0, 0.0), objects=[
        SceneObject(id="table", cls="Table", pose=TABLE_POSE, size=cat.get("Table").size),
        SceneObject(id="obj", cls=cls, pose=pose, size=cat.get(cls).size)])
    with World.from_scene(scene, seed=0) as world:
        look_at(world, (0.75, 0.0, 0.78))
        frame = Camera(world, 320, 240).capture()
        states = {s.id: s for s in world.object_states()}
        vs, us = np.nonzero(frame.seg == world.bodies["obj"])
    scores = np.zeros(len(cat.object_classes))
    scores[cat.object_classes.index(cls)] = 0.9
    det = SimpleNamespace(box=(us.min() - 2.0, vs.min() - 2.0, us.max() + 3.0, vs.max() + 3.0), scores=scores,
                          label=cls, score=0.9, truth="obj")
    return frame, det, states


@pytest.mark.parametrize("cls,pose", [
    ("Coke", (0.72, 0.05, 0.74, 0.0, 0.0, 0.0)),
    ("CrackerBox", (0.75, -0.05, 0.74, 0.0, 0.0, 0.6)),
])
def test_digest_recovers_one_object_pose_with_a_tiny_budget(cls, pose):
    frame, det, states = _single_object_frame(cls, pose)
    cfg = DigestConfig(num_particles=64, iterations=30, roi_grid=(12, 12), lying_fraction=0.3)
    res = estimate_scene(frame, [det], 1, cfg, seed=3, fixed=[states["table"], floor_object()])
    assert len(res.objects) == 1 and res.objects[0].cls == cls
    dt, dr = pose_errors(res.objects[0].pose, states["obj"].pose, object_model(cls))
    assert dt < 0.02, dt          # 2 cm
    assert dr < 15.0, dr          # 15 degrees (rotation about a symmetry axis ignored)
    assert math.isfinite(res.likelihood) and len(res.hypotheses) == 1
    again = estimate_scene(frame, [det], 1, cfg, seed=3, fixed=[states["table"], floor_object()])
    assert again.objects[0].pose == res.objects[0].pose    # seeded: reproducible


def test_baselines_run_on_the_same_crop():
    from models import baselines

    frame, det, states = _single_object_frame("CrackerBox", (0.75, -0.05, 0.74, 0.0, 0.0, 0.3))
    table = states["table"]
    floor = floor_object()
    fixed = [(object_model("Table").parts, table.pose), (object_model("Floor", floor.size).parts, floor.pose)]
    pts = baselines.crop_points(frame, det.box, fixed)
    assert len(pts) > 50
    assert (pts[:, 2] > 0.745).mean() > 0.95   # the table's points are removed (kinect: bar a few frayed edge pixels)
    truth = states["obj"].pose
    for method in baselines.BASELINES:
        est = baselines.estimate(method, frame, det.box, "CrackerBox", fixed, seed=0)
        dt, _ = pose_errors(est.pose, truth, object_model("CrackerBox"))
        assert all(math.isfinite(v) for v in est.pose)
        assert dt < 0.1, (method, dt)
    with pytest.raises(ValueError):
        baselines.estimate("sift", frame, det.box, "CrackerBox", fixed)


def test_perceive_digest_names_estimates_after_scene_objects():
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.world import World
    from srp_kb.tasks.perception_digest import ViewPlan, perceive_digest

    scene = load_scene("scenes/tabletop/goal_breakfast.yaml")
    cfg = DigestConfig(num_particles=48, iterations=60, roi_grid=(8, 8), max_hypotheses=1)
    with World.from_scene(scene, seed=0) as world:
        start = world.robot.base_pose()
        p = perceive_digest(world, seed=1, config=cfg,
                            plan=ViewPlan(views=2, extra_rounds=0, stands=(), width=320, height=240))
        end = world.robot.base_pose()
    assert np.allclose(start[:2], end[:2], atol=0.02) and abs(math.remainder(start[2] - end[2], 2 * math.pi)) < 0.05
    assert p.views == 2
    truth = {s.id: s for s in p.ground_truth}
    movable = [s for s in p.ground_truth if s.cls != "Table"]
    assert p.source == "digest" and p.likelihood is not None and math.isfinite(p.likelihood)
    seen = [o for o in p.objects if o.cls != "Table"]
    assert len(seen) + len(p.missed) == len(movable)
    assert len(seen) >= len(movable) / 2
    # the robot's ids are the manifest's, same-class objects named by its own convention:
    # scored up to that permutation (the comparison's identity)
    ident = p.comparison["identity"]
    for o in seen:
        t = truth[ident[o.id]]
        assert o.cls == t.cls
        assert np.linalg.norm(np.subtract(o.pose[:3], t.pose[:3])) < 0.15   # a 48-particle budget
    assert set(p.comparison) >= {"matched", "extra", "missing", "equal", "missed", "identity"}


def test_the_base_drives_to_a_further_stand_along_the_table_and_back():
    """The stands of ``ViewPlan.stands``: the base drives (the navigation primitive, the clock
    advancing), facing as it stood, and back; a stand inside the table is refused."""
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.world import World
    from srp_kb.tasks.perception_digest import _drive

    scene = load_scene("scenes/tabletop/goal_dinner.yaml")
    with World.from_scene(scene, seed=0) as world:
        x, y, yaw = world.robot.base_pose()
        t0 = world.clock.t
        goal = (x - math.sin(yaw) * 0.45, y + math.cos(yaw) * 0.45, yaw)
        assert _drive(world, goal)
        got = world.robot.base_pose()
        assert np.allclose(got[:2], goal[:2], atol=0.02) and abs(math.remainder(got[2] - yaw, 2 * math.pi)) < 0.05
        assert world.clock.t > t0
        assert _drive(world, (x, y, yaw))
        assert np.allclose(world.robot.base_pose()[:2], (x, y), atol=0.02)
        table = next(s for s in world.object_states() if s.cls == "Table")
        assert not _drive(world, (table.pose[0], table.pose[1], yaw))
        assert np.allclose(world.robot.base_pose()[:2], (x, y), atol=0.02)


@pytest.mark.parametrize("bad", [math.nan, -math.inf])
def test_a_box_no_pose_can_explain_is_dropped_not_raised(monkeypatch, bad):
    """SMCFilter raises SMCFailed when every particle's weight is -inf / NaN (a detection box
    whose depth no pose of the class explains; gen_35's do, round 9): DIGEST leaves that
    object out of the hypothesis instead of failing the whole perception."""
    import models.digest as digest

    frame, det, states = _single_object_frame("Coke", (0.72, 0.05, 0.74, 0.0, 0.0, 0.0))
    monkeypatch.setattr(digest, "log_weight", lambda pose, const, compiled: torch.full(
        (pose.shape[0],), bad, dtype=pose.dtype))
    cfg = DigestConfig(num_particles=16, iterations=4, roi_grid=(6, 6), lying_fraction=0.3)
    res = estimate_scene(frame, [det], 1, cfg, seed=3, fixed=[states["table"], floor_object()])
    assert res.objects == [] and len(res.hypotheses) == 1
