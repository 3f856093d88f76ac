"""``srp teach GOAL_SCENE --task NAME [--oracle] [--replace]`` and ``srp do NAME --scene
INIT_SCENE [--oracle] [--planner auto|NAME]``: Semantic Robot Programming at the table (seed
chapter 3)."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.console import Console

from cli.commands.plan import PLANNER_NAMES
from cli.commands.scene_args import SCENE_HELP, check_choice, load_kind, scene_path
from cli.output import emit, progress_line
from cli.state import state

#: `srp do --planner auto`: Fast Downward's optimal search first when the problem has at most
#: DoConfig.optimal_up_to movable objects (fewest pick-and-places, so fewest chances to
#: fail), the satisficing fast-downward otherwise or when the optimal one runs out of time
DO_PLANNERS = ("auto", *PLANNER_NAMES)


def teach_cmd(
    ctx: typer.Context,
    goal_scene: Annotated[str, typer.Argument(metavar="GOAL_SCENE", help="The demonstrated goal scene. " + SCENE_HELP)],
    task: Annotated[str, typer.Option("--task", metavar="NAME", help="The name to store the task under.")],
    oracle: Annotated[bool, typer.Option("--oracle", help="Ground-truth poses instead of DIGEST.")] = False,
    replace: Annotated[bool, typer.Option("--replace", help="Overwrite a task of the same name.")] = False,
    accept_settled: Annotated[bool, typer.Option(
        "--accept-settled", help="Teach the settled scene when physics moves it off the file's graph.")] = False,
) -> None:
    """Observe a goal scene and store its goal scene graph in the KB under --task NAME."""
    from srp_kb.errors import InputError

    st = state(ctx)
    load_kind(goal_scene, "tabletop", "teach")    # a bad file fails before the simulator starts
    path = scene_path(goal_scene, "tabletop")
    with st.open_kb() as kb:
        if task in kb.tasks() and not replace:
            raise InputError(f"task '{task}' exists already; give --replace to overwrite it "
                             "(`srp kb tasks` lists the taught tasks)")
        from srp_kb.tasks.srp import teach

        how = "ground truth" if oracle else "DIGEST"
        with progress_line(not st.json, f"teach '{task}': perceiving {path.stem} with {how}") as bar:
            out = teach(kb, path, task, oracle=oracle, seed=st.seed, log=bar.log,
                        accept_settled=accept_settled)

    def render(con: Console) -> None:
        con.print(f"task [bold]{out['task']}[/] ({out['perception']} perception), goal:")
        for r, a, b in out["goal"]:
            con.print(f"  {r}({a}, {b})")

    emit(st.json, out, render)


def do_cmd(
    ctx: typer.Context,
    task: Annotated[str, typer.Argument(metavar="NAME", help="A task taught with `srp teach`.")],
    scene: Annotated[str, typer.Option("--scene", metavar="INIT_SCENE", help="The start scene. " + SCENE_HELP)],
    oracle: Annotated[bool, typer.Option("--oracle", help="Ground-truth poses instead of DIGEST.")] = False,
    planner: Annotated[str, typer.Option("--planner", metavar="NAME", help=(
        f"One of: {', '.join(DO_PLANNERS)}. auto (the default): fast-downward-opt for up to 10 "
        "movable objects, else fast-downward."))] = "auto",
    max_replans: Annotated[int, typer.Option("--max-replans", metavar="N", min=0, help="Replans allowed.")] = 5,
) -> None:
    """Observe the start scene, plan, execute with the Fetch, re-perceive and replan, verify."""
    from srp_kb.tasks.srp import DoConfig, do

    st = state(ctx)
    check_choice("planner", planner, DO_PLANNERS)
    load_kind(scene, "tabletop", "do")
    path = scene_path(scene, "tabletop")
    config = (DoConfig(max_replans=max_replans) if planner == "auto"
              else DoConfig(max_replans=max_replans, planner=planner, optimal_up_to=0))
    with st.open_kb() as kb:
        kb.task(task)                               # an unknown task fails before the simulator starts
        how = "ground truth" if oracle else "DIGEST"
        with progress_line(not st.json, f"do '{task}' from {path.stem} ({how})") as bar:
            out = do(kb, task, path, oracle=oracle, seed=st.seed, log=bar.log, config=config)

    def render(con: Console) -> None:
        mark = "[green]goal reached[/]" if out["success"] else "[red]goal NOT reached[/]"
        con.print(f"{mark}: {len(out['satisfied'])}/{len(out['goal'])} relations, {out['executed']} actions, "
                  f"{out['replans']} replans, {out['sim_time_s']:.1f} s robot time ({out['perception']} perception)")
        for r, a, b in out["violated"]:
            con.print(f"  violated: {r}({a}, {b})")

    emit(st.json, out, render)
    if not out["success"]:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("teach")(teach_cmd)
    app.command("do")(do_cmd)
