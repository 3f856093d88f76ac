"""Plan repair (srp_kb.tasks.replan): after the neighbours of a hemmed-in object were moved
away, ``hasten`` puts its pick-and-place first wherever the goal still follows; an object
wider than the gripper is planned as immovable after its pick fails."""

from __future__ import annotations

from types import SimpleNamespace

from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.planning import Action, build_problem
from srp_kb.tasks.replan import Failures, hasten, still_works
from srp_kb.tasks.srp import Observation


def _case(n: int, stacked: bool) -> tuple[Observation, object, list[Action]]:
    """n cups on the table, the goal: all on the tray (with ``stacked``, cup_0 on cup_1 in the
    start, so cup_0 must leave before cup_1 can be taken)."""
    cups = [f"cup_{i}" for i in range(n)]
    start = [("on", "tray", "table")] + [("on", c, "table") for c in cups]
    if stacked and n >= 2:
        start[1] = ("on", "cup_0", "cup_1")
    classes = {"table": "Table", "tray": "Tray", **{c: "Cup" for c in cups}}
    goal = [("on", c, "tray") for c in cups]
    problem = build_problem(start, goal, classes, classes)
    obs = Observation(SimpleNamespace(), SimpleNamespace(relations=start), classes)
    supporter = {a: b for _, a, b in start}
    queue = []
    for c in cups:
        queue += [Action("pick", (c, supporter[c])), Action("place_on", (c, "tray"))]
    return obs, problem, queue


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 5), st.integers(0, 4), st.booleans())
def test_hasten_puts_the_pick_first_when_the_goal_still_follows(n: int, k: int, stacked: bool) -> None:
    obs, problem, queue = _case(n, stacked)
    assert still_works(obs, problem, None, queue, problem.goal)
    target = f"cup_{k % n}"
    out = hasten(queue, target, obs, problem, None)
    assert sorted(out, key=repr) == sorted(queue, key=repr)          # the same steps, reordered
    assert still_works(obs, problem, None, out, problem.goal)
    blocked = stacked and target == "cup_1"                           # cup_0 rests on it: not first
    assert (out[0].args[0] == target) == (not blocked or queue[0].args[0] == target)
    assert hasten(queue, None, obs, problem, None) == queue
    assert hasten(queue, target, obs, problem, "cup_0") == queue      # holding something: as planned


def test_an_object_wider_than_the_gripper_is_planned_immovable() -> None:
    failed = Failures()
    failed.add(Action("pick", ("tray", "table")), "'tray' is 0.312 m across, wider than the gripper opens")
    failed.add(Action("pick", ("cup", "table")), "'cup' is out of reach")
    assert failed.fixed == {"tray"} and failed.picks == {"tray", "cup"}
    classes = {"table": "Table", "tray": "Tray", "cup": "Cup"}
    start = [("on", "tray", "table"), ("on", "cup", "table")]
    problem = build_problem(start, [("near", "cup", "tray")], classes, classes,
                            kinds={"tray": ("surface", False)})
    assert problem.kinds["tray"] == ("surface", False) and problem.kinds["cup"][1]


@settings(max_examples=40, deadline=None)
@given(st.floats(0.02, 0.6), st.floats(0.02, 0.6), st.floats(-3.2, 3.2), st.sampled_from(["Tray", "Plate", "Table"]))
def test_objects_seen_wider_than_the_gripper_are_planned_immovable_from_the_start(sx, sy, yaw, cls) -> None:
    """Any box turned any way: immovable exactly when its narrow side exceeds the opening
    (furniture is immovable anyway and not listed)."""
    from hypothesis import assume

    from srp_kb.scene.graph import ObjectState
    from srp_kb.sim.fetch import MAX_OPENING
    from srp_kb.tasks.replan import too_wide

    assume(abs(min(sx, sy) - (MAX_OPENING - 0.002)) > 1e-6)
    wide = too_wide([ObjectState("x", cls, (0.3, -0.2, 0.74, 0.0, 0.0, yaw), (sx, sy, 0.03))])
    assert wide == ({"x"} if cls != "Table" and min(sx, sy) > MAX_OPENING - 0.002 else set())


def test_a_failed_near_direction_stays_offered_when_the_other_object_cannot_move() -> None:
    """place_near(plate, tray) failed once; the tray cannot be moved, so near(plate, tray)
    is still planned with the plate placed (not 'no plan')."""
    from srp_kb.planning import solve

    classes = {"table": "Table", "tray": "Tray", "plate": "Plate"}
    start = [("on", "tray", "table"), ("on", "plate", "table")]
    problem = build_problem(start, [("near", "plate", "tray")], classes, classes,
                            kinds={"tray": ("surface", False)}, avoid_near=[("plate", "tray")])
    result = solve(problem, "bfs")
    assert result.status == "solved"
    assert any(a.name == "place_near" and a.args[:2] == ("plate", "tray") for a in result.plan)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 4), st.integers(0, 3), st.booleans(), st.randoms(use_true_random=False))
def test_objects_leave_a_surface_before_others_are_put_near_what_rests_there(
        n: int, leaving: int, near_anchor: bool, rnd) -> None:
    """Any order of a plan that puts n objects near an anchor on the tray (place_near fills
    the anchor's surface) and takes ``leaving`` objects off the tray to the table: after
    ``clear_before_fill`` every pick from the tray comes before the first object is put
    there, the steps are the same and the goal still follows."""
    from srp_kb.tasks.replan import clear_before_fill

    cups = [f"cup_{i}" for i in range(n)]
    off = [f"box_{i}" for i in range(leaving)]
    start = [("on", "tray", "table"), ("on", "plate", "tray"), *[("on", c, "table") for c in cups],
             *[("on", b, "tray") for b in off]]
    goal = ([("near", c, "plate") if near_anchor else ("on", c, "tray") for c in cups]
            + [("on", b, "table") for b in off])
    classes = {"table": "Table", "tray": "Tray", "plate": "Plate", **{c: "Cup" for c in cups},
               **{b: "Cereal" for b in off}}
    problem = build_problem(start, goal, classes, classes)
    obs = Observation(SimpleNamespace(), SimpleNamespace(relations=start), classes)
    segs = [[Action("pick", (c, "table")), Action("place_near", (c, "plate")) if near_anchor
             else Action("place_on", (c, "tray"))] for c in cups]
    segs += [[Action("pick", (b, "tray")), Action("place_on", (b, "table"))] for b in off]
    rnd.shuffle(segs)
    queue = [a for s in segs for a in s]
    assert still_works(obs, problem, None, queue, problem.goal)
    out = clear_before_fill(queue, obs, problem, None)
    assert sorted(out, key=repr) == sorted(queue, key=repr)
    assert still_works(obs, problem, None, out, problem.goal)
    fills = [k for k, a in enumerate(out) if a.name in ("place_near", "place_on") and a.args[1] in ("plate", "tray")]
    leaves = [k for k, a in enumerate(out) if a.name == "pick" and a.args[1] == "tray"]
    assert not fills or not leaves or max(leaves) < min(fills)


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["plate", "fork"]), st.booleans())
def test_after_a_failed_pick_the_other_object_is_brought_near_it(failed_obj: str, fork_fixed: bool) -> None:
    """near(fork, plate) unmet: once the pick of one of them failed, the plan moves the other
    to it (while the other can move: an immovable one leaves the failed direction offered)."""
    from srp_kb.planning import solve

    classes = {"table": "Table", "tray": "Tray", "plate": "Plate", "fork": "Fork"}
    start = [("on", "tray", "table"), ("on", "plate", "tray"), ("on", "fork", "tray")]
    goal = [("near", "fork", "plate"), ("on", "fork", "tray"), ("on", "plate", "tray")]
    failed = Failures()
    failed.add(Action("pick", (failed_obj, "tray")), f"'{failed_obj}' is out of reach")
    other = "fork" if failed_obj == "plate" else "plate"
    from srp_kb.planning.problem import catalog_kind

    kinds = {other: (catalog_kind(classes[other])[0], False)} if fork_fixed else None
    problem = build_problem(start, goal, classes, classes, avoid_near=failed.near_avoided(classes), kinds=kinds)
    result = solve(problem, "bfs")
    assert result.status == "solved"
    moved = {a.args[0] for a in result.plan if a.name == "pick"}
    assert moved == ({failed_obj} if fork_fixed else {other})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["bowl", "plate", "fork"]), st.booleans(), st.booleans(), st.booleans()),
                min_size=1, max_size=3, unique_by=lambda t: t[0]), st.booleans())
def test_a_place_that_leaves_a_near_goal_unmet_beside_a_partner_marks_it_apart(partners, in_hand_later) -> None:
    """The shampoo is put on the tray; each partner rests on the tray or the table (first
    flag), is near it or not (second), carries a cup or not (third). A pair is apart exactly
    when the partner is on the tray, clear, not near it and not picked later; the planner
    then brings that partner to it (the direction shampoo -> partner is avoided)."""
    from srp_kb.scene.graph import SceneGraph
    from srp_kb.tasks.replan import left_apart

    rel = [("on", "tray", "table"), ("on", "shampoo", "tray")]
    goal = []
    loaded = []
    for z, on_tray, near, cup in partners:
        rel.append(("on", z, "tray" if on_tray else "table"))
        if cup:
            rel.append(("on", f"cup_{z}", z))
            loaded.append(z)
        goal.append(("near", *sorted(("shampoo", z))))
        if near:
            rel.append(("near", *sorted(("shampoo", z))))
    import networkx as nx

    clear = [z for z, *_ in partners if z not in loaded] + ["shampoo"]
    graph = SceneGraph(nx.DiGraph(), sorted(rel), clear, {}, {a: b for r, a, b in rel if r == "on"})
    obs = Observation(SimpleNamespace(), graph, {})
    later = [Action("pick", (partners[0][0], "tray"))] if in_hand_later else []
    out = left_apart(obs, Action("place_near", ("shampoo", "bowl")), goal, later)
    expect = {("shampoo", z) for z, on_tray, near, cup in partners
              if on_tray and not near and not cup and not (in_hand_later and z == partners[0][0])}
    assert out == expect
    assert left_apart(obs, Action("pick", ("shampoo", "tray")), goal, later) == set()
    avoided = Failures(apart=out).near_avoided(["shampoo", "bowl", "plate", "fork"])
    assert {(x, z) for x, z in avoided if x == "shampoo"} == expect


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 4), st.integers(0, 3), st.booleans(), st.randoms(use_true_random=False))
def test_an_object_re_placed_on_its_surface_is_taken_before_others_are_put_round_it(
        n: int, anchor: int, cup: bool, rnd) -> None:
    """gen_0's shape: a knife and a plate on the tray, n milks brought to the knife, the plate
    re-placed near one of them (it must wait for that one), a cup put on the plate after. In
    any order the plan allows, after ``clear_before_fill`` the plate is picked with at most
    one object put on the tray before it (its anchor), the steps are the same and the goal
    still follows."""
    from srp_kb.tasks.replan import clear_before_fill

    milks = [f"milk_{i}" for i in range(n)]
    mate = milks[anchor % n]
    start = [("on", "tray", "table"), ("on", "knife", "tray"), ("on", "plate", "tray"),
             *[("on", m, "table") for m in milks]] + ([("on", "cup", "table")] if cup else [])
    goal = ([("near", *sorted((m, "knife"))) for m in milks] + [("near", *sorted(("plate", mate)))]
            + [("on", m, "tray") for m in milks] + [("on", "plate", "tray"), ("on", "knife", "tray")]
            + ([("on", "cup", "plate")] if cup else []))
    classes = {"table": "Table", "tray": "Tray", "plate": "Plate", "knife": "Knife", "cup": "Cup",
               **{m: "Milk" for m in milks}}
    problem = build_problem(start, goal, classes, classes)
    obs = Observation(SimpleNamespace(), SimpleNamespace(relations=start), classes)
    segs = [[Action("pick", (m, "table")), Action("place_near", (m, "knife"))] for m in milks]
    rnd.shuffle(segs)
    after = next(k for k, s in enumerate(segs) if s[0].args[0] == mate)
    plate = [Action("pick", ("plate", "tray")), Action("place_near", ("plate", mate))]
    segs.insert(rnd.randint(after + 1, len(segs)), plate)
    if cup:
        segs.insert(rnd.randint(segs.index(plate) + 1, len(segs)),
                    [Action("pick", ("cup", "table")), Action("place_on", ("cup", "plate"))])
    queue = [a for s in segs for a in s]
    assert still_works(obs, problem, None, queue, problem.goal)
    out = clear_before_fill(queue, obs, problem, None)
    assert sorted(out, key=repr) == sorted(queue, key=repr)
    assert still_works(obs, problem, None, out, problem.goal)
    taken = out.index(plate[0])
    put_before = [a.args[0] for a in out[:taken] if a.name.startswith("place_")]
    assert put_before in ([], [mate])
