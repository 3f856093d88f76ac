"""The perception seam of teach/do: ground truth (oracle) or the camera (DIGEST).

``perceive(world, oracle, seed)`` returns the objects the robot believes are in front of
it. The oracle path reads the settled simulator. When ``oracle`` is False and the DIGEST
path is installed (``srp_kb.tasks.perception_digest.perceive_digest(world, seed) ->
Perception``, imported lazily), that path answers; until then ground truth answers and
says so (``source == "oracle"``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from srp_kb.scene.graph import ObjectState

if TYPE_CHECKING:
    from srp_kb.sim.world import World


@dataclass
class Perception:
    """Perceived objects, where they came from, and the scene likelihood (DIGEST)."""

    objects: list[ObjectState]
    source: str                          # "oracle" | "digest"
    likelihood: float | None = None
    #: perceived id -> simulator body id, where they differ (identity when absent)
    to_world: dict[str, str] = field(default_factory=dict)

    def world_id(self, obj_id: str) -> str:
        return self.to_world.get(obj_id, obj_id)


def digest_available() -> bool:
    """True when the camera (DIGEST) path is installed."""
    try:
        mod = importlib.import_module("srp_kb.tasks.perception_digest")
    except ImportError:
        return False
    return hasattr(mod, "perceive_digest")


def perceive(world: World, oracle: bool, seed: int) -> Perception:
    """What the robot sees of ``world``: ground truth with ``oracle``, else DIGEST when installed."""
    if not oracle and digest_available():
        mod = importlib.import_module("srp_kb.tasks.perception_digest")
        return mod.perceive_digest(world, seed)
    return Perception(world.object_states(), "oracle", None)
