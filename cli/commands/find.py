"""``srp find OBJECT --world SCENE [--strategy ihs|ids|uds|direct] [--prior ...]``: active visual search."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from cli.output import emit
from cli.state import state
from srp_kb.errors import InputError, TaskFailed
from srp_kb.paths import scenes_dir


def world_path(world: str) -> Path:
    """A scene file path, or a building scene's name (``apartment`` -> scenes/building/apartment.yaml)."""
    p = Path(world)
    if p.exists():
        return p
    for cand in (scenes_dir() / "building" / f"{world}.yaml", scenes_dir() / f"{world}.yaml"):
        if cand.exists():
            return cand
    names = sorted(f.stem for f in (scenes_dir() / "building").glob("*.yaml"))
    from srp_kb.errors import UnknownNameError

    raise UnknownNameError("world", world, names)


def find(
    ctx: typer.Context,
    obj: Annotated[str, typer.Argument(metavar="OBJECT", help="What to find: a word ('coke') or a class (Coke).")],
    world: Annotated[str, typer.Option("--world", help="A building scene file or name (apartment, lounge).")],
    strategy: Annotated[str, typer.Option(help="ihs | ids | uds | direct")] = "ihs",
    prior: Annotated[str, typer.Option(help="Landmark prior: known-static | known-dynamic | unknown.")] = "unknown",
    env: Annotated[
        str, typer.Option(help="sim: the pybullet Fetch; geometric: the fast stand-in the benchmark uses.")
    ] = "sim",
    budget: Annotated[float, typer.Option(help="Search time limit in simulated seconds (at most 300).")] = 300.0,
) -> None:
    """Search a building world for an object with the Fetch (SLiM + GOP, seed chapter 5)."""
    from srp_kb.scene import load_scene
    from srp_kb.tasks.search import find as run_find

    st = state(ctx)
    if env not in ("sim", "geometric"):
        from srp_kb.errors import UnknownNameError

        raise UnknownNameError("environment", env, ("sim", "geometric"))
    if not 0 < budget <= 300:
        raise InputError(f"--budget must be in (0, 300] seconds, got {budget}")
    scene = load_scene(world_path(world))
    if scene.kind != "building":
        raise InputError(f"{world}: `srp find` needs a building scene (kind: building), not {scene.kind}")
    kb = st.open_kb() if strategy != "uds" else None
    result = run_find(kb, scene, obj, strategy, prior, st.seed, env=env, budget_s=budget, gui=st.gui)
    payload = result.to_json()

    def render(con: object) -> None:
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
                         f"({result.search_time_s:.0f} s): {why}")


def register(app: typer.Typer) -> None:
    app.command("find")(find)
