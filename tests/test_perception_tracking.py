"""Belief tracking for do with DIGEST: resting-pose projection, relation hysteresis, the
action model, DIGEST seeded at a believed pose (a real simulator frame)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.tasks.belief_graph import apply_action, hysteresis_graph, settle

TABLE = ObjectState("table", "Table", (0.85, 0.0, 0.0, 0.0, 0.0, math.pi / 2), (1.2, 0.8, 0.74))
TRAY = ObjectState("tray", "Tray", (0.63, 0.0, 0.74, 0.0, 0.0, math.pi / 2), (0.45, 0.35, 0.02))


def test_settle_puts_a_tilted_floating_bowl_on_the_tray_floor_and_leaves_the_tray_alone():
    bowl = ObjectState("bowl", "Bowl", (0.62, 0.05, 0.772, -0.24, 0.1, 0.6), (0.095, 0.095, 0.055))
    plate = ObjectState("plate", "Plate", (0.63, -0.05, 0.748, 0.0, 0.0, 0.0), (0.2, 0.09, 0.015))
    spoon = ObjectState("spoon", "Spoon", (0.62, 0.05, 0.775, 0.0, 0.0, 0.0), (0.075, 0.02, 0.012))
    out = {o.id: o for o in settle([TABLE, TRAY, plate, bowl, spoon], {"tray", "plate", "bowl", "spoon"})}
    assert out["bowl"].pose[3:5] == (0.0, 0.0)
    assert out["bowl"].pose[2] == pytest.approx(0.748, abs=1e-6)         # the tray's inner floor
    assert out["tray"].pose == TRAY.pose                                  # not lifted onto the plate above it
    assert out["spoon"].pose == spoon.pose                                # inside the bowl: left as it is
    graph = compute_scene_graph(list(out.values()), "tabletop")
    assert graph.holds("on", "bowl", "tray") and not compute_scene_graph(
        [TABLE, TRAY, plate, bowl], "tabletop").holds("on", "bowl", "tray")


def test_hysteresis_keeps_a_believed_relation_within_the_tolerance_only():
    cup = ObjectState("cup", "Cup", (0.6, 0.0, 0.748, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    # gap 0.11 m: beyond the 0.10 of near, within 0.10 + 0.03
    mug = ObjectState("mug", "Mug", (0.6, 0.04 + 0.11 + 0.06, 0.748, 0.0, 0.0, 0.0), (0.12, 0.085, 0.095))
    objs = [TABLE, TRAY, cup, mug]
    strict = compute_scene_graph(objs, "tabletop")
    assert not strict.holds("near", "cup", "mug")
    prior = [("on", "cup", "tray"), ("on", "mug", "tray"), ("near", "cup", "mug"), ("on", "tray", "table")]
    assert hysteresis_graph(objs, "tabletop", prior=prior).holds("near", "cup", "mug")
    assert not hysteresis_graph(objs, "tabletop", prior=[r for r in prior if r[0] != "near"]).holds(
        "near", "cup", "mug")
    far = ObjectState("mug", "Mug", (0.6, 0.04 + 0.15 + 0.06, 0.748, 0.0, 0.0, 0.0), (0.12, 0.085, 0.095))
    assert not hysteresis_graph([TABLE, TRAY, cup, far], "tabletop", prior=prior).holds("near", "cup", "mug")
    # a supporter believed before is kept while the gap is within the support tolerance
    high = ObjectState("cup", "Cup", (0.6, 0.0, 0.748 + 0.034, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    assert compute_scene_graph([TABLE, TRAY, high], "tabletop").supporter["cup"] is None
    kept = hysteresis_graph([TABLE, TRAY, high], "tabletop", prior=[("on", "cup", "tray")])
    assert kept.holds("on", "cup", "tray") and "cup" in kept.clear
    assert hysteresis_graph(objs, "tabletop", prior=None) == strict


def test_hysteresis_lets_go_of_a_supporter_the_object_no_longer_rests_over():
    """A plate knocked off the tray lands on the table, its end still over the tray's rim:
    the footprints overlap and the heights are within the tolerance, but its centre is off
    the tray, so the believed on(plate, tray) is dropped."""
    # the tray spans x 0.455..0.805; the plate's centre 0.07 m beyond its edge, one end over it
    plate = ObjectState("plate", "Plate", (0.875, 0.0, 0.74, 0.0, 0.0, 0.0), (0.2, 0.09, 0.015))
    objs = [TABLE, TRAY, plate]
    graph = hysteresis_graph(objs, "tabletop", prior=[("on", "plate", "tray"), ("on", "tray", "table")])
    assert not graph.holds("on", "plate", "tray") and graph.holds("on", "plate", "table")
    inside = ObjectState("plate", "Plate", (0.75, 0.0, 0.748 + 0.03, 0.0, 0.0, 0.0), (0.2, 0.09, 0.015))
    assert hysteresis_graph([TABLE, TRAY, inside], "tabletop", prior=[("on", "plate", "tray")]).holds(
        "on", "plate", "tray")


def test_apply_action_is_the_effect_of_the_robots_own_actions():
    rel = [("near", "bowl", "cup"), ("on", "bowl", "table"), ("on", "cup", "table"), ("on", "tray", "table")]
    picked = apply_action(rel, "pick", ("cup", "table"))
    assert picked == [("on", "bowl", "table"), ("on", "tray", "table")]
    assert ("on", "cup", "tray") in apply_action(picked, "place_on", ("cup", "tray"))
    near = apply_action(picked, "place_near", ("cup", "bowl"))
    assert ("near", "bowl", "cup") in near and ("on", "cup", "table") in near


def test_refine_object_recovers_a_shifted_belief_from_a_real_frame():
    from models.digest import DigestConfig, floor_object
    from models.digest_refine import box_of_pose, refine_object
    from models.pose_metrics import object_model, pose_errors
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.model import Scene, SceneObject
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.navigation import look_at
    from srp_kb.sim.world import World

    cat = get_catalog()
    scene = Scene(name="one", kind="tabletop", robot=(0.0, 0.0, 0.0), objects=[
        SceneObject(id="table", cls="Table", pose=TABLE.pose, size=cat.get("Table").size),
        SceneObject(id="obj", cls="CrackerBox", pose=(0.75, -0.05, 0.74, 0.0, 0.0, 0.6),
                    size=cat.get("CrackerBox").size)])
    with World.from_scene(scene, seed=0) as world:
        look_at(world, (0.75, 0.0, 0.78))
        frame = Camera(world, 320, 240).capture()
        states = {s.id: s for s in world.object_states()}
    truth = states["obj"].pose
    belief = (truth[0] + 0.025, truth[1] - 0.02, truth[2], 0.0, 0.0, truth[5] + 0.25)
    assert box_of_pose(belief, states["obj"].size, frame.intrinsics, frame.T_world_cam) is not None
    cfg = DigestConfig(num_particles=96, iterations=40, roi_grid=(12, 12), sigma_pos=(0.01, 0.001),
                       sigma_rot=(0.1, 0.01), support_penalty=0.0)
    est = refine_object([frame], "CrackerBox", None, belief, [states["table"], floor_object()], cfg, seed=2)
    model = object_model("CrackerBox")
    before = pose_errors(belief, truth, model)
    after = pose_errors(est.pose, truth, model)
    assert after[0] < 0.012 and after[0] < before[0] / 2, (before, after)
    assert after[1] < 8.0, after
    assert np.isfinite(est.likelihood)
    again = refine_object([frame], "CrackerBox", None, belief, [states["table"], floor_object()], cfg, seed=2)
    assert again.pose == est.pose


def _est(cls, xy, belief, lik=0.0):
    from models.digest import EstimatedObject

    return EstimatedObject(cls.lower(), cls, (xy[0], xy[1], 0.74, 0.0, 0.0, 0.0), (0.066, 0.066, 0.122),
                           belief, lik, 0, (0, 0, 1, 1))


def test_look_alikes_merge_across_views_and_average_their_class_belief():
    from srp_kb.tasks.perception_digest import _merge

    views = [_est("Sprite", (0.5, 0.3), {"Sprite": 0.7, "Coke": 0.2}, -0.1),
             _est("Coke", (0.51, 0.3), {"Coke": 0.6, "Sprite": 0.3}, -0.2),
             _est("Sprite", (0.5, -0.3), {"Sprite": 0.9, "Coke": 0.05}, -0.1)]
    merged = _merge(views, 0.06)
    assert len(merged) == 2
    first = next(m for m in merged if m.pose[1] > 0)
    assert first.class_belief["Coke"] == pytest.approx(0.4) and first.class_belief["Sprite"] == pytest.approx(0.5)
    assert views[0].class_belief == {"Sprite": 0.7, "Coke": 0.2}        # inputs are not changed



@settings(max_examples=60, deadline=None)
@given(rim=st.floats(0.015, 0.06), side=st.sampled_from(["x-", "x+", "y-"]), cls=st.sampled_from(
    ["Coke", "Sprite", "Cup", "Mug", "Milk", "Bowl"]), out=st.floats(0.002, 0.034), along=st.floats(-0.6, 0.6),
    lift=st.floats(0.0, 0.012))
def test_hysteresis_lets_go_of_a_tray_when_the_object_stands_on_the_table_beside_it(rim, side, cls, out, along, lift):
    """An object knocked off a tray stands on the table beside it (its centre a few cm off the
    tray, its bottom within the tolerance of the rim tops, whatever their height): the robot's
    own place_on(obj, tray) is not kept against what it sees (the snack_a knock-off)."""
    from srp_kb.scene.catalog import get_catalog

    tray = ObjectState("tray", "Tray", TRAY.pose, (0.45, 0.35, rim))
    size = tuple(float(v) for v in get_catalog().get(cls).size)
    # the tray's frame: yaw pi/2, so its local x (0.45) runs along world y; its local +y side
    # faces the robot at the table's edge (no table beyond it), the other three have table
    hx, hy = 0.45 / 2, 0.35 / 2
    axis, sign = side[0], 1.0 if side[1] == "+" else -1.0
    local = (sign * (hx + out), along * hy) if axis == "x" else (along * hx, sign * (hy + out))
    x, y = TRAY.pose[0] - local[1], TRAY.pose[1] + local[0]
    obj = ObjectState("obj", cls, (x, y, 0.74 + lift, 0.0, 0.0, 0.3), size)
    objs = [TABLE, tray, obj]
    strict = compute_scene_graph(objs, "tabletop")
    graph = hysteresis_graph(objs, "tabletop", prior=[("on", "obj", "tray"), ("on", "tray", "table")])
    if strict.supporter["obj"] == "table":
        assert graph.holds("on", "obj", "table") and not graph.holds("on", "obj", "tray")
    # and where it does stand in the tray, the robot's belief is kept
    inside = ObjectState("obj", cls, (TRAY.pose[0], TRAY.pose[1] + along * 0.05, 0.74 + 0.008 + 0.025, 0, 0, 0), size)
    kept = hysteresis_graph([TABLE, tray, inside], "tabletop", prior=[("on", "obj", "tray")])
    assert kept.supporter["obj"] == "tray"
