"""Arm IK does not depend on where the base faces: a target fixed in the robot's frame is
solved at every base yaw (pybullet's Jacobian of a fixed base is in the base frame)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.sim.arm import ArmIK, top_down
from srp_kb.sim.client import SimClient
from srp_kb.sim.fetch import Fetch


@pytest.fixture(scope="module")
def ik():
    client = SimClient()
    solver = ArmIK(Fetch(client), seed=0)
    yield solver
    solver.close()
    client.close()


@given(st.floats(-math.pi, math.pi), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.integers(0, 3))
@settings(max_examples=15, deadline=None)
def test_ik_solves_at_any_base_yaw(ik, yaw: float, bx: float, by: float, k: int) -> None:
    ik.real.set_base_pose(bx, by, yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    fwd, side = 0.6, 0.08
    target = np.array([bx + c * fwd - s * side, by + s * fwd + c * side, 0.88])
    quat = top_down(yaw + k * math.pi / 2)
    q = ik.solve(target, quat)
    assert q is not None
    pos, _ = ik.fk(q, (bx, by, yaw))
    assert np.linalg.norm(pos - target) < 0.01
