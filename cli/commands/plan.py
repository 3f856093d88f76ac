"""``srp plan INIT GOAL [--planner NAME] [--pddl-out DIR] [--timeout S]``: PDDL planning
between two scene files (seed 3.5.3); exit 1 when no plan exists."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from cli.commands.scene_args import SCENE_HELP, check_choice, load_kind
from cli.output import emit, progress_line
from cli.state import state

#: the names of srp_kb.planning.PLANNERS (a test holds them equal), here so that the help
#: and the option check import no planner
PLANNER_NAMES = ("fast-downward", "fast-downward-opt", "pyperplan", "pyperplan-opt", "bfs")
#: `srp plan`'s default: the optimal search gives the fewest actions in about the same time
#: on the shipped tasks (docs/cli.md); a large problem may want --planner fast-downward
PLAN_DEFAULT = "fast-downward-opt"


def plan(
    ctx: typer.Context,
    init: Annotated[str, typer.Argument(metavar="INIT", help="The start scene. " + SCENE_HELP)],
    goal: Annotated[str, typer.Argument(metavar="GOAL", help="The goal scene: its on/in/near relations are the goal.")],
    planner: Annotated[str, typer.Option("--planner", metavar="NAME", help=(
        f"One of: {', '.join(PLANNER_NAMES)}. The default is optimal (fewest actions).")
    )] = PLAN_DEFAULT,
    pddl_out: Annotated[
        Path | None, typer.Option("--pddl-out", metavar="DIR", help="Write domain.pddl and problem.pddl into this folder.")
    ] = None,
    timeout: Annotated[float, typer.Option("--timeout", metavar="S", help="Planner time limit in seconds.")] = 30.0,
) -> None:
    """Plan pick-and-place actions that give INIT the on/in/near relations of GOAL."""
    from srp_kb.errors import InputError

    st = state(ctx)
    check_choice("planner", planner, PLANNER_NAMES)
    if not timeout > 0:
        raise InputError(f"--timeout must be a positive number of seconds, got {timeout:g}")
    start_scene, goal_scene = load_kind(init, None, "plan"), load_kind(goal, None, "plan")
    from srp_kb.planning import build_problem, solve, write_pddl
    from srp_kb.scene.graph import scene_graph

    problem = build_problem(
        scene_graph(start_scene), scene_graph(goal_scene).relations,
        {o.id: o.cls for o in start_scene.objects}, {o.id: o.cls for o in goal_scene.objects},
    )
    written = write_pddl(problem, pddl_out) if pddl_out is not None else ()
    with progress_line(not st.json, f"planning with {planner}"):
        result = solve(problem, planner, timeout=timeout)
    payload = result.to_json()
    payload["goal"] = [list(g) for g in problem.goal]
    if problem.notes:
        payload["notes"] = problem.notes

    def render(con: Console) -> None:
        head = {"solved": "[green]solved[/]", "unsolvable": "[red]unsolvable[/]"}.get(
            result.status, "[yellow]no plan within the time limit[/]")
        con.print(f"{start_scene.name} -> {goal_scene.name}: {head} by {result.planner} "
                  f"in {result.time_s:.2f} s ({len(result.plan)} actions)")
        con.print("goal: " + ", ".join(f"{r}({a}, {b})" for r, a, b in problem.goal))
        for i, step in enumerate(result.plan, 1):
            con.print(f"  {i:2d}. {step.name}({', '.join(step.args)})")
        for note in problem.notes:
            con.print(f"  note: {note}")
        if result.reason:
            con.print(f"  {result.reason}")
        for path in written:
            con.print(f"  wrote {path}")

    emit(st.json, payload, render)
    if result.status != "solved":
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("plan")(plan)
