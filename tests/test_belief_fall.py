"""Nothing at rest floats: an estimate fitted to what depth saw of an object (a loofah
labelled a bowl, its bowl floor on the loofah's top; a cup half hidden behind a box) with no
surface within ``drop`` under it falls onto the highest surface under its centre
(srp_kb.tasks.belief_graph.settle, ``max_fall``)."""

from __future__ import annotations

import math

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
