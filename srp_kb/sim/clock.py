"""Simulated robot time: travel, turning, head motion and observations all advance it."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field


@dataclass
class SimClock:
    """Counts simulated seconds, split by what they were spent on."""

    t: float = 0.0
    spent: dict[str, float] = field(default_factory=lambda: defaultdict(float))

    def advance(self, dt: float, what: str) -> float:
        if dt < 0:
            raise ValueError(f"negative time step {dt}")
        self.t += dt
        self.spent[what] += dt
        return self.t
