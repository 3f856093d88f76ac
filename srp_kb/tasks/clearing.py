"""Clearing room for a place that found none (seed 3.5.3, executor side of the closed loop).

The symbolic plan of :mod:`srp_kb.planning` is over relations, not poses, so it cannot see
that the ring around an anchor or the floor of a container is full. When a place fails for
lack of room, :func:`clear_room` looks for the fewest obstructing objects whose moving
away frees a spot (a what-if test over the place sampler,
:func:`srp_kb.sim.place_poses.freeing`), preferring those whose goal relations a move
keeps (they are in no goal relation that holds now, or their own goal puts them elsewhere),
and inserts the moves: the held object is put down out of the way, each obstructor is
taken to its own goal support when that is unmet (else set aside on the surface it rests
on, out of the way of the target), and the held object is picked again; the failed place
is then retried. Every move is an ordinary ``pick`` / ``place_on`` / ``place_in``, reported
and counted as an executed action.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from srp_kb.planning import Action
from srp_kb.scene.geometry import footprint, z_range

if TYPE_CHECKING:
    from srp_kb.sim.place_poses import Hand
    from srp_kb.sim.world import World
    from srp_kb.tasks.srp import Observation

Relation = tuple[str, str, str]
#: one executed move: the action, whether it succeeded and why
Move = tuple[Action, bool, str]
NO_ROOM = "no reachable free place"


@dataclass(frozen=True)
class ClearConfig:
    """How far around the anchor obstructors are looked for (m, beyond the held object's
    size and the 0.10 m of near) and how many clearings one ``do`` may make."""

    reach: float = 0.06
    max_clearings: int = 4
    #: a pick out of reach: neighbours this close (footprint gap, m) and taller than the
    #: object hem in the palm (half its 0.126 m length beyond the fingers), at most this many moved
    hem_gap: float = 0.07
    max_hemming: int = 2


def _holds(now: set[Relation], rel: Relation) -> bool:
    r, a, b = rel
    return rel in now or (r == "near" and (r, b, a) in now)


def _cost(y: str, goal: Iterable[Relation], now: set[Relation], region: str) -> float:
    """Goal relations of ``y`` that a move aside on ``region`` breaks (a near goal that holds
    now; an on/in goal that holds when it is not ``region``), less a half for an object
    whose own goal is not met yet (it must move anyway)."""
    cost = 0.0
    unmet = False
    for g in goal:
        if y not in g[1:]:
            continue
        ok = _holds(now, g)
        unmet |= not ok and g[1] == y
        if ok and (g[0] == "near" or (g[1] == y and g[2] != region)):
            cost += 1.0
    return cost - 0.5 * unmet


def _root(world: World, graph_support: dict[str, str], obj: str) -> str | None:
    """The furniture under ``obj``'s supporter chain (the table), None if it has none."""
    s = graph_support.get(obj)
    while s is not None and s not in world.static_ids:
        s = graph_support.get(s)
    return s if s in world.bodies else None


def candidates(world: World, held: str, relation: str, target: str, goal: Iterable[Relation],
               now: set[Relation], cfg: ClearConfig | None = None) -> tuple[str, list[str]]:
    """The region the place needs room on (the target for on/in, the anchor's supporter for
    near) and the movable objects resting there that could be in the way: clear (nothing on
    them), within reach of the target, cheapest to move first (:func:`_cost`, then closest)."""
    cfg = cfg or ClearConfig()
    support = world.scene_graph().supporter
    region = target if relation in ("on", "in") else support.get(target)
    if region is None:
        return "", []
    loaded = set(support.values())
    anchor = footprint(world.pose_of(target), world.sizes[target])
    reach = 0.10 + max(world.sizes[held][:2]) + cfg.reach
    goal = list(goal)
    out = []
    for y in world.dynamic_ids():
        if y in (held, target) or support.get(y) != region or y in loaded:
            continue
        d = 0.0 if region == target else footprint(world.pose_of(y), world.sizes[y]).distance(anchor)
        if d <= reach:
            out.append((_cost(y, goal, now, region), d, y))
    return region, [y for *_, y in sorted(out)]


def plan_clearing(world: World, held: str, relation: str, target: str, goal: Iterable[Relation],
                  now: set[Relation], cfg: ClearConfig | None = None, hand: Hand | None = None,
                  ) -> tuple[str, tuple[str, ...]] | None:
    """Where the held object goes meanwhile (the furniture under the target) and which objects
    to move so that a place ``relation`` ``target`` is free; None when no such move helps
    (or a place is free already). ``hand``: how the gripper holds it (default: as now)."""
    from srp_kb.sim.place_motion import held_hand
    from srp_kb.sim.place_poses import freeing, tight, yaw_options

    goal = list(goal)
    region, cands = candidates(world, held, relation, target, goal, now, cfg)
    root = _root(world, world.scene_graph().supporter, target)
    if not cands or root is None:      # (a place on the furniture itself: nowhere else to go)
        return None
    ys = freeing(world, held, relation, target, yaw_options(world.pose_of(held)[5]), cands, tight(),
                 hand or held_hand(world, held))
    return (root, ys) if ys else None


def _destination(world: World, y: str, goal: Iterable[Relation], now: set[Relation], region: str,
                 target: str, root: str, held: str) -> tuple[str, str, bool]:
    """(relation, support, aside) for moving obstructor ``y``: its own unmet on/in goal when
    that is neither the target nor the object set down meanwhile (it is picked again), else
    aside (kept out of the way of the target) on the region it rests on when its goal keeps
    it there, else on the furniture (the table: the most room)."""
    for r, a, b in goal:
        if (a == y and r in ("on", "in") and b not in (target, held) and b in world.bodies
                and not _holds(now, (r, a, b))):
            return r, b, False
    keeps = any(a == y and b == region and r in ("on", "in") for r, a, b in goal)
    if region == target or not keeps:   # nothing keeps it there: the furniture has the most room
        return "on", root, True
    return ("in" if world.catalog.is_container(world.classes[region]) else "on"), region, True


def clear_room(world: World, step: Action, held: str, target: str, goal: Iterable[Relation],
               now: set[Relation], cfg: ClearConfig | None = None) -> list[Move]:
    """Make room for the failed place ``step`` of ``held`` at ``target`` (world ids; ``goal``
    and ``now``, the relations seen, also in world ids): the moves executed, in order (empty
    when no move helps). On success the robot holds ``held`` again, ready to retry ``step``."""
    from srp_kb.sim import manipulation

    relation = {"place_on": "on", "place_in": "in", "place_near": "near"}[step.name]
    goal = list(goal)
    found = plan_clearing(world, held, relation, target, goal, now, cfg)
    if found is None:
        return []
    root, ys = found
    region = target if relation in ("on", "in") else world.scene_graph().supporter[target]
    moves: list[Move] = []

    def run(name: str, args: tuple[str, str], res: manipulation.PrimitiveResult) -> bool:
        moves.append((Action(name, args, ("move_aside", *args)), res.ok, res.reason))
        return res.ok

    if not run("place_on", (held, root), manipulation.place(world, held, "on", root, keep_away=[target, *ys])):
        return moves
    for y in ys:
        if not run("pick", (y, region), manipulation.pick(world, y)):
            return moves
        rel, dest, aside = _destination(world, y, goal, now, region, target, root, held)
        res = manipulation.place(world, y, rel, dest, keep_away=[target] if aside else ())
        if not res.ok and world.held == y and dest != root:   # no room beside: out of the way on the furniture
            run(f"place_{rel}", (y, dest), res)
            rel, dest = "on", root
            res = manipulation.place(world, y, "on", root, keep_away=[target, held])
        if not run(f"place_{rel}", (y, dest), res):
            return moves
    run("pick", (held, root), manipulation.pick(world, held))
    return moves


def hemming(world: World, obj: str, goal: Iterable[Relation], now: set[Relation],
            cfg: ClearConfig | None = None) -> list[str]:
    """Neighbours that may hem in a pick of ``obj``: movable, clear, resting on its supporter,
    taller than it and within ``cfg.hem_gap`` of its footprint; cheapest to move, then
    closest, first."""
    cfg = cfg or ClearConfig()
    support = world.scene_graph().supporter
    region = support.get(obj)
    loaded = set(support.values())
    fp = footprint(world.pose_of(obj), world.sizes[obj])
    top = z_range(world.pose_of(obj), world.sizes[obj])[1]
    goal = list(goal)
    out = []
    for y in world.dynamic_ids():
        if y == obj or support.get(y) != region or y in loaded or y == world.held:
            continue
        d = footprint(world.pose_of(y), world.sizes[y]).distance(fp)
        if d <= cfg.hem_gap and z_range(world.pose_of(y), world.sizes[y])[1] > top:
            out.append((_cost(y, goal, now, region), d, y))
    return [y for *_, y in sorted(out)][: cfg.max_hemming]


def clear_for_pick(world: World, obj: str, goal: Iterable[Relation], now: set[Relation],
                   cfg: ClearConfig | None = None) -> list[Move]:
    """A pick of ``obj`` found no collision-free grasp from any stand: move the taller
    neighbours that hem it in (:func:`hemming`) to their own unmet goal or aside, out of its
    way; the moves executed (empty when there is none). The pick is then retried."""
    from srp_kb.sim import manipulation

    goal = list(goal)
    support = world.scene_graph().supporter
    region = support.get(obj)
    root = _root(world, support, obj)
    if region is None or root is None or world.held is not None:
        return []
    moves: list[Move] = []
    for y in hemming(world, obj, goal, now, cfg):
        res = manipulation.pick(world, y)
        moves.append((Action("pick", (y, region), ("move_aside", y, region)), res.ok, res.reason))
        if not res.ok:
            return moves
        rel, dest, aside = _destination(world, y, goal, now, region, obj, root, obj)
        res = manipulation.place(world, y, rel, dest, keep_away=[obj] if aside else ())
        if not res.ok and world.held == y and dest != root:
            moves.append((Action(f"place_{rel}", (y, dest), ("move_aside", y, dest)), res.ok, res.reason))
            rel, dest = "on", root
            res = manipulation.place(world, y, "on", root, keep_away=[obj])
        moves.append((Action(f"place_{rel}", (y, dest), ("move_aside", y, dest)), res.ok, res.reason))
        if not res.ok:
            return moves
    return moves


def clear_after(world: World, step: Action, obs: Observation, goal: list[Relation],
                log: Callable[[str], None]) -> list[tuple[Action, bool, str]]:
    """After a place found no room, or a pick no grasp: move what is in the way
    (:func:`clear_for_pick`, :func:`clear_room`), logged; the moves executed (perceived ids)."""
    to_world = obs.perception.world_id
    back = {to_world(o): o for o in obs.classes}
    now = {(r, to_world(a), to_world(b)) for r, a, b in obs.graph.relations}
    goal_w = [(r, to_world(a), to_world(b)) for r, a, b in goal]
    if step.name == "pick":
        moves = clear_for_pick(world, to_world(step.args[0]), goal_w, now)
    else:
        moves = clear_room(world, step, to_world(step.args[0]), to_world(step.args[1]), goal_w, now)
    if not moves:     # (the evidence: the what-if found no object whose moving frees a spot)
        log(f"     clearing room: no movable object in the way of {step.name}({', '.join(step.args)})")
    out = []
    for act, ok, why in moves:
        act = Action(act.name, tuple(back.get(x, x) for x in act.args), act.pddl_args)
        log(f"{'ok  ' if ok else 'FAIL'} {act.name}({', '.join(act.args)}) [clearing room]" + ("" if ok else f": {why}"))
        out.append((act, ok, why))
    return out
