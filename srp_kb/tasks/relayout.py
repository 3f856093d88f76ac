"""Moving an object that stays on a surface when the objects still to come fit there only
if it moves too (seed 3.5.3: the plan is over relations; 3.4.2: the demonstrated goal is
one arrangement, and the surface must hold all of its objects at once).

The planner leaves an object whose goal relation already holds where it is: the remote on
the tray stays. But where it rests can leave no room for the rest: gen_30's tray (39 x 29 cm
inside) takes a plate, a lying shampoo (19 x 8 cm), a coke and the remote, with the near
gaps of the goal between them, only with the remote moved (:func:`~srp_kb.tasks.layout.plan_layout`
finds no layout around it, one with it laid out too). :func:`relayout` checks, for each
movable surface the plan fills, whether the objects coming there fit around what stays; where
they do not, but would with one of the staying objects (or all of them) laid out as well, a
pick of it and a place back on that surface go in front of the first fill, and the layout
found is returned: its slots are the first place hints of those objects.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from srp_kb.planning import Action
from srp_kb.planning.problem import catalog_kind
from srp_kb.planning.symbolic import SymbolicState
from srp_kb.tasks.layout import plan_layout
from srp_kb.tasks.replan import Failures, _filled, _segments, kinds_of, still_works

if TYPE_CHECKING:
    from shapely.geometry import Polygon

    from srp_kb.kb import TaskRecord
    from srp_kb.planning.problem import PlanningProblem
    from srp_kb.scene.catalog import Catalog
    from srp_kb.tasks.srp import Observation

PLACES = ("place_on", "place_in", "place_near")


@dataclass(frozen=True)
class Relaid:
    """A layout :func:`relayout` found: the surface, the objects it moves there to make room,
    and every laid object's footprint (world, by start id)."""

    surface: str = ""
    moved: tuple[str, ...] = ()
    slots: Mapping[str, Polygon] = field(default_factory=dict)


def relayout(queue: list[Action], obs: Observation, problem: PlanningProblem, held: str | None,
             record: TaskRecord, catalog: Catalog, seed: int, done: Collection[str] = (),
             ) -> tuple[list[Action], Relaid]:
    """The plan with a pick and a place back on the surface in front of the first fill of a
    movable surface (a tray, a plate) for the staying objects whose moving is what lets the
    objects coming there fit (:func:`plan_layout`, seeded by ``seed``; one object, the
    largest first, else all of them), where the goal still follows (checked symbolically
    from what is seen); and the layout found (an empty :class:`Relaid` where nothing was
    inserted). Objects in ``done`` (moved so once already) are not moved again."""
    segments = _segments(queue)
    kinds = kinds_of(obs, problem)
    seen = obs.perception.objects
    sup = obs.graph.supporter
    goal_support = {problem.matching.get(a): problem.matching.get(b) for r, a, b in record.goal if r in ("on", "in")}
    picked = {a.args[0] for a in queue if a.name == "pick"}
    checked: set[str] = set()
    for i, seg in enumerate(segments):
        surface = _filled(segments, i, SymbolicState.from_relations(obs.graph.relations, kinds, held))
        if (surface is None or surface in checked or seg[0].name != "pick" or surface not in obs.classes
                or not catalog_kind(obs.classes[surface])[1]):
            continue
        checked.add(surface)
        obj = next(a.args[0] for a in seg if a.name in PLACES)
        moving = [a.args[0] for part in segments[i + 1:] for a in part if a.name == "pick"]
        if plan_layout(record, problem.matching, seen, sup, catalog, obj, surface,
                       np.random.default_rng(seed), moving=moving) is not None:
            continue
        size = {o.id: float(np.prod(o.size[:2])) for o in seen}
        staying = sorted((o for o in obs.classes if sup.get(o) == surface and goal_support.get(o) == surface
                          and o not in picked and o not in done and kinds.get(o, ("", False))[1]
                          and obs.graph.holds("clear", o)), key=lambda o: -size.get(o, 0.0))
        for extra in [[o] for o in staying] + ([staying] if len(staying) > 1 else []):
            slots = plan_layout(record, problem.matching, seen, sup, catalog, obj, surface,
                                np.random.default_rng(seed), moving=[*moving, *extra])
            if slots is None:
                continue
            put = "place_in" if catalog.is_container(obs.classes[surface]) else "place_on"
            moves = [[Action("pick", (o, surface)), Action(put, (o, surface))] for o in extra]
            trial = [a for part in [*segments[:i], *moves, *segments[i:]] for a in part]
            if still_works(obs, problem, held, trial, problem.goal):
                return trial, Relaid(surface, tuple(extra), slots)
    return queue, Relaid()


def make_room(queue: list[Action], obs: Observation, problem: PlanningProblem, held: str | None,
              record: TaskRecord, catalog: Catalog, seed: int, failed: Failures,
              log: Callable[[str], None]) -> tuple[list[Action], Relaid]:
    """:func:`relayout` in the loop of ``do``: each object moved so at most once per do
    (``failed.relaid``), a progress line when the plan changed."""
    queue, relaid = relayout(queue, obs, problem, held, record, catalog, seed, failed.relaid)
    if relaid.moved:
        failed.relaid |= set(relaid.moved)
        log(f"     making room on {relaid.surface}: {', '.join(relaid.moved)} laid out with the rest")
    return queue, relaid


def slot_hint(relaid: Relaid, step: Action, supporter: Mapping[str, str | None]) -> list[Polygon]:
    """The placed object's slot in the layout :func:`relayout` found, for a place of it on
    that layout's surface (directly, or near an anchor resting there); else []."""
    if step.name not in PLACES or step.args[0] not in relaid.slots:
        return []
    surface = supporter.get(step.args[1]) if step.name == "place_near" else step.args[1]
    return [relaid.slots[step.args[0]]] if surface == relaid.surface else []
