"""srp_kb.planning: scene graphs -> unified-planning problems, planners, validation (seed 3.5.3).

Symbolic only: imports no simulator.
"""

from __future__ import annotations

from srp_kb.planning.problem import PlanningProblem, build_problem, match_goal_objects
from srp_kb.planning.solve import (
    DEFAULT_PLANNER,
    PLANNERS,
    Action,
    PlanResult,
    check_planner,
    solve,
    write_pddl,
)
from srp_kb.planning.symbolic import SymbolicState, apply_plan, unmet

__all__ = [
    "DEFAULT_PLANNER", "PLANNERS", "Action", "PlanResult", "PlanningProblem", "SymbolicState",
    "apply_plan", "build_problem", "check_planner", "match_goal_objects", "solve", "unmet",
    "write_pddl",
]
