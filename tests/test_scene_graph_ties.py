"""Regression: two equally good supporters (same top, same overlap) are chosen the same way
before and after a rigid motion of the scene (a tie goes to the smaller id)."""

from __future__ import annotations

import math

from srp_kb.scene.graph import ObjectState, compute_scene_graph


def _turn(states: list[ObjectState], theta: float) -> list[ObjectState]:
    c, s = math.cos(theta), math.sin(theta)
    out = []
    for o in states:
        x, y, z, r, p, yaw = o.pose
        out.append(ObjectState(o.id, o.cls, (c * x - s * y, s * x + c * y, z, r, p, yaw + theta), o.size))
    return out


def test_tied_supporters_survive_a_turn() -> None:
    states = [
        ObjectState("o0", "Bowl", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.095, 0.095, 0.055)),
        ObjectState("o1", "Cup", (0.0, 0.0, 0.095, math.pi / 2, 0.0, 2.0), (0.08, 0.08, 0.1)),
        ObjectState("o2", "Cup", (0.0, 0.0, 0.095, math.pi / 2, 0.0, 0.0), (0.08, 0.08, 0.1)),
        ObjectState("o3", "Table", (0.0, 0.0, 0.135, 0.0, 0.0, 0.0), (1.2, 0.8, 0.74)),
    ]
    before = compute_scene_graph(states, "tabletop")
    for theta in (0.3, 1.0, 2.5):
        assert compute_scene_graph(_turn(states, theta), "tabletop").relations == before.relations
