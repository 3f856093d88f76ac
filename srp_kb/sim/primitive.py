"""The result every primitive (navigate_to, look_at, pick, place) returns."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PrimitiveResult:
    """``ok`` or not, with a reason for a user; ``duration`` is simulated seconds."""

    ok: bool
    reason: str = ""
    duration: float = 0.0

    def __bool__(self) -> bool:
        return self.ok
