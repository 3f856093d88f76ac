"""Shelf boards in the support model: an object standing on any board of a shelf is on the
shelf in the file's graph, in the settled (pybullet) world's graph and in the belief graph
of a perturbed estimate alike; one floating between boards, or beside the shelf, is not."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.graph import ObjectState, compute_scene_graph, scene_graph
from srp_kb.scene.loader import scene_from_dict
from srp_kb.scene.shapes import SHELF_WALL, parts_for_shape, shelf_board_tops, support_surfaces
from srp_kb.scene.support import world_surfaces
from srp_kb.sim.world import World
from srp_kb.tasks.belief_graph import settle

SMALL = {"Cup": (0.08, 0.08, 0.1), "Coke": (0.066, 0.066, 0.122), "Milk": (0.095, 0.065, 0.2)}


@st.composite
def on_a_board(draw: st.DrawFn) -> tuple[ObjectState, ObjectState, int]:
    """A shelf of random size and yaw and an object upright on a random board of it."""
    size = (draw(st.floats(0.5, 1.2)), draw(st.floats(0.28, 0.45)), draw(st.floats(0.5, 2.0)))
    yaw = draw(st.floats(-math.pi, math.pi))
    shelf = ObjectState("shelf", "Shelf", (draw(st.floats(-2, 2)), draw(st.floats(-2, 2)), 0.0, 0.0, 0.0, yaw),
                        size)
    tops = shelf_board_tops(size[2])
    k = draw(st.integers(0, len(tops) - 1))
    cls = draw(st.sampled_from(sorted(SMALL)))
    osize = SMALL[cls]
    t = SHELF_WALL
    hx, hy = size[0] / 2 - t - osize[0] / 2 - 0.005, size[1] / 2 - t - osize[1] / 2 - 0.005
    u, v = draw(st.floats(-hx, hx)), draw(st.floats(-hy, hy)) + t / 2
    c, s = math.cos(yaw), math.sin(yaw)
    obj = ObjectState("obj", cls, (shelf.pose[0] + c * u - s * v, shelf.pose[1] + s * u + c * v, tops[k], 0.0, 0.0,
                                   yaw + draw(st.floats(-0.3, 0.3))), osize)
    return shelf, obj, k


def test_shelf_parts_and_boards() -> None:
    """The default shelf: boards at the bottom, the top and evenly between; parts within the box."""
    info = get_catalog().get("Shelf")
    assert info.shape == "shelf"
    tops = shelf_board_tops(info.size[2])
    assert tops[0] == SHELF_WALL and tops[-1] == info.size[2] and len(tops) == 4
    gaps = [b - a for a, b in zip(tops, tops[1:], strict=False)]
    assert max(gaps) - min(gaps) < 1e-9
    surfaces = support_surfaces("shelf", info.size)
    assert sorted(s.z for s in surfaces) == tops
    hx, hy, sz = info.size[0] / 2, info.size[1] / 2, info.size[2]
    for p in parts_for_shape("shelf", info.size):
        assert abs(p.centre[0]) + p.half_extents[0] <= hx + 1e-9
        assert abs(p.centre[1]) + p.half_extents[1] <= hy + 1e-9
        assert p.centre[2] - p.half_extents[2] >= 0 and p.centre[2] + p.half_extents[2] <= sz + 1e-9


@given(on_a_board(), st.floats(-0.012, 0.025), st.floats(-0.006, 0.006), st.floats(-0.006, 0.006),
       st.floats(-0.3, 0.3))
@settings(max_examples=40, deadline=None)
def test_object_on_any_board_is_on_the_shelf(case, dz: float, dx: float, dy: float, tilt: float) -> None:
    shelf, obj, k = case
    g = compute_scene_graph([shelf, obj], "building")
    assert g.supporter["obj"] == "shelf", (k, g.relations)
    # floating halfway between two boards it rests on nothing (the floor rule aside)
    tops = shelf_board_tops(shelf.size[2])
    if k + 1 < len(tops) and tops[k + 1] - tops[k] > 0.1:
        mid = ObjectState("obj", obj.cls, (*obj.pose[:2], tops[k] + 0.06, *obj.pose[3:]), obj.size)
        assert compute_scene_graph([shelf, mid], "tabletop").supporter["obj"] is None
    # a perceived estimate a little off (high, low, tilted): the belief graph puts it on the board
    est = ObjectState("obj", obj.cls, (obj.pose[0] + dx, obj.pose[1] + dy, obj.pose[2] + dz, tilt, 0.0, obj.pose[5]),
                      obj.size)
    snapped = settle([shelf, est], {"obj"})
    assert abs(snapped[-1].pose[2] - obj.pose[2]) < 1e-6, (dz, snapped[-1].pose)
    assert compute_scene_graph(snapped, "building").supporter["obj"] == "shelf"


def test_object_beside_a_shelf_is_on_the_floor() -> None:
    shelf = ObjectState("shelf", "Shelf", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.9, 0.35, 1.0))
    cup = ObjectState("cup", "Cup", (0.0, 0.175 + 0.06, 0.0, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    assert compute_scene_graph([shelf, cup], "building").supporter["cup"] == "floor"
    assert world_surfaces("Shelf", shelf.pose, shelf.size)[0].z == 1.0


@given(on_a_board())
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_board_support_in_file_and_settled_graphs(case) -> None:
    """A scene file with an object on a board: on the shelf in the file's graph and after the
    pybullet settle (the same board: it neither falls through nor moves)."""
    shelf, obj, k = case
    doc = {"srp_scene": 1, "name": "shelf", "kind": "tabletop",
           "robot": {"pose": [shelf.pose[0] + 3.0, shelf.pose[1] + 3.0, 0.0]},
           "objects": [{"id": "shelf", "class": "Shelf", "pose": list(shelf.pose), "size": list(shelf.size)},
                       {"id": "obj", "class": obj.cls, "pose": list(obj.pose)}]}
    scene = scene_from_dict(doc)
    assert ("on", "obj", "shelf") in scene_graph(scene).relations
    with World.from_scene(scene, seed=0) as world:
        assert ("on", "obj", "shelf") in world.scene_graph().relations, k
        settled = {s.id: s for s in world.object_states()}["obj"]
        assert abs(settled.pose[2] - obj.pose[2]) < 0.01
