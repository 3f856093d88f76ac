"""Start scene graph + goal relations -> a unified-planning problem (seed 3.5.3).

The goal is the goal scene's on, in and near relations (not its poses). Goal objects are
matched to start objects by class; where a class has several instances, the instance
that serves is chosen by :func:`match_goal_objects` (the assignment that leaves the most
goal relations already true in the start, found by local search over swaps), so the goal
handed to the planner is a plain conjunction that every STRIPS planner accepts.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from unified_planning.model import Object, Problem

from srp_kb.errors import PlanningError
from srp_kb.planning.domain import GROUND, THING, UNBOUNDED, add_domain

Relation = tuple[str, str, str]
#: role of an object: "surface" (holds many, on), "container" (holds many, in), "object"
#: (holds one stacked object) and whether a pick may take it
Kind = tuple[str, bool]

GOAL_RELATIONS = ("on", "in", "near")


def catalog_kind(cls: str) -> Kind:
    """Role and movability of a class from the ontology catalog (landmarks stay put)."""
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    info = cat.get(cls)
    role = "container" if cat.is_container(cls) else "surface" if cat.is_surface(cls) else "object"
    return role, not info.is_landmark


@dataclass
class PlanningProblem:
    """A posed problem: the UP model, and how its names map to the scenes."""

    up: Problem
    objects: list[str]                       # start object ids (planning constants)
    goal: list[Relation]                     # goal relations over start ids
    matching: dict[str, str]                 # goal object id -> start object id
    kinds: dict[str, Kind]                   # start object id -> (role, movable)
    start: list[Relation]                    # start relations (on/in/near)
    held: str | None = None
    notes: list[str] = field(default_factory=list)
    #: near goals closing a cycle of near goals, left to follow from their neighbours
    dropped: list[Relation] = field(default_factory=list)


def _index(relations: Iterable[Sequence[str]]) -> list[Relation]:
    out = []
    for rel in relations:
        r, a, b = (str(x) for x in rel)
        if r in GOAL_RELATIONS:
            out.append((r, a, b) if r != "near" else ("near", *sorted((a, b))))
    return sorted(set(out))


def _satisfied(goal: Sequence[Relation], start: set[Relation], m: Mapping[str, str]) -> int:
    n = 0
    for r, a, b in goal:
        x, y = m[a], m[b]
        if r == "near":
            x, y = sorted((x, y))
        n += (r, x, y) in start
    return n


def match_goal_objects(
    goal_relations: Iterable[Sequence[str]], start_relations: Iterable[Sequence[str]],
    start_classes: Mapping[str, str], goal_classes: Mapping[str, str],
) -> dict[str, str]:
    """An injective class-preserving map goal object -> start object.

    Objects whose id appears in both scenes with the same class keep it where that does
    not lower the score; the score is the number of goal relations already true in the
    start, improved by swapping and re-assigning instances until no move helps.
    Raises PlanningError naming a goal class that the start lacks (or has too few of).
    """
    goal = _index(goal_relations)
    start = set(_index(start_relations))
    by_cls: dict[str, list[str]] = defaultdict(list)
    for sid, cls in sorted(start_classes.items()):
        by_cls[cls].append(sid)
    wanted: dict[str, list[str]] = defaultdict(list)
    for gid, cls in sorted(goal_classes.items()):
        wanted[cls].append(gid)
    problems = []
    for cls, gids in sorted(wanted.items()):
        have = by_cls.get(cls, [])
        if not have:
            problems.append(f"the goal needs a {cls} ({', '.join(gids)}) but the start scene has none")
        elif len(have) < len(gids):
            problems.append(f"the goal needs {len(gids)} {cls} ({', '.join(gids)}) but the start scene has {len(have)}")
    if problems:
        raise PlanningError(problems)
    m: dict[str, str] = {}
    for cls, gids in wanted.items():
        free = list(by_cls[cls])
        same = [g for g in gids if g in free]
        for g in same:
            m[g] = g
            free.remove(g)
        for g in gids:
            if g not in m:
                m[g] = free.pop(0)
    score = _satisfied(goal, start, m)
    improved = True
    while improved:
        improved = False
        for cls, gids in sorted(wanted.items()):
            for g in gids:
                options = [s for s in by_cls[cls] if s != m[g]]
                for s in options:
                    other = next((h for h in gids if m[h] == s), None)
                    trial = dict(m)
                    trial[g] = s
                    if other is not None:
                        trial[other] = m[g]
                    new = _satisfied(goal, start, trial)
                    if new > score:
                        m, score, improved = trial, new, True
    return m


def build_problem(
    start: object, goal_relations: Iterable[Sequence[str]], start_classes: Mapping[str, str],
    goal_classes: Mapping[str, str], *, held: str | None = None,
    kinds: Mapping[str, Kind] | None = None, kind_of: Callable[[str], Kind] = catalog_kind,
    name: str = "srp_rearrange", prefer_near: Iterable[Sequence[str]] = (),
    avoid_near: Iterable[tuple[str, str]] = (), avoid_place: Iterable[tuple[str, str]] = (),
) -> PlanningProblem:
    """The planning problem from a start scene graph to the goal relations.

    ``start`` is a SceneGraph (its ``relations`` are read) or a plain list of relation
    triples; ``start_classes``/``goal_classes`` map object id -> class; ``held`` is an
    object in the robot's hand (it rests nowhere); ``kinds`` overrides role and
    movability per start object id (default: ``kind_of`` of its class); near goals in
    ``prefer_near`` (start ids) are kept first when near goals form a cycle; a direction
    ``(obj, anchor)`` in ``avoid_near`` (a place_near that failed) is not offered while
    the other direction is (and can be: its object is movable); a pair ``(obj, target)`` in ``avoid_place`` (a place_on /
    place_in that found no room) is not offered again, unless the goal itself puts obj
    on or in target.
    """
    start_rel = _index(getattr(start, "relations", start))
    goal_rel = _index(goal_relations)
    for r, a, b in goal_rel:
        for x in (a, b):
            if x not in goal_classes:
                raise PlanningError(f"goal relation {r}({a}, {b}) names '{x}', which the goal scene lacks")
    matching = match_goal_objects(goal_rel, start_rel, start_classes, goal_classes)
    goal = sorted({
        (r, *sorted((matching[a], matching[b]))) if r == "near" else (r, matching[a], matching[b])
        for r, a, b in goal_rel
    })
    kinds_all: dict[str, Kind] = {}
    for sid, cls in start_classes.items():
        kinds_all[sid] = kinds[sid] if kinds and sid in kinds else kind_of(cls)
    supporter: dict[str, str] = {}
    for r, a, b in start_rel:
        if r in ("on", "in"):
            supporter[a] = b
            if b not in kinds_all:                     # e.g. building scenes' floor
                kinds_all[b] = ("surface", False)
    notes: list[str] = []
    for sid, (_, mov) in sorted(kinds_all.items()):
        if mov and sid not in supporter and sid != held:
            supporter[sid] = GROUND
            kinds_all.setdefault(GROUND, ("surface", False))
            notes.append(f"{sid} has no supporter: it rests on the ground")
    for r, a, b in goal:
        if r == "near" and any(supporter_kind(kinds_all, goal, x) == "container" for x in (a, b)):
            notes.append(f"near({a}, {b}) inside a container is implied by sharing it; not planned")
    goal = [g for g in goal if not (g[0] == "near" and any(
        supporter_kind(kinds_all, goal, x) == "container" for x in g[1:]))]

    goal, dropped = _near_forest(goal, _index(prefer_near))
    notes += [f"near({a}, {b}) closes a cycle of near goals: expected to follow from its neighbours, not planned"
              for _, a, b in dropped]

    names = sorted(kinds_all)
    problem = Problem(name)
    objs = {n: Object(n, THING) for n in [*names, UNBOUNDED]}
    problem.add_objects(objs.values())
    movable = [n for n in names if kinds_all[n][1]]
    holders = [n for n in movable if kinds_all[n][0] != "object"]
    relatable = sorted({x for r, a, b in goal if r == "near" for x in (a, b)})
    goal_puts = {(a, b) for r, a, b in goal if r in ("on", "in")}
    blocked = {(a, b) for a, b in avoid_place if (a, b) not in goal_puts and a in kinds_all and b in kinds_all}
    f = add_domain(problem, objs, holders, movable, relatable, guard_places=bool(blocked))
    set_init = problem.set_initial_value
    set_init(f["clear"](objs[UNBOUNDED]), True)
    rests_on = defaultdict(list)
    for a, b in supporter.items():
        rests_on[b].append(a)
    for n in names:
        role, mov = kinds_all[n]
        o = objs[n]
        if n == GROUND:
            pass          # what fell off the table can be picked from it, nothing is placed on it
        elif role == "surface":
            set_init(f["surface"](o), True)
        if role == "container":
            set_init(f["container"](o), True)
        elif n != GROUND:
            set_init(f["stackable"](o), True)
            set_init(f["gate"](o, objs[UNBOUNDED] if role == "surface" else o), True)
        if mov:
            set_init(f["movable"](o), True)
            set_init(f["plain" if role == "object" else "holder"](o), True)
        set_init(f["load"](o, o if n in holders else objs[UNBOUNDED]), True)
        if n != held:
            set_init(f["placed"](o), True)
        if not rests_on.get(n):
            set_init(f["clear"](o), True)
    for a, b in supporter.items():
        set_init(f["rests"](objs[a], objs[b]), True)
        rel = "in" if kinds_all[b][0] == "container" else "on"
        set_init(f[rel](objs[a], objs[b]), True)
    for y in movable:
        for x in holders:
            if supporter.get(y) != x:
                set_init(f["unrests"](objs[y], objs[x]), True)
    if blocked:
        for a in movable:
            for b in names:
                if b != a and (a, b) not in blocked:
                    set_init(f["allowed"](objs[a], objs[b]), True)
    for r, a, b in start_rel:
        if r == "near" and a in relatable and b in relatable:
            set_init(f["near"](objs[a], objs[b]), True)
            set_init(f["near"](objs[b], objs[a]), True)
    avoid = set(avoid_near)
    for r, a, b in goal:
        if r == "near":
            for x, y in ((a, b), (b, a)):
                # a failed direction stays offered where the other cannot serve (failed too, or
                # its object cannot be moved: a tray wider than the gripper)
                other_fails = (y, x) in avoid or not kinds_all.get(y, ("", False))[1]
                if (x, y) not in avoid or other_fails:
                    set_init(f["wanted_near"](objs[x], objs[y]), True)
    if held is None:
        set_init(f["handempty"](), True)
    else:
        set_init(f["holding"](objs[held]), True)
    for r, a, b in goal:
        problem.add_goal(f[r](objs[a], objs[b]))
    return PlanningProblem(problem, names, goal, matching, kinds_all, start_rel, held, notes, dropped)


def supporter_kind(kinds: Mapping[str, Kind], goal: Sequence[Relation], obj: str) -> str | None:
    """The role of ``obj``'s supporter in the goal (None when the goal does not say)."""
    for r, a, b in goal:
        if r in ("on", "in") and a == obj:
            return kinds.get(b, ("object", False))[0]
    return None


def _near_forest(goal: Sequence[Relation], prefer: Sequence[Relation] = ()) -> tuple[list[Relation], list[Relation]]:
    """Keep a spanning forest of the goal's near relations (each placement makes one).

    A place_near makes its object near one anchor, so a cycle of near goals (three
    objects all near each other) cannot be planned edge by edge; the edges closing a
    cycle are dropped (returned second), by union-find over the edges in sorted order,
    those in ``prefer`` first.
    """
    parent: dict[str, str] = {}

    def root(x: str) -> str:
        while parent.setdefault(x, x) != x:
            x = parent[x]
        return x

    kept, dropped = [], []
    first = set(prefer)
    for rel in sorted(goal, key=lambda g: (g not in first, g)):
        if rel[0] != "near":
            kept.append(rel)
            continue
        ra, rb = root(rel[1]), root(rel[2])
        if ra == rb:
            dropped.append(rel)
        else:
            parent[ra] = rb
            kept.append(rel)
    return sorted(kept), dropped
