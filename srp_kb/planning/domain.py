"""The tabletop rearrangement domain of SRP (seed 3.5.3) as a unified-planning model.

Plain STRIPS with typing, so that every planner (Fast Downward, pyperplan, its
breadth-first search) and any PDDL reader accepts it. The four actions carry the
names and leading arguments of CONTRACT section 4:

- ``pick(obj, from)``: an empty hand takes a movable object that nothing rests on;
  the object leaves every proximity relation it was part of.
- ``place_on(obj, surface, gate)``: onto a surface (capacity many) or on top of a
  plain object (capacity one). ``gate`` is the capacity gate: the target itself for
  a plain object (so ``clear`` gates the stack), the constant ``unbounded`` (always
  clear) for a surface. Reported as ``place_on(obj, surface)``.
- ``place_in(obj, container)``: into a container (capacity many).
- ``place_near(obj, anchor, support)``: proximity through the virtual object of 3.4.2:
  the anchor carries a virtual region attached to its frame, and ``obj`` is put inside
  that region, which lies on the anchor's supporting surface; so it yields
  ``near(obj, anchor)`` and ``on(obj, support)``. Reported as ``place_near(obj, anchor)``.

Quantified effects ("leave every near relation", "nothing rests on it") are expanded
over the problem's objects as constants, so the domain is written per problem and
stays STRIPS. Fluents: on, in, near (stored both ways), rests (supporter of either
kind), unrests (its complement, for the positive "nothing rests on it" test), clear,
placed (not in the hand), holding, handempty; static: surface, container, movable,
stackable, gate.
"""

from __future__ import annotations

from collections.abc import Sequence

from unified_planning.model import Fluent, InstantaneousAction, Object, Problem
from unified_planning.shortcuts import BoolType, UserType

#: the constant gate object of surfaces: always clear, so surfaces hold many objects
UNBOUNDED = "unbounded"
#: the pseudo-surface under a movable object with no supporter (fallen to the ground)
GROUND = "ground"

THING = UserType("thing")

#: action names of the domain, as CONTRACT section 4 spells them
ACTIONS = ("pick", "place_on", "place_in", "place_near")
#: how many leading PDDL parameters each action reports (the rest are bookkeeping)
REPORTED_ARITY = {"pick": 2, "place_on": 2, "place_in": 2, "place_near": 2}


def _fluent(name: str, arity: int) -> Fluent:
    params = {f"x{i}": THING for i in range(arity)}
    return Fluent(name, BoolType(), **params)


FLUENT_ARITY = {
    "on": 2, "in": 2, "near": 2, "rests": 2, "unrests": 2, "clear": 1, "placed": 1,
    "holding": 1, "handempty": 0, "surface": 1, "container": 1, "movable": 1,
    "stackable": 1, "gate": 2,
}


def make_fluents() -> dict[str, Fluent]:
    """Fresh fluents of the domain, by name."""
    return {name: _fluent(name, arity) for name, arity in FLUENT_ARITY.items()}


def add_domain(
    problem: Problem, objects: dict[str, Object], movable: Sequence[str], relatable: Sequence[str]
) -> dict[str, Fluent]:
    """Add the fluents and the four actions to ``problem``.

    ``objects`` are all problem objects by name (``unbounded`` included); ``movable``
    the objects a pick may take (expanded in pick's "nothing rests on it" test);
    ``relatable`` the objects that may stand in a near relation (expanded in pick's
    "leave every near relation" effect).
    """
    f = make_fluents()
    for fl in f.values():
        problem.add_fluent(fl, default_initial_value=False)

    pick = InstantaneousAction("pick", obj=THING, frm=THING)
    o, frm = pick.parameters
    pick.add_precondition(f["movable"](o))
    pick.add_precondition(f["handempty"]())
    pick.add_precondition(f["rests"](o, frm))
    for y in movable:
        pick.add_precondition(f["unrests"](objects[y], o))
    pick.add_effect(f["holding"](o), True)
    pick.add_effect(f["handempty"](), False)
    pick.add_effect(f["placed"](o), False)
    pick.add_effect(f["rests"](o, frm), False)
    pick.add_effect(f["unrests"](o, frm), True)
    pick.add_effect(f["on"](o, frm), False)
    pick.add_effect(f["in"](o, frm), False)
    pick.add_effect(f["clear"](frm), True)
    for c in relatable:
        pick.add_effect(f["near"](o, objects[c]), False)
        pick.add_effect(f["near"](objects[c], o), False)

    def put_down(action: InstantaneousAction, obj, target) -> None:  # noqa: ANN001
        action.add_precondition(f["holding"](obj))
        action.add_effect(f["holding"](obj), False)
        action.add_effect(f["handempty"](), True)
        action.add_effect(f["placed"](obj), True)
        action.add_effect(f["rests"](obj, target), True)
        action.add_effect(f["unrests"](obj, target), False)

    place_on = InstantaneousAction("place_on", obj=THING, surface=THING, gate=THING)
    o, s, g = place_on.parameters
    place_on.add_precondition(f["placed"](s))
    place_on.add_precondition(f["stackable"](s))
    place_on.add_precondition(f["gate"](s, g))
    place_on.add_precondition(f["clear"](g))
    put_down(place_on, o, s)
    place_on.add_effect(f["on"](o, s), True)
    place_on.add_effect(f["clear"](s), False)

    place_in = InstantaneousAction("place_in", obj=THING, container=THING)
    o, c = place_in.parameters
    place_in.add_precondition(f["placed"](c))
    place_in.add_precondition(f["container"](c))
    put_down(place_in, o, c)
    place_in.add_effect(f["in"](o, c), True)
    place_in.add_effect(f["clear"](c), False)

    place_near = InstantaneousAction("place_near", obj=THING, anchor=THING, support=THING)
    o, a, s = place_near.parameters
    place_near.add_precondition(f["rests"](a, s))
    place_near.add_precondition(f["surface"](s))
    put_down(place_near, o, s)
    place_near.add_effect(f["on"](o, s), True)
    place_near.add_effect(f["clear"](s), False)
    place_near.add_effect(f["near"](o, a), True)
    place_near.add_effect(f["near"](a, o), True)

    for action in (pick, place_on, place_in, place_near):
        problem.add_action(action)
    return f
