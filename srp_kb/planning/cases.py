"""A table of named planning cases with known-valid plans (as unified-planning's
``test/examples/minimals.py`` keeps its problems), used by the tests and the benchmark.

Each case is a start relation set, a goal relation set, the objects' classes and kinds,
the expected status and, for a solvable case, one known-valid plan and the optimal
plan length (number of actions).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from srp_kb.planning.problem import Kind, PlanningProblem, Relation, build_problem

SURFACE: Kind = ("surface", False)
TRAY: Kind = ("surface", True)
OBJ: Kind = ("object", True)
BOX: Kind = ("container", True)


@dataclass(frozen=True)
class PlanningCase:
    name: str
    kinds: dict[str, Kind]
    classes: dict[str, str]
    start: list[Relation]
    goal: list[Relation]
    status: str = "solved"
    known_plan: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)
    optimal_length: int | None = None
    goal_classes: dict[str, str] | None = None

    def problem(self) -> PlanningProblem:
        return build_problem(self.start, self.goal, self.classes, self.goal_classes or self.classes,
                             kinds=self.kinds)


def _case(name: str, objs: dict[str, tuple[str, Kind]], start: list[Relation], goal: list[Relation],
          **kw: object) -> PlanningCase:
    return PlanningCase(name, {k: v[1] for k, v in objs.items()}, {k: v[0] for k, v in objs.items()},
                        start, goal, **kw)  # type: ignore[arg-type]


_TABLE = {"table": ("Table", SURFACE), "tray": ("Tray", TRAY)}

CASES: dict[str, PlanningCase] = {c.name: c for c in [
    _case("already_there", {**_TABLE, "cup": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "cup", "tray")], [("on", "cup", "tray")],
          known_plan=[], optimal_length=0),
    _case("one_move", {**_TABLE, "cup": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "cup", "table")], [("on", "cup", "tray")],
          known_plan=[("pick", ("cup", "table")), ("place_on", ("cup", "tray"))],
          optimal_length=2),
    _case("unstack_first", {**_TABLE, "plate": ("Plate", OBJ), "cup": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "plate", "table"), ("on", "cup", "plate")],
          [("on", "plate", "tray")],
          known_plan=[("pick", ("cup", "plate")), ("place_on", ("cup", "table")),
                      ("pick", ("plate", "table")), ("place_on", ("plate", "tray"))],
          optimal_length=4),
    _case("into_box", {**_TABLE, "box": ("Box", BOX), "coke": ("Coke", OBJ)},
          [("on", "tray", "table"), ("on", "box", "tray"), ("on", "coke", "table")],
          [("in", "coke", "box")],
          known_plan=[("pick", ("coke", "table")), ("place_in", ("coke", "box"))], optimal_length=2),
    _case("near_on_tray", {**_TABLE, "plate": ("Plate", OBJ), "fork": ("Fork", OBJ)},
          [("on", "tray", "table"), ("on", "plate", "table"), ("on", "fork", "table")],
          [("on", "plate", "tray"), ("on", "fork", "tray"), ("near", "fork", "plate")],
          known_plan=[("pick", ("plate", "table")), ("place_on", ("plate", "tray")),
                      ("pick", ("fork", "table")), ("place_near", ("fork", "plate"))],
          optimal_length=4),
    _case("near_breaks_on_move", {**_TABLE, "plate": ("Plate", OBJ), "fork": ("Fork", OBJ)},
          [("on", "tray", "table"), ("on", "plate", "table"), ("on", "fork", "table"),
           ("near", "fork", "plate")],
          [("on", "plate", "tray"), ("near", "fork", "plate")],
          known_plan=[("pick", ("plate", "table")), ("place_on", ("plate", "tray")),
                      ("pick", ("fork", "table")), ("place_near", ("fork", "plate"))],
          optimal_length=4),
    _case("tray_carries_nothing", {**_TABLE, "counter": ("Counter", SURFACE), "cup": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "cup", "tray")],
          [("on", "tray", "counter"), ("on", "cup", "table")],
          known_plan=[("pick", ("cup", "tray")), ("place_on", ("cup", "table")),
                      ("pick", ("tray", "table")), ("place_on", ("tray", "counter"))],
          optimal_length=4),
    _case("two_cups_any_instance", {**_TABLE, "cup_1": ("Cup", OBJ), "cup_2": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "cup_1", "table"), ("on", "cup_2", "tray")],
          [("on", "cup", "tray")], goal_classes={"cup": "Cup", "tray": "Tray"},
          known_plan=[], optimal_length=0),
    _case("capacity_one", {**_TABLE, "plate": ("Plate", OBJ), "cup": ("Cup", OBJ), "bowl": ("Bowl", OBJ)},
          [("on", "tray", "table"), ("on", "plate", "table"), ("on", "cup", "table"), ("on", "bowl", "table")],
          [("on", "cup", "plate"), ("on", "bowl", "plate")], status="unsolvable"),
    _case("stack_cycle", {**_TABLE, "plate": ("Plate", OBJ), "cup": ("Cup", OBJ)},
          [("on", "tray", "table"), ("on", "plate", "table"), ("on", "cup", "table")],
          [("on", "cup", "plate"), ("on", "plate", "cup")], status="unsolvable"),
    _case("table_never_moves", {**_TABLE, "counter": ("Counter", SURFACE)},
          [("on", "tray", "table")], [("on", "table", "counter")], status="unsolvable"),
]}


def random_rearrangement(
    n_objects: int, seed: int, n_surfaces: int = 3, near_p: float = 0.0, n_holders: int = 0
) -> PlanningCase:
    """A generated rearrangement of ``n_objects`` movable objects (benchmark, tests).

    The first ``n_holders`` objects are holders, alternately a movable surface (a tray)
    and a container (a box). A placement puts the objects, in random order, each on a
    fixed surface, on or in an already placed holder, or stacked on an already placed
    clear plain object (so no cycles). Start and goal are two independent placements, so
    most objects must move. With ``near_p`` objects on a surface are paired (near) with a
    mate on the same surface with that probability, as a matching.
    """
    rng = np.random.default_rng(seed)
    surfaces = ["table"] + [f"surface_{i}" for i in range(1, n_surfaces)]
    kinds: dict[str, Kind] = {s: SURFACE for s in surfaces}
    classes = {s: f"Surface{i}" for i, s in enumerate(surfaces)}
    objs = [f"obj_{i:02d}" for i in range(n_objects)]
    for i, o in enumerate(objs):
        kinds[o] = (TRAY if i % 2 == 0 else BOX) if i < n_holders else OBJ
        classes[o] = f"Thing{i:02d}"

    def placement() -> list[Relation]:
        rel: list[Relation] = []
        bases = list(surfaces)
        for o in rng.permutation(objs).tolist():
            base = bases[int(rng.integers(len(bases)))]
            role = kinds[base][0]
            rel.append(("in" if role == "container" else "on", o, base))
            if role == "object":
                bases.remove(base)                  # capacity one
            bases.append(o)
        free = [a for _, a, b in sorted(rel) if kinds[b][0] == "surface"]
        while free:                          # near pairs: a random matching on each surface
            a = free.pop(0)
            mates = [c for c in free if sup(rel, c) == sup(rel, a)]
            if mates and rng.random() < near_p:
                c = mates[int(rng.integers(len(mates)))]
                free.remove(c)
                rel.append(("near", *sorted((a, c))))
        return sorted(rel)

    return PlanningCase(f"random_{n_objects}_{seed}", kinds, classes, placement(), placement())


def sup(relations: list[Relation], obj: str) -> str | None:
    """The supporter of ``obj`` in a relation list."""
    return next((b for r, a, b in relations if r in ("on", "in") and a == obj), None)
