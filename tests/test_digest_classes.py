"""Which look-alike model explains the depth (models.digest_classes): on a real simulator
frame of one object whose detection carries its look-alike's label, the true class's model
scores higher on eq. 3.5 than the label's (a loofah is solid where a bowl is hollow, a
shampoo bottle flatter than a milk box, a spoon shorter than a fork)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.test_digest import _single_object_frame


@given(st.sampled_from([("Loofah", "Bowl"), ("Bowl", "Loofah"), ("Milk", "Shampoo"), ("Shampoo", "Milk"),
                        ("Spoon", "Fork")]),
       st.floats(0.68, 0.8), st.floats(-0.12, 0.12), st.floats(-math.pi, math.pi))
@settings(max_examples=6, deadline=None)
def test_the_true_class_model_explains_the_depth_better_than_the_label(pair, x, y, yaw):
    from models.digest import DigestConfig, estimate_scene, floor_object
    from srp_kb.scene.catalog import get_catalog

    true, label = pair
    frame, det, states = _single_object_frame(true, (x, y, 0.74, 0.0, 0.0, yaw))
    classes = get_catalog().object_classes
    scores = np.zeros(len(classes))
    scores[classes.index(label)], scores[classes.index(true)] = 0.75, 0.2
    det.scores, det.label, det.score = scores, label, 0.75
    cfg = DigestConfig(num_particles=64, iterations=40, roi_grid=(12, 12), lying_fraction=0.0,
                       score_lookalikes=True)
    res = estimate_scene(frame, [det], 1, cfg, seed=1, classes=classes, fixed=[states["table"], floor_object()])
    est = res.objects[0]
    assert est.cls == label and set(est.class_loglik) == {label, true}, est.class_loglik
    assert est.class_loglik[true] > est.class_loglik[label], est.class_loglik


def test_no_scores_without_a_look_alike_of_another_shape():
    """A coke whose belief gives a sprite (the same model) mass: nothing to compare."""
    from models.digest import EstimatedObject
    from models.digest_classes import lookalikes

    coke = EstimatedObject("c", "Coke", (0, 0, 0.74, 0, 0, 0), (0.066, 0.066, 0.122), {"Coke": 0.7, "Sprite": 0.25},
                           -1.0, 0, (0, 0, 1, 1))
    assert lookalikes(coke, 0.02) == []
    cup = EstimatedObject("c", "Mug", (0, 0, 0.74, 0, 0, 0), (0.12, 0.085, 0.095), {"Mug": 0.7, "Cup": 0.25,
                          "Plate": 0.01}, -1.0, 0, (0, 0, 1, 1))
    assert lookalikes(cup, 0.02) == ["Mug", "Cup"]


def test_the_planar_search_keeps_the_believed_height_roll_and_pitch():
    """refine_object's planar search (a surface resting where it is believed to) moves the
    object in x, y and yaw only, however the diffusion drifts."""
    from models.digest import DigestConfig, floor_object
    from models.digest_refine import refine_object

    frame, _, states = _single_object_frame("Plate", (0.74, 0.02, 0.74, 0.0, 0.0, 0.4))
    belief = (0.70, 0.05, 0.74, 0.0, 0.0, 0.0)
    cfg = DigestConfig(num_particles=64, iterations=20, roi_grid=(10, 10), sigma_pos=(0.02, 0.01),
                       support_penalty=0.0)
    est = refine_object([frame], "Plate", None, belief, [states["table"], floor_object()], cfg, seed=0, window=0.08)
    assert est is not None
    assert max(abs(a - b) for a, b in zip(est.pose[2:5], belief[2:5], strict=True)) < 1e-6, est.pose
