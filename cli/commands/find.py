"""``srp find OBJECT --world SCENE [--strategy ihs|ids|uds|direct] [--prior ...]``: active visual search."""

from __future__ import annotations

from typing import Annotated

import typer

from cli.commands.scene_args import WORLD_HELP, check_choice, load_kind
from cli.output import emit, progress_line
from cli.state import state

#: the same names as srp_kb.tasks.search_setup (a test holds them equal), here so that
#: checking an option imports no search code
STRATEGIES = ("ihs", "ids", "uds", "direct")
PRIORS = ("known-static", "known-dynamic", "unknown")
ENVS = ("sim", "geometric")


def find(
    ctx: typer.Context,
    obj: Annotated[str, typer.Argument(metavar="OBJECT", help="What to find: a word ('coke') or a class (Coke).")],
    world: Annotated[str, typer.Option("--world", metavar="WORLD", help=WORLD_HELP)],
    strategy: Annotated[str, typer.Option(metavar="NAME", help="ihs | ids | uds | direct")] = "ihs",
    prior: Annotated[str, typer.Option(metavar="NAME", help="Landmark prior: known-static | known-dynamic | unknown.")] = "unknown",
    env: Annotated[
        str, typer.Option(metavar="NAME", help="sim: the pybullet Fetch; geometric: the fast stand-in the benchmark uses.")
    ] = "sim",
    budget: Annotated[float, typer.Option(metavar="S", help="Search time limit in robot (simulated) seconds, at most 300.")] = 300.0,
) -> None:
    """Search a building world for an object with the Fetch (SLiM + GOP, seed chapter 5)."""
    from srp_kb.errors import InputError, TaskFailed

    st = state(ctx)
    check_choice("strategy", strategy, STRATEGIES)
    check_choice("prior", prior, PRIORS)
    check_choice("environment", env, ENVS)
    if not 0 < budget <= 300:
        raise InputError(f"--budget must be in (0, 300] seconds, got {budget:g}")
    scene = load_kind(world, "building", "find")
    from srp_kb.tasks.search import find as run_find

    kb = st.open_kb() if strategy != "uds" else None
    try:
        with progress_line(not st.json, f"searching {scene.name} for {obj} ({strategy})"):
            result = run_find(kb, scene, obj, strategy, prior, st.seed, env=env, budget_s=budget, gui=st.gui)
    finally:
        if kb is not None:
            kb.close()
    payload = result.to_json()

    def render(con: object) -> None:
        from rich.table import Table

        table = Table(title=f"find {result.target} in {scene.name} ({strategy}, {prior})")
        table.add_column("")
        table.add_column("")
        for k, v in result.report():
            table.add_row(k, v)
        con.print(table)  # type: ignore[attr-defined]

    emit(st.json, payload, render)
    if not result.found:
        why = dict(result.report())["stopped"]
        raise TaskFailed(f"{result.target} not found in {scene.name} after {result.views} views "
                         f"({result.search_time_s:.0f} s robot time): {why}")


def register(app: typer.Typer) -> None:
    app.command("find")(find)
