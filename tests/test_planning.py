"""Planning bridge: the named cases, random rearrangements (hypothesis), PDDL round trip."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.errors import PlanningError, UnknownNameError
from srp_kb.planning import apply_plan, build_problem, solve, unmet, write_pddl
from srp_kb.planning.cases import CASES, OBJ, SURFACE, TRAY, random_rearrangement
from srp_kb.planning.solve import validate_steps


def _steps(plan):
    return [(a.name, a.args) for a in plan]


@pytest.mark.parametrize("name", sorted(CASES))
def test_named_case(name: str) -> None:
    case = CASES[name]
    problem = case.problem()
    planner = "fast-downward" if name in ("near_on_tray", "capacity_one") else "pyperplan"
    result = solve(problem, planner, timeout=20)
    assert result.status == case.status, (name, result)
    if case.status != "solved":
        return
    state = apply_plan(case.start, problem.kinds, _steps(result.plan))
    assert unmet(state, problem.goal) == []
    assert len(result.plan) >= (case.optimal_length or 0)
    # the known plan is valid for the validator and for the symbolic model
    valid, reason = validate_steps(problem, case.known_plan)
    assert valid, reason
    assert unmet(apply_plan(case.start, problem.kinds, case.known_plan), problem.goal) == []


def test_optimal_planner_finds_the_optimal_length() -> None:
    for name in ("unstack_first", "near_on_tray", "tray_carries_nothing"):
        case = CASES[name]
        result = solve(case.problem(), "pyperplan-opt", timeout=20)
        assert result.status == "solved" and len(result.plan) == case.optimal_length, name


def test_breadth_first_search_is_optimal_on_a_small_case() -> None:
    case = CASES["near_breaks_on_move"]
    result = solve(case.problem(), "bfs", timeout=20)
    assert result.planner == "bfs" and len(result.plan) == case.optimal_length


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(2, 5), seed=st.integers(0, 10_000), near_p=st.sampled_from([0.0, 0.5]),
       holders=st.integers(0, 2), planner=st.sampled_from(["fast-downward", "pyperplan"]))
def test_random_plans_validate_and_reach_the_goal(n: int, seed: int, near_p: float, holders: int,
                                                  planner: str) -> None:
    case = random_rearrangement(n, seed, near_p=near_p, n_holders=holders)
    problem = case.problem()
    result = solve(problem, planner, timeout=20)       # solve() runs UP's validator itself
    assert result.status == "solved"
    state = apply_plan(case.start, problem.kinds, _steps(result.plan))
    assert unmet(state, problem.goal) == []
    assert state.held is None


def test_goal_class_missing_from_start_names_it() -> None:
    kinds = {"table": SURFACE, "tray": TRAY}
    with pytest.raises(PlanningError, match="Spoon"):
        build_problem([("on", "tray", "table")], [("on", "spoon", "tray")],
                      {"table": "Table", "tray": "Tray"},
                      {"table": "Table", "tray": "Tray", "spoon": "Spoon"}, kinds=kinds)


def test_too_few_instances_is_an_error() -> None:
    kinds = {"table": SURFACE, "cup": OBJ}
    with pytest.raises(PlanningError, match="2 Cup"):
        build_problem([("on", "cup", "table")], [("on", "a", "table"), ("on", "b", "table")],
                      {"table": "Table", "cup": "Cup"}, {"table": "Table", "a": "Cup", "b": "Cup"}, kinds=kinds)


def test_unknown_planner_lists_valid_names() -> None:
    with pytest.raises(UnknownNameError, match="pyperplan"):
        solve(CASES["one_move"].problem(), "pyperplam")


def test_time_limit_is_kept() -> None:
    problem = random_rearrangement(14, 3).problem()
    result = solve(problem, "bfs", timeout=1.0)
    assert result.status == "timeout" and result.time_s < 5
    assert result.to_json()["status"] == "unsolvable" and result.to_json()["proven"] is False
    assert isinstance(result.reason, str) and "time limit" in result.reason
    assert isinstance(result.cpu_s, float)


def test_written_pddl_is_solved_by_an_independent_reader(tmp_path) -> None:
    import unified_planning.shortcuts as up
    from unified_planning.io import PDDLReader

    case = CASES["near_breaks_on_move"]
    dom, prob = write_pddl(case.problem(), tmp_path)
    assert "(:requirements :strips :typing)" in dom.read_text()
    parsed = PDDLReader().parse_problem(str(dom), str(prob))
    with up.OneshotPlanner(name="pyperplan") as planner:
        res = planner.solve(parsed)
    assert res.status.name.startswith("SOLVED")
    with up.PlanValidator(name="sequential_plan_validator") as validator:
        assert validator.validate(parsed, res.plan).status.name == "VALID"


def test_a_wrong_plan_is_rejected_by_the_validator() -> None:
    case = CASES["unstack_first"]
    valid, _ = validate_steps(case.problem(), [("pick", ("plate", "table")), ("place_on", ("plate", "tray"))])
    assert not valid


def test_near_cycle_keeps_a_spanning_forest_and_prefers_what_is_asked() -> None:
    from srp_kb.planning.problem import _near_forest

    goal = [("near", "a", "b"), ("near", "a", "c"), ("near", "b", "c"), ("on", "a", "tray")]
    kept, dropped = _near_forest(goal)
    assert dropped == [("near", "b", "c")] and ("on", "a", "tray") in kept
    kept, dropped = _near_forest(goal, prefer=[("near", "b", "c")])
    assert ("near", "b", "c") in kept and len(dropped) == 1


def test_a_placement_that_found_no_room_is_not_planned_again(tmp_path) -> None:
    """breakfast_b after a replan: the bowl must move beside the plate, so the spoon leaves
    it for a while; once putting the spoon on the (full) plate has failed, the plan puts it
    elsewhere. A goal placement is never ruled out."""
    start = [("on", "tray", "table"), ("on", "plate", "tray"), ("on", "cup", "plate"),
             ("on", "bowl", "tray"), ("in", "spoon", "bowl")]
    classes = {"table": "Table", "tray": "Tray", "plate": "Plate", "cup": "Cup", "bowl": "Bowl",
               "spoon": "Spoon"}
    goal = [("on", "plate", "tray"), ("on", "cup", "plate"), ("on", "bowl", "tray"), ("in", "spoon", "bowl"),
            ("near", "bowl", "plate")]
    for avoid in ([], [("spoon", "plate"), ("spoon", "tray"), ("cup", "plate")]):
        problem = build_problem(start, goal, classes, classes, avoid_place=avoid)
        result = solve(problem, "fast-downward-opt", timeout=20)
        assert result.status == "solved"
        places = {(a.args[0], a.args[1]) for a in result.plan if a.name in ("place_on", "place_in")}
        assert not places & ({("spoon", "plate"), ("spoon", "tray")} if avoid else set())
        assert unmet(apply_plan(start, problem.kinds, _steps(result.plan)), problem.goal) == []
    dom, prob = write_pddl(build_problem(start, goal, classes, classes, avoid_place=[("spoon", "plate")]), tmp_path)
    assert "(allowed ?" in dom.read_text() and "(allowed spoon plate)" not in prob.read_text()
    assert "(allowed spoon tray)" in prob.read_text()


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fallen=st.sets(st.sampled_from(["cup", "spoon", "bowl"]), min_size=1),
       goal=st.sampled_from([[("on", "cup", "tray")], [("in", "spoon", "bowl"), ("on", "bowl", "tray")],
                             [("near", "cup", "bowl")], [("on", "cup", "table"), ("in", "spoon", "bowl")],
                             [("on", "cup", "tray"), ("on", "bowl", "tray"), ("near", "bowl", "cup")]]))
def test_nothing_is_placed_on_the_ground(fallen: set[str], goal: list[tuple[str, str, str]]) -> None:
    """An object perceived with no supporter rests on the pseudo-surface ``ground``: it can be
    picked from there, but no plan puts anything onto it (it is no body the robot can place on;
    DIGEST's snack_a once planned place_on(plate, ground))."""
    start = [("on", "tray", "table"), *[("on", o, "table") for o in ("cup", "spoon", "bowl") if o not in fallen]]
    classes = {"table": "Table", "tray": "Tray", "cup": "Cup", "spoon": "Spoon", "bowl": "Bowl"}
    problem = build_problem(start, goal, classes, classes)
    result = solve(problem, "fast-downward", timeout=20)
    assert result.status == "solved"
    assert all(a.args[1] != "ground" for a in result.plan if a.name.startswith("place")), result.plan
