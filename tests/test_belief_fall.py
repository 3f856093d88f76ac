"""Nothing at rest floats: an estimate fitted to what depth saw of an object (a loofah
labelled a bowl, its bowl floor on the loofah's top; a cup half hidden behind a box) with no
surface within ``drop`` under it falls onto the highest surface under its centre
(srp_kb.tasks.belief_graph.settle, ``max_fall``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.tasks.belief_graph import settle

TABLE = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.6, 0.9, 0.74))
OBJECTS = [("Cup", (0.08, 0.08, 0.1)), ("Loofah", (0.09, 0.09, 0.07)), ("Milk", (0.07, 0.07, 0.2)),
           ("Spoon", (0.075, 0.02, 0.012)), ("Coke", (0.066, 0.066, 0.122))]


@given(st.sampled_from(OBJECTS), st.sampled_from(["table", "tray", "plate"]), st.floats(-0.5, 0.5),
       st.floats(-math.pi, math.pi), st.floats(0.045, 0.25), st.floats(0.02, 0.06), st.floats(-0.03, 0.03))
@settings(max_examples=80, deadline=None)
def test_an_unsupported_estimate_falls_onto_the_surface_under_it(obj, under, x, yaw, height, rim, off):
    """An object estimated 4.5-25 cm above the table, a rimmed tray's floor or a plate (its
    centre over it) ends on that supporter, resting on its surface."""
    cls, size = obj
    c, s = math.cos(yaw), math.sin(yaw)
    scene = [TABLE]
    top = 0.74
    if under == "tray":
        scene.append(ObjectState("tray", "Tray", (x, 0.1, 0.74, 0.0, 0.0, yaw), (0.45, 0.35, rim)))
        top = 0.74 + 0.008
    elif under == "plate":
        scene.append(ObjectState("plate", "Plate", (x, 0.1, 0.74, 0.0, 0.0, yaw), (0.25, 0.25, 0.015)))
        top = 0.755
    est = ObjectState("o", cls, (x + c * off, 0.1 + s * off, top + height, 0.0, 0.0, yaw), size)
    settled = settle([*scene, est], {"o"})
    g = compute_scene_graph(settled, "tabletop")
    assert ("on", "o", under) in g.relations, (g.relations, settled[-1].pose)


@given(st.floats(-0.5, 0.5), st.floats(0.35, 0.6))
@settings(max_examples=20, deadline=None)
def test_an_estimate_far_above_everything_does_not_fall(x, height):
    """Beyond ``max_fall`` (0.3 m) nothing is assumed: the estimate stays where it is."""
    est = ObjectState("o", "Cup", (x, 0.1, 0.74 + height, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    settled = settle([TABLE, est], {"o"})
    assert settled[-1].pose == est.pose


@given(st.sampled_from([("Cup", (0.08, 0.08, 0.1)), ("Mug", (0.12, 0.085, 0.095)), ("Coke", (0.066, 0.066, 0.122))]),
       st.booleans(), st.floats(-0.4, 0.4), st.floats(-math.pi, math.pi), st.floats(0.02, 0.085),
       st.floats(-0.02, 0.02), st.floats(-0.01, 0.01), st.floats(-0.004, 0.006))
@settings(max_examples=80, deadline=None)
def test_a_plate_fitted_at_the_height_of_what_stands_on_it_goes_under_it(obj, on_tray, x, yaw, lift, du, dv, cdz):
    """A plate hidden under a cup (mug, coke) seen only at its ends, estimated 2-8.5 cm too
    high (running into the cup) and a little off: the plate goes under the cup, on what
    holds it (the table or a rimmed tray), and the cup is on the plate."""
    cls, size = obj
    c, s = math.cos(yaw), math.sin(yaw)
    scene = [TABLE]
    base = 0.74
    under = "table"
    if on_tray:
        scene.append(ObjectState("tray", "Tray", (x, 0.1, 0.74, 0.0, 0.0, yaw), (0.45, 0.35, 0.04)))
        base, under = 0.748, "tray"
    plate_top = base + 0.015
    plate = ObjectState("plate", "Plate", (x + c * du - s * dv, 0.1 + s * du + c * dv, base + lift, 0.0, 0.0, yaw),
                        (0.2, 0.09, 0.015))
    cup = ObjectState("cup", cls, (x, 0.1, plate_top + cdz, 0.0, 0.0, yaw), size)
    settled = settle([*scene, plate, cup], {"plate", "cup"} | ({"tray"} if on_tray else set()))
    g = compute_scene_graph(settled, "tabletop")
    assert ("on", "cup", "plate") in g.relations and ("on", "plate", under) in g.relations, (
        g.relations, [o.pose for o in settled])


@given(st.floats(-0.4, 0.4), st.floats(-math.pi, math.pi), st.floats(0.0, 0.03), st.floats(-0.003, 0.003))
@settings(max_examples=40, deadline=None)
def test_a_plate_beside_a_cup_stays_beside_it(x, yaw, gap, dz):
    """A cup standing on the table just beside a plate (footprints at most touching a little):
    neither is put under the other."""
    c, s = math.cos(yaw), math.sin(yaw)
    plate = ObjectState("plate", "Plate", (x, 0.1, 0.74 + dz, 0.0, 0.0, yaw), (0.2, 0.09, 0.015))
    d = 0.045 + 0.04 + gap - 0.01                  # the cup's centre 1 cm inside the plate's side at most
    cup = ObjectState("cup", "Cup", (x - s * d, 0.1 + c * d, 0.74, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    settled = settle([TABLE, plate, cup], {"plate", "cup"})
    g = compute_scene_graph(settled, "tabletop")
    assert ("on", "cup", "table") in g.relations and ("on", "plate", "table") in g.relations, g.relations


@given(st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi), st.floats(-0.004, 0.03), st.floats(-0.12, 0.12),
       st.floats(-0.003, 0.004), st.booleans())
@settings(max_examples=80, deadline=None)
def test_a_cup_on_the_table_beside_a_tray_estimated_too_large_stays_on_the_table(x, yaw, out, along, dz, long_side):
    """The tray's class model (0.45 x 0.35) is larger than many trays: a cup standing on the
    table beside the real tray, its centre over the model's rim band or just beyond it, is
    on the table, never raised onto the model's rims."""
    from srp_kb.scene.catalog import get_catalog

    size = (0.45, 0.35, 0.02)
    floor = next(s for s in get_catalog().support_surfaces("Tray", size) if s.walled)
    c, s = math.cos(yaw), math.sin(yaw)
    tray = ObjectState("tray", "Tray", (x, 0.1, 0.74, 0.0, 0.0, yaw), size)
    u, v = (floor.half[0] + out, along) if long_side else (along * 0.7, floor.half[1] + out)
    cup = ObjectState("cup", "Cup", (x + c * u - s * v, 0.1 + s * u + c * v, 0.74 + dz, 0.0, 0.0, 0.0),
                      (0.08, 0.08, 0.1))
    settled = settle([TABLE, tray, cup], {"cup"})
    g = compute_scene_graph(settled, "tabletop")
    assert ("on", "cup", "table") in g.relations, (g.relations, settled[-1].pose)


@given(st.sampled_from([(1.571, 1.571), (1.571, 0.0), (0.0, 1.571), (-1.571, 0.3), (1.778, 1.016)]),
       st.floats(-0.4, 0.4), st.floats(-math.pi, math.pi), st.floats(0.03, 0.09), st.booleans())
@settings(max_examples=60, deadline=None)
def test_a_plate_estimated_on_its_edge_under_a_cup_is_laid_flat_under_it(tilt, x, yaw, lift, on_tray):
    """A plate hidden under a cup, fitted standing on its edge (seen only at its ends), its
    centre at the cup's height: laid on its face, it goes under the cup."""
    from scipy.spatial.transform import Rotation

    scene = [TABLE]
    base, under = 0.74, "table"
    if on_tray:
        scene.append(ObjectState("tray", "Tray", (x, 0.1, 0.74, 0.0, 0.0, yaw), (0.45, 0.35, 0.04)))
        base, under = 0.748, "tray"
    size = (0.2, 0.09, 0.015)
    r, p = tilt
    rot = Rotation.from_euler("xyz", (r, p, yaw)).as_matrix()
    centre = np.array([x, 0.1, base + lift])
    bottom = centre - rot[:, 2] * size[2] / 2
    plate = ObjectState("plate", "Plate", (*bottom, r, p, yaw), size)
    cup = ObjectState("cup", "Cup", (x + 0.01, 0.1 - 0.01, base + 0.015 + 0.003, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    settled = settle([*scene, plate, cup], {"plate", "cup"} | ({"tray"} if on_tray else set()))
    g = compute_scene_graph(settled, "tabletop")
    assert ("on", "cup", "plate") in g.relations and ("on", "plate", under) in g.relations, (
        g.relations, [o.pose for o in settled])


@settings(max_examples=40, deadline=None)
@given(thin=st.sampled_from(["Knife", "Fork", "Spoon", "TVRemote"]),
       upright=st.sampled_from(["Sprite", "Coke", "Milk", "Shampoo", "Pringles"]),
       dx=st.floats(-0.05, 0.05), dy=st.floats(-0.05, 0.05), yaw=st.floats(-math.pi, math.pi),
       on_top=st.booleans(), lift=st.floats(0.0, 0.1), tilt=st.floats(-0.1, 0.1))
def test_a_thin_object_under_a_standing_estimate_is_moved_out_from_under_it(thin, upright, dx, dy, yaw, on_top,
                                                                             lift, tilt):
    """A can standing on (or through) a fork's estimate: the fork, the less certain estimate,
    is moved out by the least shift along its own axes (within thin_push), so that no
    standing object rests on a fork in the belief; a fork beside a can is left alone."""
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.geometry import footprint
    from srp_kb.tasks.belief_graph import BeliefGraphConfig

    cat = get_catalog()
    tsize = tuple(float(v) for v in cat.get(thin).size)
    usize = tuple(float(v) for v in cat.get(upright).size)
    # estimates: the fork a little tilted, the can standing on it or floating over it
    fork = ObjectState("t", thin, (0.3, 0.0, 0.74, tilt, 0.0, yaw), tsize)
    stand = ObjectState("u", upright, (0.3 + dx, dy, 0.74 + (tsize[2] if on_top else 0.0) + lift, 0.0, tilt, 0.0), usize)
    out = {o.id: o for o in settle([TABLE, fork, stand], {"t", "u"})}
    ft, fu = footprint(out["t"].pose, tsize), footprint(out["u"].pose, usize)
    flat_fork = ObjectState("t", thin, (0.3, 0.0, 0.74, 0.0, 0.0, yaw), tsize)
    overlapped = footprint(flat_fork.pose, tsize).intersection(footprint(stand.pose, usize)).area > 1e-6
    moved = math.dist(out["t"].pose[:2], fork.pose[:2])
    assert out["u"].pose[:2] == stand.pose[:2]                  # the standing one is not moved
    if not overlapped:       # (laid flat about its box's centre, a fork tilted > 0.05 rad moves < 1 mm)
        assert moved < 1e-3
    elif moved > 0.0015:                                         # pushed out (+2 mm; settle's
        assert moved <= BeliefGraphConfig().thin_push + 0.003    # container fits move < 1 mm)
        assert ft.intersection(fu).area < 1e-6
    graph = compute_scene_graph(list(out.values()), "tabletop")
    if moved > 0.0015:
        assert graph.supporter["u"] == "table"
    # across the fork's width the least shift is at most half its width and the other's diagonal:
    # where that is within thin_push, a standing estimate never ends on the fork
    if overlapped and math.hypot(*usize[:2]) + min(tsize[:2]) <= 2 * BeliefGraphConfig().thin_push:
        assert ft.intersection(fu).area < 1e-6 and graph.supporter["u"] != "t"


def test_a_spoon_in_a_bowl_stays_in_it():
    bowl = ObjectState("bowl", "Bowl", (0.3, 0.0, 0.74, 0.0, 0.0, 0.0), (0.095, 0.095, 0.055))
    spoon = ObjectState("spoon", "Spoon", (0.3, 0.0, 0.75, 0.0, 0.0, 0.4), (0.075, 0.02, 0.012))
    out = {o.id: o for o in settle([TABLE, bowl, spoon], {"bowl", "spoon"})}
    assert out["spoon"].pose[:2] == spoon.pose[:2]


@settings(max_examples=30, deadline=None)
@given(thin=st.sampled_from(["Knife", "Fork", "Spoon", "TVRemote"]), roll=st.floats(0.9, 2.2),
       sign=st.sampled_from([1.0, -1.0]), yaw=st.floats(-math.pi, math.pi), z=st.floats(0.74, 0.78))
def test_a_thin_object_estimated_on_its_edge_is_laid_flat_keeping_its_heading(thin, roll, sign, yaw, z):
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.support import is_upright

    size = tuple(float(v) for v in get_catalog().get(thin).size)
    est = ObjectState("t", thin, (0.3, 0.1, z, sign * roll, 0.0, yaw), size)
    out = {o.id: o for o in settle([TABLE, est], {"t"})}["t"]
    assert is_upright(out.pose)
    assert abs(math.remainder(out.pose[5] - yaw, math.pi)) < 1e-6
    assert out.pose[2] == pytest.approx(0.74, abs=1e-6)
    assert math.dist(out.pose[:2], est.pose[:2]) < 0.02


def test_a_spoon_leaning_in_a_bowl_is_not_laid_flat_out_of_it():
    bowl = ObjectState("bowl", "Bowl", (0.3, 0.0, 0.74, 0.0, 0.0, 0.0), (0.095, 0.095, 0.055))
    spoon = ObjectState("spoon", "Spoon", (0.3, 0.0, 0.75, 0.0, 0.9, 0.4), (0.075, 0.02, 0.012))
    out = {o.id: o for o in settle([TABLE, bowl, spoon], {"bowl", "spoon"})}
    assert compute_scene_graph(list(out.values()), "tabletop").holds("in", "spoon", "bowl")


@settings(max_examples=40, deadline=None)
@given(thin=st.sampled_from(["Knife", "Fork", "Spoon", "TVRemote"]), yaw=st.floats(-math.pi, math.pi),
       roll=st.floats(-math.pi / 2, math.pi / 2), lift=st.floats(0.0, 0.1), in_bowl=st.booleans())
def test_a_thin_object_seen_off_its_rest_is_searched_again(thin, yaw, roll, lift, in_bowl):
    """belief_support.off_rest: a knife, fork, spoon or remote whose DIGEST estimate was tilted
    more than rest_tilt from flat, or whose box's lowest point was more than rest_lift above
    where it settled, is searched again on its surface (round 8's gen_28, gen_35, gen_47: on
    its edge 7-8 cm up, leaning on a rim); one seen flat at its rest, or one over a
    container (it may lean in it), is not."""
    from scipy.spatial.transform import Rotation

    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.geometry import z_range
    from srp_kb.tasks.belief_graph import BeliefGraphConfig
    from srp_kb.tasks.belief_support import off_rest

    cfg = BeliefGraphConfig()
    size = tuple(float(v) for v in get_catalog().get(thin).size)
    seen = ObjectState("t", thin, (0.3, 0.0, 0.74 + lift, roll, 0.0, yaw), size)
    objs = [TABLE, seen]
    if in_bowl:
        objs.append(ObjectState("bowl", "Bowl", (0.3, 0.0, 0.74, 0.0, 0.0, 0.0), (0.095, 0.095, 0.055)))
    out = {o.id: o for o in settle(objs, {"t"})}
    got = off_rest(seen, out, "t", cfg.rest_lift, cfg.rest_tilt)
    tilt = math.acos(min(abs(Rotation.from_euler("xyz", (roll, 0.0, yaw)).as_matrix()[2, 2]), 1.0))
    raised = z_range(seen.pose, size)[0] - z_range(out["t"].pose, size)[0]
    if in_bowl:
        assert not got
    elif tilt > cfg.rest_tilt + 1e-6 or raised > cfg.rest_lift + 1e-6:
        assert got
    elif tilt < cfg.rest_tilt - 1e-6 and raised < cfg.rest_lift - 1e-6:
        assert not got
    if abs(roll) < 0.05 and lift < 0.003:                 # flat at its rest
        assert not got
