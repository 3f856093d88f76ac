"""``srp plan INIT GOAL [--planner NAME] [--pddl-out DIR] [--timeout S]``: PDDL planning
between two scene files (seed 3.5.3); exit 1 when no plan exists."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from cli.output import emit
from cli.state import state
from srp_kb.errors import InputError
from srp_kb.planning import (
    DEFAULT_PLANNER,
    PLANNERS,
    build_problem,
    check_planner,
    solve,
    write_pddl,
)
from srp_kb.scene import load_scene, scene_graph


def plan(
    ctx: typer.Context,
    init: Annotated[Path, typer.Argument(help="The start scene file.")],
    goal: Annotated[Path, typer.Argument(help="The goal scene file: its on/in/near relations are the goal.")],
    planner: Annotated[str, typer.Option("--planner", help=f"One of: {', '.join(PLANNERS)}.")] = DEFAULT_PLANNER,
    pddl_out: Annotated[
        Path | None, typer.Option("--pddl-out", help="Write domain.pddl and problem.pddl into this folder.")
    ] = None,
    timeout: Annotated[float, typer.Option("--timeout", help="Planner time limit in seconds.")] = 30.0,
) -> None:
    """Plan pick-and-place actions that give INIT the on/in/near relations of GOAL."""
    st = state(ctx)
    check_planner(planner)
    if not timeout > 0:
        raise InputError(f"--timeout must be a positive number of seconds, got {timeout:g}")
    start_scene, goal_scene = load_scene(init), load_scene(goal)
    problem = build_problem(
        scene_graph(start_scene), scene_graph(goal_scene).relations,
        {o.id: o.cls for o in start_scene.objects}, {o.id: o.cls for o in goal_scene.objects},
    )
    written = write_pddl(problem, pddl_out) if pddl_out is not None else ()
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
