"""Bounded effort for the executor's motion planning (seed 3.5.3: a primitive either finds a
collision-free trajectory or reports failure, so the closed loop can replan; it must report
in bounded time).

The cost of a pick or place plan is almost all IK (a failing solve runs every seed to its
iteration cap), so effort is counted in IK iterations (:attr:`srp_kb.sim.arm.ArmIK.work`),
a deterministic proxy for CPU time (about 2 ms each here): the same seed spends the same
budget on any machine. :func:`ik_budget` caps the iterations done inside a ``with`` block;
nested budgets take the smaller remainder, so a stand check inside a place inside a ``do``
is bounded by all three. Once a budget is spent every solve inside it returns None at once,
and the planner's search ends as for an unreachable pose.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from srp_kb.sim.arm import ArmIK
    from srp_kb.sim.world import World


@dataclass(frozen=True)
class EffortConfig:
    """IK iterations (about 2 ms of CPU each) one step may spend."""

    #: one stand's feasibility check (a full plan of the grasp or place from there)
    stand: int = 4000
    #: one pick or one place primitive, its stands and retries included
    primitive: int = 20000
    #: stands tried by a reposition of the base (closest first, spread over directions)
    stands: int = 6


@dataclass
class Budget:
    """A running budget: how much of it is spent and whether it ran out."""

    ik: ArmIK
    start: int
    limit: int

    @property
    def spent(self) -> int:
        return self.ik.work - self.start

    @property
    def exhausted(self) -> bool:
        return self.ik.work >= self.limit


@contextmanager
def ik_budget(world: World, iterations: int) -> Iterator[Budget]:
    """At most ``iterations`` IK iterations inside the block (and no more than an enclosing
    budget has left); the previous limit is restored after it."""
    from srp_kb.sim.arm import ik_of

    ik = ik_of(world)
    prev = ik.limit
    limit = ik.work + max(0, int(iterations))
    ik.limit = limit if prev is None else min(prev, limit)
    try:
        yield Budget(ik, ik.work, ik.limit)
    finally:
        ik.limit = prev
