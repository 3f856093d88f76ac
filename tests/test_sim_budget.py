"""Bounded planning effort (srp_kb.sim.budget).

Regression of gen_0 (generated tasks, seed 0): one place on a crowded tray never ended
(over 45 min of wall time): every sampled pose's IK failed from here, with the tight
clearances, and from each of up to 12 stands, three tries over. IK iterations are now
counted and capped per stand check, per primitive and per ``do``; a spent budget makes
every further solve return None at once, so the primitive reports a failure."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.paths import scenes_dir
from srp_kb.scene.loader import load_scene
from srp_kb.sim.arm import CHAIN, ik_of, top_down
from srp_kb.sim.budget import ik_budget
from srp_kb.sim.manipulation import _attach, place
from srp_kb.sim.world import World

DINNER = scenes_dir() / "tabletop" / "start_dinner_a.yaml"


@pytest.fixture(scope="module")
def world() -> Iterator[World]:
    with World.from_scene(load_scene(DINNER), seed=0, settle=False) as w:
        yield w


targets = st.tuples(st.floats(-0.3, 1.3), st.floats(-0.8, 0.8), st.floats(0.3, 1.6), st.floats(-3.1, 3.1))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(targets, min_size=1, max_size=4), st.integers(0, 400), st.integers(0, 400))
def test_no_solve_spends_past_its_budget(world: World, poses, outer, inner) -> None:
    """Random targets (reachable or not) solved inside nested budgets: the iterations spent
    never pass the outer budget nor, inside the inner block, the inner one; the limit is
    restored after each block."""
    ik = ik_of(world)
    cur = world.robot.joint_positions(CHAIN)
    before = ik.limit
    with ik_budget(world, outer) as b_out:
        ik.solve(np.array(poses[0][:3]), top_down(poses[0][3]), current=cur)
        with ik_budget(world, inner) as b_in:
            for x, y, z, yaw in poses:
                ik.solve(np.array([x, y, z]), top_down(yaw), current=cur)
            assert b_in.spent <= inner
        assert b_out.spent <= outer
        assert ik.limit == b_out.limit
    assert ik.limit == before


@settings(max_examples=2, deadline=None)
@given(st.integers(0, 20))
def test_a_place_ends_within_its_budget(budget_n: int) -> None:
    """A held fork put on the tray inside a budget too small to plan the path: the place
    reports the failure, naming the spent budget, having spent no more than it."""
    with World.from_scene(load_scene(DINNER), seed=0, settle=False) as world:
        ik = ik_of(world)
        fork = world.pose_of("fork")
        q = ik.solve(np.array([fork[0], fork[1], fork[2] + 0.06]), top_down(0.0),
                     current=world.robot.joint_positions(CHAIN))
        assert q is not None
        world.robot.reset_joints(dict(zip(CHAIN, q.tolist(), strict=True)))
        _attach(world, "fork")
        with ik_budget(world, budget_n) as budget:
            res = place(world, "fork", "on", "tray")
        assert budget.spent <= budget_n
        assert not res.ok and budget.exhausted
        assert res.reason.startswith("no reachable free place") and "budget" in res.reason


@settings(max_examples=2, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6))
def test_a_reposition_checks_at_most_its_stands_on_generated_tables(seed: int, stands: int) -> None:
    """On a generated table, a reposition whose feasibility never holds checks at most
    ``max_stands`` stands, each inside its stand budget, and leaves the base where it was."""
    from srp_kb.scene.generate import generate_task
    from srp_kb.scene.loader import scene_from_dict
    from srp_kb.sim.reach import reposition_base

    _, start = generate_task(np.random.default_rng(seed))
    with World.from_scene(scene_from_dict(start), seed=0, settle=False) as world:
        ik = ik_of(world)
        spent: list[int] = []

        def never() -> bool:
            w0 = ik.work
            ik.solve(np.array([9.0, 9.0, 1.0]), top_down(0.0))       # out of reach: no work
            ik.solve(np.array(world.pose_of(world.dynamic_ids()[0])[:3]) + [0.0, 0.0, 0.1], top_down(0.0))
            spent.append(ik.work - w0)
            return False

        before = world.robot.base_pose()
        target = np.array(world.pose_of(world.dynamic_ids()[0])[:2])
        assert not reposition_base(world, target, never, max_stands=stands, stand_effort=40)
        assert len(spent) <= stands and all(s <= 40 for s in spent)
        assert np.allclose(world.robot.base_pose(), before)
