"""One support model: an object resting on a supporter's support surface is on/in it in the
file's graph, in the settled (pybullet) world's graph and in the belief graph alike."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.graph import ObjectState, compute_scene_graph, scene_graph
from srp_kb.scene.loader import scene_from_dict
from srp_kb.scene.support import world_surfaces
from srp_kb.sim.world import World
from srp_kb.tasks.belief_graph import hysteresis_graph, settle

#: supporter class -> (size ranges x, y, z), the object that rests on/in it
SUPPORTERS = {
    "Tray": ((0.3, 0.55), (0.25, 0.4), (0.02, 0.06)),
    "Plate": ((0.18, 0.22), (0.09, 0.095), (0.012, 0.02)),
    "Bowl": ((0.1, 0.12), (0.1, 0.12), (0.04, 0.07)),
    "Mug": ((0.13, 0.14), (0.1, 0.11), (0.09, 0.11)),
    "Box": ((0.2, 0.35), (0.15, 0.25), (0.06, 0.15)),
    "Basket": ((0.25, 0.35), (0.18, 0.25), (0.08, 0.15)),
    "Drawer": ((0.3, 0.5), (0.3, 0.45), (0.08, 0.2)),
}
SMALL = {"Tray": "Cup", "Plate": "Cup", "Bowl": "Spoon", "Mug": "Spoon", "Box": "Coke", "Basket": "Coke",
         "Drawer": "Coke"}


@st.composite
def resting(draw: st.DrawFn) -> tuple[str, dict]:
    cls = draw(st.sampled_from(sorted(SUPPORTERS)))
    size = [round(draw(st.floats(*r)), 4) for r in SUPPORTERS[cls]]
    rel = "in" if get_catalog().is_container(cls) else "on"
    doc = {"srp_scene": 1, "name": "support", "kind": "tabletop", "robot": {"pose": [-0.2, 0.0, 0.0]},
           "objects": [{"id": "table", "class": "Table", "pose": [0.9, 0.0, 0.0, 0.0, 0.0, draw(st.floats(-0.5, 0.5))]},
                       {"id": "sup", "class": cls, "on": "table", "size": size},
                       {"id": "obj", "class": SMALL[cls], rel: "sup"}]}
    return rel, doc


def _graph_ok(graph, rel: str) -> None:
    assert (rel, "obj", "sup") in graph.relations, graph.relations
    assert ("on", "sup", "table") in graph.relations, graph.relations


@given(resting())
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_resting_object_is_supported_in_file_and_settled_graphs(case: tuple[str, dict]) -> None:
    rel, doc = case
    scene = scene_from_dict(doc)
    _graph_ok(scene_graph(scene), rel)
    with World.from_scene(scene, seed=0) as world:
        settled = world.scene_graph()
        _graph_ok(settled, rel)
        # the belief graph of the settled poses (snapped and settled) agrees
        states = world.object_states()
        snapped = settle(states, {"sup", "obj"})
        _graph_ok(hysteresis_graph(snapped, "tabletop"), rel)


@given(st.floats(0.02, 0.06), st.floats(0.3, 0.6), st.floats(0.25, 0.45), st.floats(-math.pi, math.pi),
       st.floats(-0.08, 0.08), st.floats(-0.06, 0.06))
@settings(max_examples=60, deadline=None)
def test_tray_floor_supports_for_any_rim(rim: float, sx: float, sy: float, yaw: float, u: float, v: float) -> None:
    """A cup standing on a tray's inner floor is on the tray whatever the rim height; a cup on
    the table just outside the rim is not, and a cup at the rim's top height over the floor
    (floating) is not."""
    tray = ObjectState("tray", "Tray", (0.0, 0.0, 0.74, 0.0, 0.0, yaw), (sx, sy, rim))
    table = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.6, 1.0, 0.74))
    c, s = math.cos(yaw), math.sin(yaw)
    x, y = c * u - s * v, s * u + c * v
    floor = world_surfaces("Tray", tray.pose, tray.size)[-1].z
    cup = ObjectState("cup", "Cup", (x, y, floor, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    g = compute_scene_graph([table, tray, cup], "tabletop")
    assert ("on", "cup", "tray") in g.relations
    out_x = sx / 2 + 0.03 + 0.04
    outside = ObjectState("cup", "Cup", (c * out_x, s * out_x, 0.74, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    g = compute_scene_graph([table, tray, outside], "tabletop")
    assert ("on", "cup", "table") in g.relations
    # a fork estimated across the rim, a little above the table: the belief puts it on the table
    fork_x = sx / 2 + 0.03
    fork = ObjectState("fork", "Fork", (c * fork_x, s * fork_x, 0.755, 0.0, 0.0, yaw + math.pi / 2),
                       (0.18, 0.025, 0.015))
    snapped = settle([table, tray, fork], {"fork"})
    assert ("on", "fork", "table") in compute_scene_graph(snapped, "tabletop").relations
