"""Plan repair for the closed loop of ``do`` (seed 3.5.3): what failed is fed back to the
planner, and a plan is reordered where the goal still follows, checked symbolically against
what is seen now.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from srp_kb.errors import PlanningError
from srp_kb.planning import Action
from srp_kb.planning.problem import Kind, PlanningProblem, catalog_kind
from srp_kb.planning.symbolic import SymbolicState, unmet

if TYPE_CHECKING:
    from srp_kb.scene.graph import ObjectState
    from srp_kb.tasks.srp import Observation


@dataclass
class Failures:
    """What failed so far in one ``do``, fed back to the planner: picks (tried again as late
    as the goal allows), place_near directions (the other way round is tried next) and
    place_on / place_in targets that found no room (not planned again; 3.5.3)."""

    picks: set[str] = field(default_factory=set)
    near: set[tuple[str, str]] = field(default_factory=set)
    places: set[tuple[str, str]] = field(default_factory=set)
    #: objects the gripper cannot take at all (wider than it opens): planned as immovable
    fixed: set[str] = field(default_factory=set)
    #: (object, partner): put down with their near goal unmet, the partner already in place
    #: (:func:`left_apart`): the partner is brought to it next, not it moved again
    apart: set[tuple[str, str]] = field(default_factory=set)
    #: objects picked and put back on their surface to make room (srp_kb.tasks.relayout): once
    relaid: set[str] = field(default_factory=set)

    def add(self, step: Action, reason: str = "") -> None:
        if step.name == "pick":
            self.picks.add(step.args[0])
            if "wider than the gripper opens" in reason:
                self.fixed.add(step.args[0])
        elif step.name == "place_near":
            self.near.add((step.args[0], step.args[1]))
        else:
            self.places.add((step.args[0], step.args[1]))

    def near_avoided(self, objects: Iterable[str]) -> set[tuple[str, str]]:
        """The place_near directions not to plan while the other way round can be: those that
        failed, and every one that moves an object whose pick failed (a plate hemmed in on
        the tray: the fork is brought to it rather than it to the fork)."""
        objects = list(objects)
        return self.near | self.apart | {(x, y) for x in self.picks for y in objects if y != x}


def left_apart(obs: Observation, step: Action, goal: Iterable[tuple[str, str, str]],
               later: Iterable[Action]) -> set[tuple[str, str]]:
    """The pairs (placed object, partner) of its near goals that are unmet after the place
    ``step`` (seen in ``obs``) where the partner rests on the same supporter, is clear
    (nothing to unstack to move it) and the rest of the plan (``later``) does not pick it: no
    spot beside all its partners was found, and placing the object again would only trade
    one near goal for another (gen_12: a shampoo between a bowl and a plate, near each in
    turn); the partner is brought to it instead."""
    if step.name not in ("place_on", "place_in", "place_near"):
        return set()
    x = step.args[0]
    sup = obs.graph.supporter
    moving = {a.args[0] for a in later if a.name == "pick"}
    out = set()
    for r, a, b in goal:
        if r == "near" and x in (a, b):
            z = b if a == x else a
            if (z not in moving and sup.get(z) is not None and sup.get(z) == sup.get(x)
                    and obs.graph.holds("clear", z) and not obs.graph.holds(r, a, b)):
                out.add((x, z))
    return out


def too_wide(objects: Iterable[ObjectState]) -> set[str]:
    """Movable objects whose perceived footprint is wider, across its narrow side, than the
    gripper opens (a tray): planned as immovable from the first plan on (a pick planned for
    one fails and costs a replan)."""
    from srp_kb.scene.geometry import footprint
    from srp_kb.sim.fetch import MAX_OPENING

    out = set()
    for o in objects:
        if catalog_kind(o.cls)[1]:
            xy = np.asarray(footprint(o.pose, o.size).minimum_rotated_rectangle.exterior.coords)
            if min(np.hypot(*(xy[1] - xy[0])), np.hypot(*(xy[2] - xy[1]))) > MAX_OPENING - 0.002:
                out.add(o.id)
    return out


def _segments(queue: list[Action]) -> list[list[Action]]:
    """The plan cut into pick-and-place segments (each starts with a pick)."""
    segments: list[list[Action]] = []
    for step in queue:
        if step.name == "pick" or not segments:
            segments.append([step])
        else:
            segments[-1].append(step)
    return segments


def _filled(segments: list[list[Action]], i: int, state: SymbolicState) -> str | None:
    """The surface segment ``i``'s place puts something on: the target of a place_on /
    place_in, the supporter of a place_near's anchor (where the anchor rests after the
    segments before it, applied to ``state``, a copy of what is seen now)."""
    put = next((a for a in segments[i] if a.name in ("place_on", "place_in", "place_near")), None)
    if put is None:
        return None
    if put.name != "place_near":
        return put.args[1]
    try:
        for seg in segments[:i]:
            for step in seg:
                state.apply(step.name, step.args)
    except PlanningError:
        return None
    return state.support.get(put.args[1], (None, None))[1]


def clear_before_fill(queue: list[Action], obs: Observation, problem: PlanningProblem,
                       held: str | None) -> list[Action]:
    """Reorder the plan so that objects leave a surface before others are put on it (a plate
    with a spoon on it, a tray with a knife that goes to the table, has less free room; an
    object that is rearranged on a surface is taken before others are put around it), where
    the goal still follows. A place_near fills the surface its anchor rests on; furniture (the
table) is not waited for."""
    segments = _segments(queue)
    kinds = kinds_of(obs, problem)
    swapped: set[tuple[int, int]] = set()    # (earlier, later) segment ids once reordered: never back
    for _ in range(len(segments) ** 2):
        moved = False
        for i in range(len(segments)):
            surface = _filled(segments, i, SymbolicState.from_relations(obs.graph.relations, kinds, held))
            if surface is None or surface not in obs.classes or not catalog_kind(obs.classes[surface])[1]:
                continue      # (furniture, the table, has room enough: filling it waits for nothing)
            j = next((k for k in range(i + 1, len(segments))
                      if segments[k][0].name == "pick" and segments[k][0].args[1] == surface
                      and (id(segments[i]), id(segments[k])) not in swapped), None)
            if j is None:
                continue
            for trial, ahead, passed in _earlier(segments, i, j):
                if still_works(obs, problem, held, [a for part in trial for a in part], problem.goal):
                    swapped.update((id(m), id(q)) for m in ahead for q in passed)
                    segments, moved = trial, True
                    break
            if moved:
                break
        if not moved:
            break
    return [a for part in segments for a in part]


def _earlier(segments: list[list[Action]], i: int, j: int,
             ) -> list[tuple[list[list[Action]], list[list[Action]], list[list[Action]]]]:
    """The reorderings that take segment ``j`` (a pick from the surface segment ``i`` fills)
    earlier, most first, each as (segments, those moved ahead, those they pass): ``j`` before
    ``i``; the segment that brings its place_near's anchor and ``j`` both before ``i`` (a
    plate re-placed near a loofah the plan brings to the tray: the loofah, then the plate,
    taken while nothing is put round it yet); ``j`` just after the earliest segment after
    ``i`` that lets the goal follow (its anchor must be placed first)."""
    seg = segments[j]
    out = [(segments[:i] + [seg] + segments[i:j] + segments[j + 1:], [seg], segments[i:j])]
    near = next((a for a in seg if a.name == "place_near"), None)
    if near is not None:
        a = next((k for k in range(i, j) if segments[k][0].name == "pick"
                  and segments[k][0].args[0] == near.args[1]), None)
        if a is not None and a > i:
            rest = segments[i:a] + segments[a + 1:j]
            out.append((segments[:i] + [segments[a], seg] + rest + segments[j + 1:], [segments[a], seg], rest))
    out += [(segments[:k] + [seg] + segments[k:j] + segments[j + 1:], [seg], segments[k:j]) for k in range(i + 1, j)]
    return out


def kinds_of(obs: Observation, problem: PlanningProblem) -> dict[str, Kind]:
    kinds = dict(problem.kinds)
    for oid, cls in obs.classes.items():
        if oid not in kinds:
            kinds[oid] = catalog_kind(cls)
    return kinds


def still_works(obs: Observation, problem: PlanningProblem, held: str | None,
                 queue: list[Action], goal: list[tuple[str, str, str]]) -> bool:
    """Does the rest of the plan, applied to what is seen now, still reach the goal?"""
    state = SymbolicState.from_relations(obs.graph.relations, kinds_of(obs, problem), held)
    try:
        for step in queue:
            state.apply(step.name, step.args)
    except PlanningError:
        return False
    return not unmet(state, goal)


def surprises(expected: SymbolicState, obs: Observation, held: str | None) -> str:
    """What is seen that the plan did not expect (supporters and near relations)."""
    seen = SymbolicState.from_relations(obs.graph.relations, expected.kinds, held)
    out = []
    for obj, (rel, sup) in sorted(expected.support.items()):
        now = seen.support.get(obj)
        if obj != held and now != (rel, sup):
            out.append(f"{obj} is {'held' if now is None else f'{now[0]} {now[1]}'}, expected {rel} {sup}")
    out += [f"{'/'.join(sorted(p))} no longer near" for p in sorted(expected.near, key=sorted) if p not in seen.near]
    return "; ".join(out[:3])


def defer(queue: list[Action], failed: set[str], obs: Observation, problem: PlanningProblem,
           held: str | None) -> list[Action]:
    """Move the pick-and-place of an object whose pick failed as late in the plan as the
    goal allows (checked symbolically from what is seen), so the robot tries the rest of
    the table first and reaches for it again later, from another base pose."""
    segments = _segments(queue)
    for i, seg in enumerate(segments):
        if seg[0].name != "pick" or seg[0].args[0] not in failed:
            continue
        rest = segments[:i] + segments[i + 1:]
        for j in range(len(rest), i, -1):            # as late as the goal allows
            trial = rest[:j] + [seg] + rest[j:]
            flat = [a for part in trial for a in part]
            if still_works(obs, problem, held, flat, problem.goal):
                return flat
    return queue


def hasten(queue: list[Action], obj: str | None, obs: Observation, problem: PlanningProblem,
           held: str | None) -> list[Action]:
    """Move the pick-and-place of ``obj`` to the front of the plan where the goal still
    follows: after its neighbours were moved out of its way (``srp_kb.tasks.clearing``), the
    robot takes it before anything is put back beside it."""
    if obj is None or held is not None:
        return queue
    segments = _segments(queue)
    for i, seg in enumerate(segments):
        if i and seg[0].name == "pick" and seg[0].args[0] == obj:
            flat = [a for part in [seg, *segments[:i], *segments[i + 1:]] for a in part]
            if still_works(obs, problem, held, flat, problem.goal):
                return flat
            break
    return queue
