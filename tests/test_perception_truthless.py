"""DIGEST perception reads no ground truth of the objects it names: perceive_digest gives the
same objects when every movable object's true pose, as anything but the sensors could read
it, is shuffled among same-class objects and moved 1 m away."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.digest import DigestConfig
from srp_kb.scene.graph import ObjectState

CFG = DigestConfig(num_particles=32, iterations=30, roi_grid=(6, 6), max_hypotheses=1)


class _Lying:
    """The world as perception could read it, lying about the objects: the movable objects'
    states (ids shuffled within a class, poses 1 m off); everything else is the real world's.
    The sensors (the detector, which simulates detections from the segmentation, and the
    navigation grid) are given the real world by the test's patches."""

    def __init__(self, real, offset, rnd):
        self._real, self._offset = real, offset
        movable = [s for s in real.object_states() if not real.catalog.get(s.cls).is_landmark]
        self._swap = {}
        for cls in {s.cls for s in movable}:
            ids = [s.id for s in movable if s.cls == cls]
            new = list(ids)
            rnd.shuffle(new)
            self._swap.update(dict(zip(ids, new, strict=True)))

    def __getattr__(self, name):
        return getattr(self._real, name)

    def object_states(self):
        out = []
        for s in self._real.object_states():
            if s.id in self._swap:
                p = s.pose
                s = ObjectState(self._swap[s.id], s.cls, (p[0] + self._offset[0], p[1] + self._offset[1], p[2] + 0.3,
                                                          *p[3:]), s.size)
            out.append(s)
        return out

    def pose_of(self, obj_id):
        return next(s.pose for s in self.object_states() if s.id == obj_id)

    def scene_graph(self):
        raise AssertionError("perception read the true scene graph")


def _perceive(world, seed):
    from srp_kb.tasks.perception_digest import ViewPlan, perceive_digest

    plan = ViewPlan(views=2, extra_rounds=0, stands=(), width=240, height=180, views_refine=None)
    return perceive_digest(world, seed=seed, config=CFG, plan=plan)


def _real(w):
    return getattr(w, "_real", w)


@given(st.integers(0, 30), st.floats(-math.pi, math.pi), st.randoms(use_true_random=False))
@settings(max_examples=1, deadline=None, suppress_health_check=list(HealthCheck))
def test_perceive_digest_does_not_depend_on_the_truth_it_must_not_read(index, direction, rnd):
    from srp_kb.scene.generate import write_task
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.detector import Detector
    from srp_kb.sim.occupancy import OccupancyGrid
    from srp_kb.sim.world import World

    detect, from_world = Detector.detect, OccupancyGrid.from_world.__func__
    with pytest.MonkeyPatch.context() as mp, __import__("tempfile").TemporaryDirectory() as tmp:
        mp.setattr(Detector, "detect", lambda self, frame, world, *a, **k: detect(self, frame, _real(world), *a, **k))
        mp.setattr(OccupancyGrid, "from_world",
                   classmethod(lambda cls, world, *a, **k: from_world(cls, _real(world), *a, **k)))
        goal, _ = write_task(Path(tmp), index, 0)
        scene = load_scene(goal)
        with World.from_scene(scene, seed=0) as world:
            honest = _perceive(world, 3)
        with World.from_scene(scene, seed=0) as world:
            lied = _perceive(_Lying(world, (math.cos(direction), math.sin(direction)), rnd), 3)
    assert [(o.id, o.cls, o.pose, o.size) for o in lied.objects] == [(o.id, o.cls, o.pose, o.size)
                                                                     for o in honest.objects]
    assert lied.missed == honest.missed and lied.class_belief == honest.class_belief
    assert len(honest.objects) > 1
