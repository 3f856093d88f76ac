"""``srp teach GOAL_SCENE --task NAME [--oracle]`` and ``srp do NAME --scene INIT_SCENE
[--oracle]``: Semantic Robot Programming at the table (seed chapter 3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from cli.output import console, emit
from cli.state import state
from srp_kb.planning import DEFAULT_PLANNER, PLANNERS
from srp_kb.tasks.srp import DoConfig, do, teach


def _log(enabled: bool):  # noqa: ANN202
    def log(line: str) -> None:
        if enabled:
            console.print(f"  {line}", markup=False, highlight=False)

    return log


def teach_cmd(
    ctx: typer.Context,
    goal_scene: Annotated[Path, typer.Argument(help="The demonstrated goal scene file.")],
    task: Annotated[str, typer.Option("--task", help="Name to store the task under.")],
    oracle: Annotated[bool, typer.Option("--oracle", help="Ground-truth poses instead of DIGEST.")] = False,
    accept_settled: Annotated[bool, typer.Option(
        "--accept-settled", help="Teach the settled scene when physics moves it off the file's graph.")] = False,
) -> None:
    """Observe a goal scene and store its goal scene graph as task NAME in the KB."""
    st = state(ctx)
    with st.open_kb() as kb:
        out = teach(kb, goal_scene, task, oracle=oracle, seed=st.seed, log=_log(not st.json),
                    accept_settled=accept_settled)

    def render(con: Console) -> None:
        con.print(f"task [bold]{out['task']}[/] ({out['perception']} perception), goal:")
        for r, a, b in out["goal"]:
            con.print(f"  {r}({a}, {b})")

    emit(st.json, out, render)


def do_cmd(
    ctx: typer.Context,
    task: Annotated[str, typer.Argument(help="A task taught with `srp teach`.")],
    scene: Annotated[Path, typer.Option("--scene", help="The start scene file.")],
    oracle: Annotated[bool, typer.Option("--oracle", help="Ground-truth poses instead of DIGEST.")] = False,
    planner: Annotated[str, typer.Option("--planner", help=f"One of: {', '.join(PLANNERS)}.")] = DEFAULT_PLANNER,
    max_replans: Annotated[int, typer.Option("--max-replans", min=0, help="Replans allowed.")] = 5,
) -> None:
    """Observe the start scene, plan, execute with the Fetch, re-perceive and replan, verify."""
    st = state(ctx)
    if not st.json:
        console.print(f"do [bold]{task}[/] from {scene}")
    with st.open_kb() as kb:
        out = do(kb, task, scene, oracle=oracle, seed=st.seed, log=_log(not st.json),
                 config=DoConfig(max_replans=max_replans, planner=planner))

    def render(con: Console) -> None:
        mark = "[green]goal reached[/]" if out["success"] else "[red]goal NOT reached[/]"
        con.print(f"{mark}: {len(out['satisfied'])}/{len(out['goal'])} relations, {out['executed']} actions, "
                  f"{out['replans']} replans, {out['sim_time_s']:.1f} s simulated ({out['perception']} perception)")
        for r, a, b in out["violated"]:
            con.print(f"  violated: {r}({a}, {b})")

    emit(st.json, out, render)
    if not out["success"]:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("teach")(teach_cmd)
    app.command("do")(do_cmd)
