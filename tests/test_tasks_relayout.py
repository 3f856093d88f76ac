"""Making room on a surface by laying out an object that stays there (srp_kb.tasks.relayout):
what is inserted, that the goal still follows, and the layout it returns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.kb import ObjectRecord, TaskRecord
from srp_kb.planning import Action
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.generate import generate_task, write_task
from srp_kb.scene.loader import load_scene, scene_from_dict
from srp_kb.scene.model import Scene
from srp_kb.sim.world import World
from srp_kb.tasks.layout import LayoutConfig, area_polygon
from srp_kb.tasks.relayout import Relaid, relayout, slot_hint
from srp_kb.tasks.replan import clear_before_fill, still_works
from srp_kb.tasks.srp import DoConfig, _plan, observe


def _record(goal: Scene) -> TaskRecord:
    with World.from_scene(goal, seed=0, settle=False) as world:
        states = world.object_states()
        rels = [r for r in world.scene_graph().relations if r[0] in ("on", "in", "near")]
    return TaskRecord("t", rels, [ObjectRecord(s.id, s.cls, tuple(s.pose), tuple(s.size)) for s in states])


def _relaid(goal: Scene, start: Scene, seed: int = 0):
    record = _record(goal)
    with World.from_scene(start, seed=0, settle=False) as world:
        obs = observe(None, world, True, 0, "v")
        problem, result = _plan(obs, record, None, DoConfig())
        assert result.status == "solved"
        queue = clear_before_fill(list(result.plan), obs, problem, None)
        out, relaid = relayout(queue, obs, problem, None, record, world.catalog, seed)
    return queue, out, relaid, obs, problem


def _check(queue: list[Action], out: list[Action], relaid: Relaid, obs, problem) -> None:
    """Unchanged, or the plan with pick + place back pairs of staying objects inserted in
    front of the first fill of the surface; the goal still follows; the layout's slots lie
    inside the surface's area, apart from each other."""
    assert still_works(obs, problem, None, out, problem.goal)
    if not relaid.moved:
        assert out == queue and not relaid.slots
        return
    extra = [a for a in out if a not in queue]
    assert [a for a in out if a in queue] == queue
    assert len(extra) == 2 * len(relaid.moved)
    for o, (pick, put) in zip(relaid.moved, zip(extra[::2], extra[1::2], strict=True), strict=True):
        assert pick == Action("pick", (o, relaid.surface)) and put.args == (o, relaid.surface)
        assert obs.graph.supporter[o] == relaid.surface
        assert o not in {a.args[0] for a in queue if a.name == "pick"}
    ref = next(p for p in obs.perception.objects if p.id == relaid.surface)
    catalog = get_catalog()
    inner = area_polygon(catalog, ref.cls, ref.pose, ref.size, "in" if catalog.is_container(ref.cls) else "on")
    slots = list(relaid.slots.values())
    assert set(relaid.moved) <= set(relaid.slots)
    for i, a in enumerate(slots):
        assert a.buffer(-1e-6).within(inner)
        for b in slots[i + 1:]:
            assert a.distance(b) >= LayoutConfig().clearance - 1e-6


def test_gen_30_moves_the_remote_that_leaves_no_room(tmp_path: Path) -> None:
    """gen_30: the remote stays on the tray in the goal, but a plate, a lying shampoo and a
    coke fit beside it only with it laid out too; its pick and place back come before the
    first of them, and the place of each laid object gets its slot as the first hint."""
    goal, start = write_task(tmp_path, 30, 0)
    queue, out, relaid, obs, problem = _relaid(load_scene(goal), load_scene(start))
    assert relaid.moved == ("tvremote",) and relaid.surface == "tray"
    _check(queue, out, relaid, obs, problem)
    i = out.index(Action("pick", ("tvremote", "tray")))
    fills = [k for k, a in enumerate(out) if a.name == "place_near" and obs.graph.supporter.get(a.args[1]) == "tray"]
    assert fills and i < min(fills)
    put = out[i + 1]
    assert slot_hint(relaid, put, obs.graph.supporter) == [relaid.slots["tvremote"]]
    assert slot_hint(relaid, Action("place_on", ("tvremote", "table")), obs.graph.supporter) == []


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_relayout_on_generated_tasks(seed: int) -> None:
    goal, start = generate_task(np.random.default_rng(seed))
    queue, out, relaid, obs, problem = _relaid(scene_from_dict(goal), scene_from_dict(start), seed)
    _check(queue, out, relaid, obs, problem)
    # with every staying object already moved once, nothing more is inserted
    if relaid.moved:
        record = _record(scene_from_dict(goal))
        with World.from_scene(scene_from_dict(start), seed=0, settle=False) as world:
            again, none = relayout(queue, obs, problem, None, record, world.catalog, seed,
                                   done=set(obs.classes))
        assert again == queue and not none.moved
