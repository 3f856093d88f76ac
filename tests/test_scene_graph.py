"""Scene graphs (CONTRACT section 2): invariants by hypothesis, lying objects, RDF round trip."""

from __future__ import annotations

import math

import networkx as nx
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from rdflib import Graph
from rdflib.compare import isomorphic

from srp_kb.scene.catalog import CONTAINER_CLASSES, get_catalog
from srp_kb.scene.geometry import footprint, z_range
from srp_kb.scene.graph import FLOOR, NEAR_GAP, SUPPORT_TOL, ObjectState, compute_scene_graph
from srp_kb.scene.rdf import scene_graph_from_rdf, scene_graph_to_rdf

CLASSES = ["Table", "Tray", "Plate", "Cup", "Bowl", "Box", "Coke", "Spoon", "Laptop", "Mug",
           "Cereal", "Counter"]


@st.composite
def stacks(draw: st.DrawFn) -> list[ObjectState]:
    """Random stacks: each object rests on an earlier one (top, or inner floor of a container),
    upright or rolled onto its side, or stands on the ground."""
    cat = get_catalog()
    n = draw(st.integers(2, 7))
    objects: list[ObjectState] = []
    for i in range(n):
        cls = draw(st.sampled_from(CLASSES))
        size = cat.get(cls).size
        lying = draw(st.booleans()) and cls in ("Coke", "Cup", "Cereal", "Spoon")
        yaw = draw(st.floats(-math.pi, math.pi))
        if not objects or draw(st.integers(0, 4)) == 0:
            x = draw(st.floats(-2, 2))
            y = draw(st.floats(-2, 2))
            base = 0.0
        else:
            parent = draw(st.sampled_from(objects))
            dx = draw(st.floats(-0.1, 0.1))
            dy = draw(st.floats(-0.1, 0.1))
            x, y = parent.pose[0] + dx, parent.pose[1] + dy
            bottom, top = z_range(parent.pose, parent.size)
            inside = parent.cls in CONTAINER_CLASSES and draw(st.booleans())
            base = bottom + 0.01 if inside else top
        roll = math.pi / 2 if lying else 0.0
        z = base + (size[1] / 2 if lying else 0.0)
        objects.append(ObjectState(f"o{i}", cls, (x, y, z, roll, 0.0, yaw), size))
    return objects


def transform(objects: list[ObjectState], dx: float, dy: float, dz: float, theta: float) -> list[ObjectState]:
    c, s = math.cos(theta), math.sin(theta)
    out = []
    for o in objects:
        x, y, z, r, p, yaw = o.pose
        out.append(ObjectState(o.id, o.cls, (c * x - s * y + dx, s * x + c * y + dy, z + dz, r, p,
                                             yaw + theta), o.size))
    return out


def clear_of_thresholds(objects: list[ObjectState]) -> bool:
    """No pair sits within 1e-6 of a decision threshold (2 cm support, 10 cm near)."""
    prints = [footprint(o.pose, o.size) for o in objects]
    heights = [z_range(o.pose, o.size) for o in objects]
    for i in range(len(objects)):
        for j in range(len(objects)):
            if i == j:
                continue
            if abs(abs(heights[j][1] - heights[i][0]) - SUPPORT_TOL) < 1e-6:
                return False
            if abs(prints[i].distance(prints[j]) - NEAR_GAP) < 1e-6:
                return False
            inter = prints[i].intersection(prints[j]).area
            if 0 < inter < 1e-6:
                return False
            spill = prints[i].difference(prints[j]).area
            if 1e-7 < spill < 1e-3:
                return False
        if 0 < abs(heights[i][0]) - SUPPORT_TOL < 1e-6:
            return False
    return True


FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(stacks(), st.floats(-20, 20), st.floats(-20, 20), st.floats(0, 1), st.floats(-math.pi, math.pi),
       st.sampled_from(["tabletop", "building"]))
def test_graph_unchanged_by_translation_and_turn_about_z(objects, dx, dy, dz, theta, kind) -> None:
    if kind == "building":
        dz = 0.0  # the floor is at z = 0: building scenes move in the plane only
    assume(clear_of_thresholds(objects))
    moved = transform(objects, dx, dy, dz, theta)
    assume(clear_of_thresholds(moved))
    a = compute_scene_graph(objects, kind)
    b = compute_scene_graph(moved, kind)
    assert a.relations == b.relations
    assert a.clear == b.clear
    assert a.supporter == b.supporter


@FAST
@given(stacks(), st.sampled_from(["tabletop", "building"]))
def test_support_is_acyclic_with_at_most_one_supporter(objects, kind) -> None:
    g = compute_scene_graph(objects, kind)
    support = nx.DiGraph([(a, b) for rel, a, b in g.relations if rel in ("on", "in")])
    assert nx.is_directed_acyclic_graph(support)
    for node in support:
        assert support.out_degree(node) <= 1
    for rel, a, b in g.relations:
        if rel in ("on", "in"):
            assert g.supporter[a] == b
            assert (rel == "in") == (b != FLOOR and dict((o.id, o.cls) for o in objects)[b]
                                      in CONTAINER_CLASSES)
        else:
            assert rel == "near" and a < b and g.supporter[a] == g.supporter[b] is not None


@FAST
@given(stacks())
def test_clear_iff_nothing_on_or_in(objects) -> None:
    g = compute_scene_graph(objects, "tabletop")
    for o in objects:
        carried = any(rel in ("on", "in") and b == o.id for rel, _a, b in g.relations)
        assert (o.id in g.clear) == (not carried)


@FAST
@given(stacks(), st.sampled_from(["tabletop", "building"]))
def test_scene_to_rdf_to_scene_graph_is_the_same_graph(objects, kind) -> None:
    g = compute_scene_graph(objects, kind)
    rdf = scene_graph_to_rdf(g, objects, "hyp")
    again = Graph().parse(data=rdf.serialize(format="turtle"), format="turtle")
    assert isomorphic(rdf, again)  # Turtle export then import: the same graph
    name, back_objects, back = scene_graph_from_rdf(again)
    assert name == "hyp"
    assert back == g
    assert sorted(back_objects, key=lambda o: o.id) == sorted(objects, key=lambda o: o.id)
    assert compute_scene_graph(back_objects, kind) == g


def test_lying_objects_show_their_footprint_and_height() -> None:
    coke = ObjectState("coke", "Coke", (0.0, 0.0, 0.74 + 0.033, math.pi / 2, 0.0, 0.0),
                       (0.066, 0.066, 0.122))
    bottom, top = z_range(coke.pose, coke.size)
    assert bottom == pytest.approx(0.74) and top - bottom == pytest.approx(0.066)
    fp = footprint(coke.pose, coke.size)
    minx, miny, maxx, maxy = fp.bounds
    assert maxx - minx == pytest.approx(0.066) and maxy - miny == pytest.approx(0.122)
    table = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.2, 0.8, 0.74))
    cup_on_side = ObjectState("cup", "Cup", (0.0, 0.3, 0.74, 0.0, 0.0, 0.0), (0.08, 0.08, 0.10))
    g = compute_scene_graph([table, coke, cup_on_side], "tabletop")
    assert g.holds("on", "coke", "table")
    # the lying can reaches y in [-0.122, 0]; the cup starts at 0.26: a 0.26 m gap, not near
    assert not g.holds("near", "coke", "cup")
    # standing upright at the same place, it would be taller: a laptop on it is not on the table
    laptop = ObjectState("laptop", "Laptop", (0.0, -0.05, 0.74 + 0.066, 0.0, 0.0, 0.0), (0.33, 0.23, 0.02))
    g = compute_scene_graph([table, coke, laptop], "tabletop")
    assert g.holds("on", "laptop", "coke") and "coke" not in g.clear


def test_supporter_rules() -> None:
    cat = get_catalog()
    table = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), cat.get("Table").size)
    box = ObjectState("box", "Box", (0.3, 0.0, 0.74, 0.0, 0.0, 0.0), cat.get("Box").size)
    coke = ObjectState("coke", "Coke", (0.3, 0.0, 0.75, 0.0, 0.0, 0.0), cat.get("Coke").size)
    floating = ObjectState("cup", "Cup", (-0.3, 0.0, 0.80, 0.0, 0.0, 0.0), cat.get("Cup").size)
    near = ObjectState("plate", "Plate", (0.3, 0.24, 0.74, 0.0, 0.0, 0.0), cat.get("Plate").size)
    g = compute_scene_graph([table, box, coke, floating, near], "building")
    assert g.supporter == {"table": FLOOR, "box": "table", "coke": "box", "cup": None,
                           "plate": "table"}
    assert g.holds("in", "coke", "box") and g.holds("on", "box", "table")
    assert g.holds("on", "table", FLOOR)
    assert g.holds("near", "box", "plate")  # footprint gap 0.24 - 0.045 - 0.10 = 0.095 m
    assert sorted(g.clear) == ["coke", "cup", "plate"]
    tabletop = compute_scene_graph([table, box], "tabletop")
    assert tabletop.supporter["table"] is None


def test_near_threshold() -> None:
    table = ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.2, 0.8, 0.74))
    a = ObjectState("a", "Cup", (0.0, 0.0, 0.74, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    for gap, expected in ((0.099, True), (0.101, False)):
        b = ObjectState("b", "Cup", (0.08 + gap, 0.0, 0.74, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
        assert compute_scene_graph([table, a, b], "tabletop").holds("near", "b", "a") is expected


def test_rooms_by_footprint_centre() -> None:
    from srp_kb.scene.model import Room

    rooms = [Room(id="k", cls="Kitchen", polygon=[(0, 0), (4, 0), (4, 4), (0, 4)]),
             Room(id="l", cls="LivingRoom", polygon=[(4, 0), (8, 0), (8, 4), (4, 4)])]
    sofa = ObjectState("sofa", "Sofa", (4.5, 2.0, 0.0, 0.0, 0.0, 0.0), (2.0, 0.9, 0.85))
    cup = ObjectState("cup", "Cup", (1.0, 1.0, 0.0, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    out = ObjectState("out", "Cup", (9.0, 1.0, 0.0, 0.0, 0.0, 0.0), (0.08, 0.08, 0.1))
    g = compute_scene_graph([sofa, cup, out], "building", rooms)
    assert g.rooms == {"sofa": "l", "cup": "k"}
