"""The tabletop rearrangement domain of SRP (seed 3.5.3) as a unified-planning model.

Plain STRIPS with typing, so that every planner (Fast Downward, pyperplan, its
breadth-first search) and any PDDL reader accepts it. The actions carry the names and
leading arguments of CONTRACT section 4; trailing arguments are bookkeeping, fixed by
static facts, and are not reported:

- ``pick(obj, from, load)``: an empty hand takes a capacity-one object that is ``clear``;
  ``pick_holder`` (reported as ``pick``) takes a movable surface or container (a tray, a
  box) when nothing rests on it (``unrests(y, obj)`` for every movable y). The object
  leaves every proximity relation it was part of.
- ``place_on(obj, surface, gate, load)``: onto a surface (capacity many) or on top of a
  plain object (capacity one). ``gate`` is the capacity gate: the target itself for a
  plain object (so ``clear`` gates the stack), the constant ``unbounded`` (always clear)
  for a surface.
- ``place_in(obj, container, load)``: into a container (capacity many).
- ``place_near(obj, anchor, support, load)``: proximity through the virtual object of
  3.4.2: the anchor carries a virtual region attached to its frame, and ``obj`` is put
  inside that region, which lies on the anchor's supporting surface; so it yields
  ``near(obj, anchor)`` and ``on(obj, support)``. Only for the goal's near pairs.
- ``load(x, t)``: x's load token, x itself for a holder, else ``unbounded``, so that only
  holders' ``unrests`` facts change.

Quantified conditions and effects ("leave every near relation", "nothing rests on it")
are expanded over the problem's objects as constants, so the domain is written per
problem and stays STRIPS. Fluents: on, in, near (stored both ways), rests (supporter of
either kind), unrests (its complement, for holders), clear, placed (not in the hand),
holding, handempty; static: surface, container, movable, plain, holder, stackable, gate,
load, wanted_near (the goal's near pairs, both ways), allowed (only in a problem that rules
out some placements: ``place_on`` / ``place_in`` of obj onto target need ``allowed(obj,
target)``, set for every pair but those that failed for lack of room).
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
#: PDDL action -> the CONTRACT action it is reported as
REPORTED_NAME = {"pick": "pick", "pick_holder": "pick", "place_on": "place_on",
                 "place_in": "place_in", "place_near": "place_near"}
#: how many leading PDDL parameters each action reports (the rest are bookkeeping)
REPORTED_ARITY = {"pick": 2, "pick_holder": 2, "place_on": 2, "place_in": 2, "place_near": 2}


def _fluent(name: str, arity: int) -> Fluent:
    params = {f"x{i}": THING for i in range(arity)}
    return Fluent(name, BoolType(), **params)


FLUENT_ARITY = {
    "on": 2, "in": 2, "near": 2, "rests": 2, "unrests": 2, "clear": 1, "placed": 1,
    "holding": 1, "handempty": 0, "surface": 1, "container": 1, "movable": 1,
    "stackable": 1, "gate": 2, "wanted_near": 2, "plain": 1, "holder": 1, "load": 2,
    "allowed": 2,
}


def make_fluents() -> dict[str, Fluent]:
    """Fresh fluents of the domain, by name."""
    return {name: _fluent(name, arity) for name, arity in FLUENT_ARITY.items()}


def add_domain(
    problem: Problem, objects: dict[str, Object], holders: Sequence[str], movable: Sequence[str],
    relatable: Sequence[str], guard_places: bool = False,
) -> dict[str, Fluent]:
    """Add the fluents and actions to ``problem``.

    ``objects`` are all problem objects by name (``unbounded`` included); ``holders`` the
    movable surfaces and containers (a tray, a box): picking one needs nothing resting on
    it, tested as ``unrests(y, holder)`` for every ``movable`` y (capacity-one objects
    use ``clear``); ``relatable`` the objects of the goal's near relations (expanded in
    pick's "leave every near relation" effect; place_near is only for the pairs marked
    ``wanted_near``). ``load(x, t)`` names x's load token: x itself for a holder, else
    ``unbounded``, so that only holders' unrests facts change. With ``guard_places``,
    place_on and place_in also need the static ``allowed(obj, target)``.
    """
    f = make_fluents()
    for fl in f.values():
        problem.add_fluent(fl, default_initial_value=False)
    del holders  # the holder set is carried by the static facts plain/holder

    def take(action: InstantaneousAction, o, frm, t) -> None:  # noqa: ANN001
        action.add_precondition(f["handempty"]())
        action.add_precondition(f["rests"](o, frm))
        action.add_precondition(f["load"](frm, t))
        action.add_effect(f["holding"](o), True)
        action.add_effect(f["handempty"](), False)
        action.add_effect(f["placed"](o), False)
        action.add_effect(f["rests"](o, frm), False)
        action.add_effect(f["unrests"](o, t), True)
        action.add_effect(f["on"](o, frm), False)
        action.add_effect(f["in"](o, frm), False)
        action.add_effect(f["clear"](frm), True)
        for c in relatable:
            action.add_effect(f["near"](o, objects[c]), False)
            action.add_effect(f["near"](objects[c], o), False)

    pick = InstantaneousAction("pick", obj=THING, frm=THING, load=THING)
    o, frm, t = pick.parameters
    pick.add_precondition(f["plain"](o))
    pick.add_precondition(f["clear"](o))
    take(pick, o, frm, t)

    pick_holder = InstantaneousAction("pick_holder", obj=THING, frm=THING, load=THING)
    o, frm, t = pick_holder.parameters
    pick_holder.add_precondition(f["holder"](o))
    for y in movable:
        pick_holder.add_precondition(f["unrests"](objects[y], o))
    take(pick_holder, o, frm, t)

    def put_down(action: InstantaneousAction, obj, target, t) -> None:  # noqa: ANN001
        action.add_precondition(f["holding"](obj))
        action.add_precondition(f["load"](target, t))
        action.add_effect(f["holding"](obj), False)
        action.add_effect(f["handempty"](), True)
        action.add_effect(f["placed"](obj), True)
        action.add_effect(f["rests"](obj, target), True)
        action.add_effect(f["unrests"](obj, t), False)
        action.add_effect(f["clear"](target), False)

    place_on = InstantaneousAction("place_on", obj=THING, surface=THING, gate=THING, load=THING)
    o, s, g, t = place_on.parameters
    place_on.add_precondition(f["placed"](s))
    place_on.add_precondition(f["stackable"](s))
    place_on.add_precondition(f["gate"](s, g))
    place_on.add_precondition(f["clear"](g))
    put_down(place_on, o, s, t)
    place_on.add_effect(f["on"](o, s), True)
    if guard_places:
        place_on.add_precondition(f["allowed"](o, s))

    place_in = InstantaneousAction("place_in", obj=THING, container=THING, load=THING)
    o, c, t = place_in.parameters
    place_in.add_precondition(f["placed"](c))
    place_in.add_precondition(f["container"](c))
    put_down(place_in, o, c, t)
    place_in.add_effect(f["in"](o, c), True)
    if guard_places:
        place_in.add_precondition(f["allowed"](o, c))

    place_near = InstantaneousAction("place_near", obj=THING, anchor=THING, support=THING, load=THING)
    o, a, s, t = place_near.parameters
    place_near.add_precondition(f["wanted_near"](o, a))
    place_near.add_precondition(f["rests"](a, s))
    place_near.add_precondition(f["surface"](s))
    put_down(place_near, o, s, t)
    place_near.add_effect(f["on"](o, s), True)
    place_near.add_effect(f["near"](o, a), True)
    place_near.add_effect(f["near"](a, o), True)

    for action in (pick, pick_holder, place_on, place_in, place_near):
        problem.add_action(action)
    return f
