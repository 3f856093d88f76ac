"""The belief graph in and at containers: an object standing in a bowl or mug, estimated
from its visible top (a little low, a few mm off), is in it; an object just outside a rim
is not."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.tasks.belief_graph import settle

TABLE = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.6, 0.9, 0.74))


@given(st.sampled_from([("Bowl", "Coke", (0.066, 0.066, 0.122)), ("Bowl", "Spoon", (0.075, 0.02, 0.012)),
                        ("Mug", "Spoon", (0.075, 0.02, 0.012))]),
       st.floats(-0.5, 0.5), st.floats(-math.pi, math.pi), st.floats(-0.004, 0.004), st.floats(-0.004, 0.004),
       st.floats(-0.025, 0.01), st.floats(-math.pi, math.pi), st.floats(-0.05, 0.05))
@settings(max_examples=80, deadline=None)
def test_object_in_a_container_is_in_it(case, x: float, yaw: float, dx: float, dy: float, dz: float,
                                        oyaw: float, tilt: float) -> None:
    ccls, ocls, osize = case
    csize = (0.095, 0.095, 0.055) if ccls == "Bowl" else (0.12, 0.085, 0.095)
    cont = ObjectState("c", ccls, (x, 0.1, 0.74, 0.0, 0.0, yaw), csize)
    # the body's centre (a mug's body sits at its -x end)
    off = 0.0 if ccls == "Bowl" else -csize[0] / 2 + csize[1] / 2
    cx, cy = x + math.cos(yaw) * off, 0.1 + math.sin(yaw) * off
    if ocls == "Spoon":   # a spoon lies in the cavity along its bottom
        oyaw = yaw if ccls == "Mug" else oyaw
    floor = 0.74 + 0.004
    est = ObjectState("o", ocls, (cx + dx, cy + dy, floor + dz, tilt, 0.0, oyaw), osize)
    snapped = settle([TABLE, cont, est], {"o"})
    g = compute_scene_graph(snapped, "tabletop")
    assert ("in", "o", "c") in g.relations, (g.relations, snapped[-1].pose)


@given(st.floats(0.02, 0.06), st.floats(0.025, 0.04), st.floats(-0.01, 0.012), st.floats(-0.1, 0.1))
@settings(max_examples=60, deadline=None)
def test_object_just_outside_a_rim_is_on_the_table(rim: float, gap: float, dz: float, along: float) -> None:
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, 0.0), (0.45, 0.35, rim))
    # a fork lying parallel to the tray's +x rim, ``gap`` outside it, estimated a little high or low
    fork = ObjectState("fork", "Fork", (along, 0.175 + gap + 0.0125, 0.74 + dz, 0.0, 0.0, 0.0),
                       (0.18, 0.025, 0.015))
    g = compute_scene_graph(settle([TABLE, tray, fork], {"fork"}), "tabletop")
    assert ("on", "fork", "table") in g.relations, g.relations
    # and a coke just outside a bowl's wall is on the table, near the bowl
    bowl = ObjectState("bowl", "Bowl", (0.5, 0.2, 0.74, 0.0, 0.0, 0.0), (0.095, 0.095, 0.055))
    coke = ObjectState("coke", "Coke", (0.5 + 0.0475 + gap / 2 + 0.033, 0.2, 0.74 + dz, 0.0, 0.0, 0.0),
                       (0.066, 0.066, 0.122))
    g = compute_scene_graph(settle([TABLE, bowl, coke], {"coke"}), "tabletop")
    assert ("on", "coke", "table") in g.relations and ("near", "bowl", "coke") in g.relations, g.relations


@given(st.floats(0.36, 0.5), st.floats(0.28, 0.36), st.floats(0.02, 0.06), st.floats(-math.pi, math.pi),
       st.sampled_from([("Cup", (0.08, 0.08, 0.1)), ("Coke", (0.066, 0.066, 0.122)), ("Fork", (0.18, 0.025, 0.015)),
                        ("Milk", (0.095, 0.065, 0.2))]),
       st.floats(-1, 1), st.floats(-1, 1), st.floats(-0.015, 0.015), st.floats(-0.015, 0.015),
       st.floats(-0.012, 0.015), st.floats(-0.1, 0.1), st.floats(-0.1, 0.1))
@settings(max_examples=80, deadline=None)
def test_object_inside_a_rimmed_tray_is_on_it(sx: float, sy: float, rim: float, yaw: float, case, fu: float,
                                              fv: float, du: float, dv: float, dz: float, tilt: float,
                                              dyaw: float) -> None:
    """An object standing on a tray's inner floor anywhere up to 5 mm from the rims, estimated
    1.5 cm off sideways (through a rim), sunk into the base or a little high, tilted: after
    the resting-pose projection it is on the tray (not on the table near it)."""
    cls, size = case
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, yaw), (sx, sy, rim))
    hu, hv = sx / 2 - 0.015 - size[0] / 2, sy / 2 - 0.015 - size[1] / 2
    u, v = fu * hu + du, fv * hv + dv
    c, s = math.cos(yaw), math.sin(yaw)
    est = ObjectState("o", cls, (c * u - s * v, s * u + c * v, 0.748 + dz, tilt, 0.0, yaw + dyaw), size)
    snapped = settle([TABLE, tray, est], {"o"})
    g = compute_scene_graph(snapped, "tabletop")
    assert ("on", "o", "tray") in g.relations, (g.relations, snapped[-1].pose)
    assert abs(snapped[-1].pose[2] - 0.748) < 1e-6


@given(st.sampled_from([("Bowl", "Spoon", (0.075, 0.02, 0.012)), ("Bowl", "Coke", (0.066, 0.066, 0.122))]),
       st.booleans(), st.floats(-math.pi, math.pi), st.floats(-0.008, 0.03), st.floats(-0.006, 0.006),
       st.floats(-0.006, 0.006), st.floats(-0.01, 0.02), st.floats(-math.pi, math.pi))
@settings(max_examples=60, deadline=None)
def test_a_container_never_rests_on_what_stands_in_it(case, on_tray: bool, yaw: float, dz: float, dx: float,
                                                      dy: float, odz: float, oyaw: float) -> None:
    """A bowl (on the table or a tray) with a spoon or coke in it, both estimated together a
    little high or low: the bowl rests on its supporter, not on its own content, and the
    content is in the bowl (the generated-scene failure: a bowl lifted onto its spoon)."""
    ccls, ocls, osize = case
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, yaw), (0.45, 0.35, 0.03))
    floor = 0.748 if on_tray else 0.74
    x, y = (0.0, 0.0) if on_tray else (0.5, 0.2)
    bowl = ObjectState("bowl", ccls, (x, y, floor + dz, 0.0, 0.0, yaw), (0.095, 0.095, 0.055))
    obj = ObjectState("o", ocls, (x + dx, y + dy, floor + 0.004 + dz + odz, 0.0, 0.0, oyaw), osize)
    snapped = settle([TABLE, tray, bowl, obj], {"bowl", "o"})
    g = compute_scene_graph(snapped, "tabletop")
    assert ("on", "bowl", "tray" if on_tray else "table") in g.relations, (g.relations, snapped)
    assert ("in", "o", "bowl") in g.relations, (g.relations, snapped)


@given(st.floats(0.02, 0.06), st.floats(-math.pi, math.pi), st.floats(-0.008, 0.008), st.floats(-0.012, 0.01),
       st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
@settings(max_examples=60, deadline=None)
def test_a_tray_never_rests_on_the_plate_it_holds(rim: float, yaw: float, tdz: float, pdz: float, u: float,
                                                  v: float) -> None:
    """A tray and the plate on it estimated together, the plate sunk into the tray's base:
    the tray is on the table and the plate on the tray (a generated-scene failure: on(tray, plate))."""
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74 + max(tdz, 0.0), 0.0, 0.0, yaw), (0.45, 0.35, rim))
    c, s = math.cos(yaw), math.sin(yaw)
    plate = ObjectState("plate", "Plate", (c * u - s * v, s * u + c * v, 0.748 + pdz, 0.0, 0.0, yaw), (0.2, 0.09, 0.015))
    g = compute_scene_graph(settle([TABLE, tray, plate], {"tray", "plate"}), "tabletop")
    assert ("on", "tray", "table") in g.relations and ("on", "plate", "tray") in g.relations, g.relations


@given(st.sampled_from([("Bowl", (0.095, 0.095, 0.055)), ("Mug", (0.12, 0.085, 0.095))]),
       st.floats(-0.5, 0.5), st.floats(-math.pi, math.pi), st.floats(0.0, 2 * math.pi), st.floats(0.0, 1.0),
       st.floats(-math.pi, math.pi), st.floats(-0.02, 0.008))
@settings(max_examples=80, deadline=None)
def test_a_spoon_estimated_centimetres_off_in_a_bowl_is_still_in_it(case, x: float, yaw: float, direction: float,
                                                                    frac: float, oyaw: float, dz: float) -> None:
    """The spoon of generated task 2: its estimate (the wall hides most of it) 2-3 cm off the
    bowl's centre, its end poking out of the bowl's footprint; its centre still over the inner
    floor, so it is in the bowl (moved back within it), not on the tray beside it."""
    from srp_kb.scene.catalog import get_catalog

    ccls, csize = case
    cont = ObjectState("c", ccls, (x, 0.1, 0.74, 0.0, 0.0, yaw), csize)
    area = get_catalog().support_area(ccls, csize, "in")
    r = 0.97 * frac * area.radius                      # anywhere over the inner floor
    lu, lv = area.centre[0] + r * math.cos(direction), area.centre[1] + r * math.sin(direction)
    cx, cy = x + math.cos(yaw) * lu - math.sin(yaw) * lv, 0.1 + math.sin(yaw) * lu + math.cos(yaw) * lv
    spoon = ObjectState("o", "Spoon", (cx, cy, 0.744 + dz, 0.0, 0.0, oyaw), (0.075, 0.02, 0.012))
    snapped = settle([TABLE, cont, spoon], {"o"})
    g = compute_scene_graph(snapped, "tabletop")
    assert ("in", "o", "c") in g.relations, (g.relations, snapped[-1].pose)
    moved = math.hypot(snapped[-1].pose[0] - cx, snapped[-1].pose[1] - cy)
    assert moved <= 0.04 + 1e-9


@given(st.floats(0.36, 0.5), st.floats(0.28, 0.36), st.floats(0.025, 0.06), st.floats(-math.pi, math.pi),
       st.floats(-0.035, 0.035), st.floats(-0.035, 0.035), st.floats(-1, 1), st.floats(-1, 1), st.booleans(),
       st.floats(-0.008, 0.004))
@settings(max_examples=80, deadline=None)
# found in CI-like runs when the generator took the plate's half length as 0.09 m (its true
# plate then poked 1 cm into the rim): the smallest tray, the plate turned against its wall
@example(0.36, 0.28, 0.03125, 2.043605964111385, 0.0037172855640200397, 0.0, 0.00390625, 0.9893636471379055,
         True, 0.0)
def test_a_tray_estimated_off_under_its_plate_and_cup_still_holds_them(sx: float, sy: float, rim: float, yaw: float,
                                                                        tu: float, tv: float, fu: float, fv: float,
                                                                        turned: bool, dz: float) -> None:
    """Generated task 5: a tray mostly hidden under a plate with a cup on it is estimated up
    to 3.5 cm off, so that the well-seen plate pokes through its rim and sits on the table;
    the support model moves the tray under what stands inside its walls: the plate is on the
    tray and the cup on the plate."""
    tray_true = (0.0, 0.0)
    plate_size, cup_size = (0.2, 0.09, 0.015), (0.08, 0.08, 0.1)
    pyaw = yaw + (math.pi / 2 if turned else 0.0)
    pu, pv = (0.1, 0.045) if not turned else (0.045, 0.1)   # the plate's half extents in the tray's frame
    hu, hv = sx / 2 - 0.012 - pu, sy / 2 - 0.012 - pv      # the true plate within the walls
    u, v = fu * max(hu, 0.0), fv * max(hv, 0.0)
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = tray_true[0] + c * u - s * v, tray_true[1] + s * u + c * v
    tray = ObjectState("tray", "Tray", (c * tu - s * tv, s * tu + c * tv, 0.74, 0.0, 0.0, yaw), (sx, sy, rim))
    plate = ObjectState("plate", "Plate", (px, py, 0.748 + dz, 0.0, 0.0, pyaw), plate_size)
    cup = ObjectState("cup", "Cup", (px, py, 0.763 + dz, 0.0, 0.0, 0.0), cup_size)
    snapped = settle([TABLE, tray, plate, cup], {"tray", "plate", "cup"})
    g = compute_scene_graph(snapped, "tabletop")
    assert ("on", "plate", "tray") in g.relations and ("on", "cup", "plate") in g.relations, (g.relations, snapped)
    t = snapped[1]
    assert math.hypot(t.pose[0] - tray.pose[0], t.pose[1] - tray.pose[1]) <= 0.04 * math.sqrt(2) + 1e-9


@given(st.floats(-math.pi, math.pi), st.floats(-0.04, 0.04), st.floats(-0.07, 0.07), st.floats(-0.05, 0.05),
       st.floats(-0.004, 0.004), st.floats(0.0, 0.03), st.booleans())
@settings(max_examples=80, deadline=None)
def test_a_plate_estimated_off_under_its_cup_still_holds_it(yaw: float, pu: float, pv: float, cu: float,
                                                           dz: float, gap: float, on_tray: bool) -> None:
    """The shipped breakfast: a cup on a plate hides most of the plate, whose estimate is up
    to 7 cm off across its width, so that the cup's centre is beside it; the cup stands at the plate's top
    height, so it is on the plate.  A cup standing beside the plate (at the plate's bottom
    height, ``gap`` from it) stays beside it."""
    base = 0.748 if on_tray else 0.74
    objs = [TABLE]
    if on_tray:
        objs.append(ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, yaw), (0.45, 0.35, 0.02)))
    c, s = math.cos(yaw), math.sin(yaw)
    cu = max(-0.05, min(0.05, cu))
    cup_xy = (c * cu, s * cu)                                   # the true cup, over the true plate's middle
    plate = ObjectState("plate", "Plate", (c * pu - s * pv, s * pu + c * pv, base + dz, 0.0, 0.0, yaw),
                        (0.2, 0.09, 0.015))
    cup = ObjectState("cup", "Cup", (*cup_xy, base + 0.015, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    movable = {"plate", "cup"} | ({"tray"} if on_tray else set())
    g = compute_scene_graph(settle([*objs, plate, cup], movable), "tabletop")
    assert ("on", "cup", "plate") in g.relations, g.relations
    # beside it on what holds the plate: not moved onto it
    v = 0.045 + 0.04 + gap + 0.005
    beside = ObjectState("cup", "Cup", (-s * v, c * v, base, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    plate0 = replace(plate, pose=(0.0, 0.0, base, 0.0, 0.0, yaw))
    g = compute_scene_graph(settle([*objs, plate0, beside], movable), "tabletop")
    assert ("on", "cup", "tray" if on_tray else "table") in g.relations, g.relations


@given(st.floats(0.025, 0.06), st.floats(-math.pi, math.pi), st.floats(-0.005, 0.01), st.floats(-1, 1),
       st.floats(-1, 1))
@settings(max_examples=60, deadline=None)
def test_a_tray_fitted_to_rims_higher_than_its_model_still_stands_on_the_table(rim: float, yaw: float, dz: float,
                                                                               fu: float, fv: float) -> None:
    """Generated task 4: DIGEST fits the Tray model (2 cm rims) to a tray with rims up to 6 cm
    high, so the estimate sits up to 4 cm above the table; it rests on the table, and what
    stands on its inner floor is on it, not on the table under it."""
    model = (0.45, 0.35, 0.02)
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74 + (rim - model[2]) + dz, 0.0, 0.0, yaw), model)
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = fu * 0.12, fv * 0.08
    cup = ObjectState("cup", "Cup", (c * u - s * v, s * u + c * v, 0.748, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    g = compute_scene_graph(settle([TABLE, tray, cup], {"tray", "cup"}), "tabletop")
    assert ("on", "tray", "table") in g.relations and ("on", "cup", "tray") in g.relations, g.relations


@given(st.sampled_from([("Bowl", "Coke"), ("Bowl", "Cup"), ("Bowl", "Spoon"), ("Mug", "Coke"), ("Mug", "Spoon")]),
       st.booleans(), st.floats(-math.pi, math.pi), st.sampled_from([-1.0, 1.0]), st.floats(-0.3, 0.3),
       st.floats(-math.pi, math.pi), st.floats(0.0, 2 * math.pi), st.floats(0.0, 1.0), st.floats(-0.004, 0.006))
@settings(max_examples=80, deadline=None)
def test_a_container_estimated_on_its_side_around_what_it_holds_stands_under_it(case, on_tray, yaw, side, tilt,
                                                                               oyaw, direction, off, odz):
    """Round 8's gen_45: a bowl holding a coke, seen only at its rim around the coke, was fitted
    on its side beside it (roll 1.86) and the coke came out on the tray next to it. Here a
    bowl or mug holds a coke, cup or spoon (on the table or a tray); the container's estimate
    lies on its side (roll a quarter turn +- 0.3 rad) over the object, its box centre up to
    2 cm off the object's: the container stands upright, the object is in it, and the
    container on its supporter."""
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    ccls, ocls = case
    csize, osize = (tuple(float(v) for v in cat.get(c).size) for c in (ccls, ocls))
    area = cat.support_area(ccls, csize, "in")
    off *= area.radius - min(osize[:2]) / 2 - 1e-4     # as far off as an upright container holding it could be
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, 0.3), (0.45, 0.35, 0.03))
    floor = 0.748 if on_tray else 0.74
    x, y = (0.02, -0.01) if on_tray else (0.5, 0.2)
    # the container on its side: its box centre `off` from the object's axis, its bottom on the floor
    roll = side * math.pi / 2 + tilt
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", (roll, 0.0, yaw)).as_matrix()
    centre = np.array([x + off * math.cos(direction), y + off * math.sin(direction),
                       floor + abs(rot[2] @ (np.array(csize) / 2))])
    bottom_centre = centre - rot[:, 2] * csize[2] / 2
    cont = ObjectState("c", ccls, (*map(float, bottom_centre), roll, 0.0, yaw), csize)
    obj = ObjectState("o", ocls, (x, y, floor + 0.004 + odz, 0.0, 0.0, oyaw), osize)
    snapped = {o.id: o for o in settle([TABLE, tray, cont, obj], {"c", "o"})}
    g = compute_scene_graph(list(snapped.values()), "tabletop")
    assert abs(snapped["c"].pose[3]) < 1e-9 and abs(snapped["c"].pose[4]) < 1e-9, snapped["c"]
    assert ("in", "o", "c") in g.relations, (g.relations, snapped)
    assert ("on", "c", "tray" if on_tray else "table") in g.relations, (g.relations, snapped)


@given(st.floats(-math.pi, math.pi), st.floats(0.012, 0.3), st.floats(0.0, 2 * math.pi))   # on the table
@settings(max_examples=30, deadline=None)
def test_a_container_on_its_side_beside_an_object_stays_on_its_side(yaw, dist, direction):
    """A bowl lying on its side with a coke standing clear of it, or overlapping it off the axis an
    upright bowl holding it would have (round 9's gen_10: a mug), is not stood up under it."""
    bowl = ObjectState("bowl", "Bowl", (0.3, 0.0, 0.74 + 0.0475, math.pi / 2, 0.0, yaw), (0.095, 0.095, 0.055))
    coke = ObjectState("coke", "Coke", (0.3 + dist * math.cos(direction), dist * math.sin(direction), 0.74,
                                        0.0, 0.0, 0.0), (0.066, 0.066, 0.122))
    snapped = {o.id: o for o in settle([TABLE, bowl, coke], {"bowl", "coke"})}
    assert abs(abs(snapped["bowl"].pose[3]) - math.pi / 2) < 1e-9
    g = compute_scene_graph(list(snapped.values()), "tabletop")
    assert ("on", "coke", "table") in g.relations
