"""Apply a plan to a scene graph symbolically: an independent model of the domain.

Written apart from the PDDL encoding (plain Python over relation triples), so that a
test can check a planner's plan against what the actions mean: where each object
rests, what is near what, what the hand holds. Semantics of CONTRACT section 2 and the
actions of seed 3.5.3: surfaces and containers hold many objects, any other object one.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from srp_kb.errors import PlanningError
from srp_kb.planning.domain import GROUND
from srp_kb.planning.problem import Kind, Relation


@dataclass
class SymbolicState:
    """``support[obj] = (relation, supporter)``; ``near`` unordered pairs; ``held``."""

    kinds: dict[str, Kind]
    support: dict[str, tuple[str, str]] = field(default_factory=dict)
    near: set[frozenset[str]] = field(default_factory=set)
    held: str | None = None

    @classmethod
    def from_relations(
        cls, relations: Iterable[Sequence[str]], kinds: Mapping[str, Kind], held: str | None = None
    ) -> SymbolicState:
        st = cls(dict(kinds), held=held)
        for r, a, b in relations:
            if r in ("on", "in"):
                st.support[a] = (r, b)
            elif r == "near":
                st.near.add(frozenset((a, b)))
        for obj, (_, movable) in kinds.items():
            if movable and obj not in st.support and obj != held and obj != GROUND:
                st.support[obj] = ("on", GROUND)
        return st

    def relations(self) -> list[Relation]:
        rel = [(r, a, b) for a, (r, b) in self.support.items()]
        rel += [("near", *sorted(p)) for p in self.near]
        return sorted(rel)

    def resting_on(self, obj: str) -> list[str]:
        return sorted(a for a, (_, b) in self.support.items() if b == obj)

    def holds(self, rel: Sequence[str]) -> bool:
        r, a, b = rel
        if r == "near":
            return frozenset((a, b)) in self.near
        return self.support.get(a) == (r, b)

    def apply(self, name: str, args: Sequence[str]) -> None:
        """Apply one action; PlanningError when its precondition fails."""
        fail = f"{name}({', '.join(args)})"
        if name == "pick":
            obj, frm = args[:2]
            if self.held is not None:
                raise PlanningError(f"{fail}: the hand holds {self.held}")
            if not self.kinds.get(obj, ("object", False))[1]:
                raise PlanningError(f"{fail}: {obj} is not movable")
            if self.support.get(obj, (None, None))[1] != frm:
                raise PlanningError(f"{fail}: {obj} does not rest on {frm}")
            if self.resting_on(obj):
                raise PlanningError(f"{fail}: {', '.join(self.resting_on(obj))} rests on {obj}")
            del self.support[obj]
            self.near = {p for p in self.near if obj not in p}
            self.held = obj
            return
        obj, target = args[:2]
        if self.held != obj:
            raise PlanningError(f"{fail}: the hand does not hold {obj}")
        if target == obj:
            raise PlanningError(f"{fail}: {obj} cannot go onto itself")
        role = self.kinds.get(target, ("object", False))[0]
        if name == "place_on":
            if role == "container":
                raise PlanningError(f"{fail}: {target} is a container")
            if role == "object" and self.resting_on(target):
                raise PlanningError(f"{fail}: {target} is not clear")
            self.support[obj] = ("on", target)
        elif name == "place_in":
            if role != "container":
                raise PlanningError(f"{fail}: {target} is not a container")
            self.support[obj] = ("in", target)
        elif name == "place_near":
            rel, sup = self.support.get(target, (None, None))
            if sup is None or self.kinds.get(sup, ("object", False))[0] != "surface":
                raise PlanningError(f"{fail}: {target} is not on a surface")
            self.support[obj] = ("on", sup)
            self.near.add(frozenset((obj, target)))
        else:
            raise PlanningError(f"unknown action {name}")
        self.held = None


def apply_plan(
    relations: Iterable[Sequence[str]], kinds: Mapping[str, Kind],
    plan: Iterable[tuple[str, Sequence[str]]], held: str | None = None,
) -> SymbolicState:
    """The state after ``plan`` (pairs of action name and args) from ``relations``."""
    st = SymbolicState.from_relations(relations, kinds, held)
    for name, args in plan:
        st.apply(name, args)
    return st


def unmet(state: SymbolicState, goal: Iterable[Sequence[str]]) -> list[Relation]:
    """Goal relations the state does not satisfy."""
    return [tuple(g) for g in goal if not state.holds(g)]  # type: ignore[misc]
