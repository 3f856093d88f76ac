"""Scoring up to a same-class permutation of ids (srp_kb.tasks.identity) and the body
binding of the simulator's side (srp_kb.sim.binding)."""

from __future__ import annotations

import math
from types import SimpleNamespace

from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.sim.binding import BindConfig, bind, is_unbound
from srp_kb.tasks.identity import best_bijection, compare_graphs, goal_check, relabel

CLASSES = ("Cup", "Bowl", "Plate", "Fork")
SIZES = {"Cup": (0.08, 0.08, 0.1), "Bowl": (0.15, 0.15, 0.06), "Plate": (0.22, 0.22, 0.02),
         "Fork": (0.18, 0.03, 0.02), "Table": (1.2, 0.8, 0.74), "Tray": (0.4, 0.3, 0.03)}


@st.composite
def _table(draw):
    """A table with a tray and 2-8 objects of a few classes (several of one class) at
    distinct spots on the tray or the table, some stacked on a plate."""
    counts = draw(st.lists(st.integers(0, 3), min_size=len(CLASSES), max_size=len(CLASSES)).filter(
        lambda c: 2 <= sum(c) <= 8))
    ids = [(f"{c.lower()}_{k + 1}", c) for c, n in zip(CLASSES, counts, strict=True) for k in range(n)]
    cells = draw(st.lists(st.tuples(st.integers(-3, 3), st.integers(-2, 2)), min_size=len(ids), max_size=len(ids),
                          unique=True))
    objs = [ObjectState("table", "Table", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), SIZES["Table"]),
            ObjectState("tray", "Tray", (0.35, 0.0, 0.74, 0.0, 0.0, 0.0), SIZES["Tray"])]
    for (oid, cls), (i, j) in zip(ids, cells, strict=True):
        x, y = 0.13 * i, 0.13 * j
        on_tray = abs(x - 0.35) < 0.2 - SIZES[cls][0] / 2 and abs(y) < 0.15 - SIZES[cls][1] / 2
        objs.append(ObjectState(oid, cls, (x, y, 0.77 if on_tray else 0.74, 0.0, 0.0, draw(st.floats(0, 3))),
                                SIZES[cls]))
    return objs


def _permuted(objs, rnd):
    """The same scene with the ids of each class shuffled (what the robot may call them)."""
    out, mapping = [], {}
    for cls in {o.cls for o in objs}:
        ids = [o.id for o in objs if o.cls == cls]
        new = list(ids)
        rnd.shuffle(new)
        mapping.update(dict(zip(ids, new, strict=True)))
    out = [ObjectState(mapping[o.id], o.cls, o.pose, o.size) for o in objs]
    return out, mapping


@given(_table(), st.randoms(use_true_random=False))
@settings(max_examples=40, deadline=None)
def test_a_same_class_permutation_is_the_same_scene(objs, rnd):
    """Perceived = truth with same-class ids swapped: equal, and the identity found maps the
    relations of one onto the other's."""
    perm, mapping = _permuted(objs, rnd)
    truth = compute_scene_graph(objs, "tabletop")
    seen = compute_scene_graph(perm, "tabletop")
    c = compare_graphs(seen, truth)
    assert c["equal"] and not c["extra"] and not c["missing"]
    assert relabel(seen.relations, c["identity"]) == set(truth.relations)
    assert all(perm_cls == orig_cls for perm_cls, orig_cls in
               (({o.id: o.cls for o in perm}[k], {o.id: o.cls for o in objs}[v]) for k, v in c["identity"].items()))


@given(_table(), st.randoms(use_true_random=False), st.floats(0.3, 0.6))
@settings(max_examples=40, deadline=None)
def test_a_moved_object_is_a_difference_whatever_the_ids(objs, rnd, dy):
    """One object moved off to the side changes some relation: never equal up to permutation
    when its relations change, and matched + missing is always the true graph."""
    perm, mapping = _permuted(objs, rnd)
    k = 2 + rnd.randrange(len(objs) - 2)
    o = perm[k]
    perm[k] = ObjectState(o.id, o.cls, (o.pose[0], 0.55 + dy, 0.74, *o.pose[3:]), o.size)
    truth = compute_scene_graph(objs, "tabletop")
    seen = compute_scene_graph(perm, "tabletop")
    c = compare_graphs(seen, truth)
    assert set(c["matched"]) | set(c["missing"]) == set(truth.relations)
    back = {v: k for k, v in mapping.items()}   # the permutation the test made: no better than the found one
    assert len(c["matched"]) >= len(relabel(seen.relations, back) & set(truth.relations))
    if c["equal"]:
        assert sorted(r[0] for r in seen.relations) == sorted(r[0] for r in truth.relations)


def test_best_bijection_maximises_matched_relations_and_keeps_classes():
    a = {"cup_1": "Cup", "cup_2": "Cup", "bowl_1": "Bowl", "tray": "Tray"}
    rels_a = [("on", "cup_1", "tray"), ("in", "cup_2", "bowl_1"), ("near", "bowl_1", "cup_1")]
    rels_b = [("on", "cup_2", "tray"), ("in", "cup_1", "bowl_1"), ("near", "bowl_1", "cup_2")]
    m = best_bijection(a, a, rels_a, rels_b)
    assert m == {"cup_1": "cup_2", "cup_2": "cup_1", "bowl_1": "bowl_1", "tray": "tray"}
    # more objects of a class than the other side has: the extra one maps to nothing
    m = best_bijection({"cup_1": "Cup", "cup_2": "Cup"}, {"cup_9": "Cup"}, [("on", "cup_2", "t")], [("on", "cup_9", "t")])
    assert m["cup_2"] == "cup_9" and m["cup_1"].endswith("?")


def test_many_same_class_objects_fall_back_to_pose_distance():
    """Past the permutation limit the pairing is the least summed pose distance."""
    n = 9
    a = {f"c{i}": "Cup" for i in range(n)}
    pose_a = {f"c{i}": (float(i), 0.0, 0.0) for i in range(n)}
    pose_b = {f"c{i}": (float(n - 1 - i), 0.0, 0.0) for i in range(n)}
    m = best_bijection(a, a, [], [], pose_a, pose_b, limit=100)
    assert m == {f"c{i}": f"c{n - 1 - i}" for i in range(n)}


@given(_table(), st.randoms(use_true_random=False))
@settings(max_examples=30, deadline=None)
def test_goal_check_verifies_a_goal_over_the_robots_ids(objs, rnd):
    """The goal taught over ids the robot chose holds on a truth that has the same scene with
    other same-class ids (do's verification), and a relation the truth lacks is violated."""
    perm, _ = _permuted(objs, rnd)
    goal = compute_scene_graph(perm, "tabletop").relations
    truth = compute_scene_graph(objs, "tabletop")
    classes = {o.id: o.cls for o in perm}
    sat, vio, _ = goal_check(goal, classes, truth)
    assert sorted(sat) == sorted(goal) and not vio
    bad = ("on", "tray", "cup_1") if "cup_1" in classes else ("on", "tray", "tray")
    sat, vio, _ = goal_check([*goal, bad], classes, truth)
    assert vio == [bad]


def _world(states, held=None):
    from srp_kb.scene.catalog import get_catalog

    return SimpleNamespace(catalog=get_catalog(), object_states=lambda: list(states), held=held)


@given(_table(), st.randoms(use_true_random=False), st.floats(0.0, 0.03), st.floats(-math.pi, math.pi))
@settings(max_examples=40, deadline=None)
def test_binding_takes_the_body_of_the_class_nearest_the_perceived_pose(objs, rnd, err, direction):
    """Perceived = truth within 3 cm under other same-class ids: each perceived object binds
    to the body at its spot (one-to-one); furniture to itself."""
    perm, mapping = _permuted(objs, rnd)
    noisy = [ObjectState(o.id, o.cls, (o.pose[0] + err * math.cos(direction), o.pose[1] + err * math.sin(direction),
                                       *o.pose[2:]), o.size) for o in perm]
    out = bind(_world(objs), noisy)
    back = {v: k for k, v in mapping.items()}   # perceived id -> the body it names
    assert out == {o.id: back[o.id] for o in noisy}


@given(_table(), st.floats(0.16, 1.0), st.floats(-math.pi, math.pi))
@settings(max_examples=30, deadline=None)
def test_a_perceived_object_with_no_body_near_binds_to_nothing(objs, far, direction):
    """An object perceived farther than the gate from every body of its class binds to no
    body (the grasp at an empty spot fails); the held object binds to what the hand holds."""
    mine = objs[2]
    others = [o for o in objs if o.cls == mine.cls and o.id != mine.id]
    x, y = mine.pose[0] + far * math.cos(direction), mine.pose[1] + far * math.sin(direction)
    if any(math.hypot(o.pose[0] - x, o.pose[1] - y) <= 0.15 for o in others):
        return
    ghost = ObjectState(mine.id, mine.cls, (x, y, *mine.pose[2:]), mine.size)
    out = bind(_world(objs), [*objs[:2], ghost], config=BindConfig(max_distance=0.15))
    assert is_unbound(out[mine.id]) and out["table"] == "table"
    held = bind(_world(objs, held=mine.id), [ObjectState("mine", mine.cls, (9.0, 9.0, 0.0, 0.0, 0.0, 0.0), mine.size)],
                held="mine")
    assert held == {"mine": mine.id}
