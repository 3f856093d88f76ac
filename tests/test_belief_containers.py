"""The belief graph in and at containers: an object standing in a bowl or mug, estimated
from its visible top (a little low, a few mm off), is in it; an object just outside a rim
is not."""

from __future__ import annotations

import math

from hypothesis import given, settings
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
