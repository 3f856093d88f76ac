"""Clearing room (srp_kb.tasks.clearing): on generated crowded anchors the clearing plan
exists whenever moving the neighbours away frees a place, names only neighbours, frees a
spot where the relation holds by the scene-graph rule, sets the neighbours aside out of the
way, and reaches the goal symbolically; a can fits a bowl by its round footprint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.planning.problem import catalog_kind
from srp_kb.planning.symbolic import SymbolicState
from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.scene.loader import scene_from_dict
from srp_kb.sim.place_poses import (
    Hand,
    PlaceConfig,
    circle_outline,
    sample_place_poses,
    tight,
    yaw_options,
)
from srp_kb.sim.world import World
from srp_kb.tasks.clearing import _cost, candidates, plan_clearing

HAND = Hand(0.0, 0.0, math.pi / 2)
FAR = (50.0, 50.0, 0.0, 0.0, 0.0, 0.0)


@st.composite
def crowded(draw: st.DrawFn) -> dict:
    """A table (random size and yaw) with an anchor ringed by 2-7 cans at a random gap, and
    the object to place standing in a far corner."""
    length, width = draw(st.floats(1.0, 1.6)), draw(st.floats(0.7, 0.9))
    yaw = draw(st.floats(-math.pi, math.pi))
    anchor = draw(st.sampled_from(["Cup", "Bowl", "Mug", "Milk"]))
    held = draw(st.sampled_from(["Cup", "Coke", "Milk", "Sprite"]))
    ax, ay = draw(st.floats(-0.15, 0.15)), draw(st.floats(-0.12, 0.12))
    n = draw(st.integers(2, 7))
    ring = draw(st.floats(0.10, 0.13))
    turn = draw(st.floats(0, 2 * math.pi))
    objects = [{"class": "Table", "id": "table", "pose": [0.0, 0.0, 0.0, 0.0, 0.0, yaw],
                "size": [length, width, 0.74]},
               {"class": anchor, "id": "anchor", "at": [ax, ay], "on": "table"},
               {"class": held, "id": "held", "at": [-length / 2 + 0.1, -width / 2 + 0.1], "on": "table"}]
    for k in range(n):
        a = turn + 2 * math.pi * k / n
        objects.append({"class": "Coke", "id": f"can_{k}", "at": [ax + ring * math.cos(a), ay + ring * math.sin(a)],
                        "on": "table"})
    return {"srp_scene": 1, "kind": "tabletop", "name": "crowded", "objects": objects}


def _graph_with(world: World, moved: dict[str, tuple]) -> object:
    states = [ObjectState(s.id, s.cls, moved.get(s.id, s.pose), s.size) for s in world.object_states()]
    return compute_scene_graph(states, "tabletop")


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(crowded(), st.integers(0, 2**16))
def test_clearing_plan_on_crowded_anchors_is_valid(doc: dict, seed: int) -> None:
    scene = scene_from_dict(doc)
    with World.from_scene(scene, seed=seed, settle=False) as world:
        graph = world.scene_graph()
        cans = [o for o in world.dynamic_ids() if o.startswith("can_")]
        if any(graph.supporter.get(o) != "table" for o in ["anchor", "held", *cans]):
            return                                  # a can off the table's edge: not this case
        yaws = yaw_options(world.pose_of("held")[5])
        now = set(graph.relations)
        region, cands = candidates(world, "held", "near", "anchor", [], now)
        assert region == "table" and set(cands) <= set(cans)
        rng = world.rng.bit_generator.state            # the what-ifs all draw the same candidates
        free_now = sample_place_poses(world, "held", "near", "anchor", yaws, tight(), HAND)
        world.rng.bit_generator.state = rng
        free_all = sample_place_poses(world, "held", "near", "anchor", yaws, tight(), HAND, ignore=cands)
        world.rng.bit_generator.state = rng
        found = plan_clearing(world, "held", "near", "anchor", [], now, hand=HAND)
        if free_now or not free_all:
            assert found is None                    # nothing to clear, or clearing does not help
            return
        assert found is not None, "moving the ring away frees a place, yet no clearing was planned"
        root, ys = found
        assert root == "table" and ys and set(ys) <= set(cands)
        # a spot is free once ys are away, and the place there makes near(held, anchor) hold
        poses = sample_place_poses(world, "held", "near", "anchor", yaws, tight(), HAND, ignore=ys)
        assert poses
        g = _graph_with(world, {"held": poses[0], **{y: FAR for y in ys}})
        assert g.holds("near", "held", "anchor") and g.supporter["held"] == "table"
        # each obstructor has a place aside, on the table and out of the anchor's near ring
        for y in ys:
            aside = sample_place_poses(world, y, "on", "table", yaw_options(world.pose_of(y)[5]),
                                       keep_away=["anchor"])
            if aside:
                g = _graph_with(world, {y: aside[0]})
                assert g.supporter[y] == "table" and not g.holds("near", y, "anchor")
                assert footprint(aside[0], world.sizes[y]).distance(
                    footprint(world.pose_of("anchor"), world.sizes["anchor"])) >= PlaceConfig().keep_gap - 1e-9
        # the inserted moves then the place reach the goal symbolically, the cans still on the table
        kinds = {o: catalog_kind(world.classes[o]) for o in world.bodies}
        state = SymbolicState.from_relations(graph.relations, kinds, None)
        steps = [("pick", ("held", "table")), ("place_on", ("held", "table"))]
        for y in ys:
            steps += [("pick", (y, "table")), ("place_on", (y, "table"))]
        steps += [("pick", ("held", "table")), ("place_near", ("held", "anchor"))]
        for name, args in steps:
            state.apply(name, args)
        assert state.support["held"] == ("on", "table") and frozenset(("held", "anchor")) in state.near
        assert all(state.support[y] == ("on", "table") for y in ys)


@given(st.lists(st.sampled_from(["near", "on"]), min_size=0, max_size=3), st.booleans())
def test_cost_prefers_objects_whose_goals_a_move_keeps(kinds: list[str], met: bool) -> None:
    """A neighbour in no goal costs nothing; one whose near goal holds costs one per goal; an
    on-goal on the same region is kept by a move aside there; an unmet goal lowers the cost."""
    goal = [(k, "y", f"z{i}") if k == "near" else ("on", "y", "region") for i, k in enumerate(kinds)]
    now = set(goal) if met else set()
    c = _cost("y", goal, now, "region")
    near = sum(k == "near" for k in kinds)
    if met:
        assert c == near
    else:
        assert c == (-0.5 if goal else 0.0)
    assert _cost("free", goal, now, "region") == 0.0


@settings(max_examples=6, deadline=None)
@given(st.floats(0.085, 0.14), st.floats(-math.pi, math.pi))
def test_a_can_fits_a_bowl_by_its_round_footprint(bowl: float, yaw: float) -> None:
    """gen_17: a 6.6 cm can's box does not fit a 9.5 cm bowl's floor (radius 4.2 cm), its
    round footprint does; every pose keeps the can's circle inside the floor."""
    doc = {"srp_scene": 1, "kind": "tabletop", "name": "bowl", "objects": [
        {"class": "Table", "id": "table", "pose": [0, 0, 0, 0, 0, yaw], "size": [1.2, 0.8, 0.74]},
        {"class": "Bowl", "id": "bowl", "at": [0.1, 0.0], "on": "table", "size": [bowl, bowl, 0.055]},
        {"class": "Coke", "id": "coke", "at": [-0.3, 0.1], "on": "table"}]}
    with World.from_scene(scene_from_dict(doc), seed=0, settle=False) as world:
        area = world.catalog.support_area("Bowl", world.sizes["bowl"], "in")
        radius = world.sizes["coke"][0] / 2
        poses = sample_place_poses(world, "coke", "in", "bowl", yaw_options(0.0), tight())
        fits = area.radius - PlaceConfig().in_margin / 2 > radius / math.cos(math.pi / 16)
        assert bool(poses) == fits
        cx, cy = world.pose_of("bowl")[:2]
        for pose in poses:
            assert math.hypot(pose[0] - cx, pose[1] - cy) + radius <= area.radius + 1e-6


def test_circle_outline_encloses_the_circle() -> None:
    out = circle_outline(0.05)
    mid = (out + np.roll(out, -1, axis=0)) / 2        # edge midpoints touch the circle
    assert np.allclose(np.hypot(mid[:, 0], mid[:, 1]), 0.05)


@pytest.mark.parametrize("n", [0])
def test_nothing_to_clear_on_an_empty_table(n: int) -> None:
    doc = {"srp_scene": 1, "kind": "tabletop", "name": "empty", "objects": [
        {"class": "Table", "id": "table", "pose": [0, 0, 0, 0, 0, 0], "size": [1.2, 0.8, 0.74]},
        {"class": "Cup", "id": "anchor", "at": [0.0, 0.0], "on": "table"},
        {"class": "Coke", "id": "held", "at": [-0.4, 0.2], "on": "table"}]}
    with World.from_scene(scene_from_dict(doc), seed=n, settle=False) as world:
        assert plan_clearing(world, "held", "near", "anchor", [], set(world.scene_graph().relations),
                             hand=HAND) is None


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.005, 0.15), st.floats(0.005, 0.15), st.floats(-math.pi, math.pi),
       st.sampled_from(["Mug", "Milk", "Cup"]))
def test_hemming_names_the_taller_close_neighbours(gap_tall: float, gap_flat: float, yaw: float, tall: str) -> None:
    """gen_9: a knife lying between a tall neighbour and a flat spoon. The tall one hems the
    pick in exactly when it stands within hem_gap; the flat one never does."""
    import pybullet as p

    from srp_kb.tasks.clearing import ClearConfig, hemming

    doc = {"srp_scene": 1, "kind": "tabletop", "name": "hem", "objects": [
        {"class": "Table", "id": "table", "pose": [0, 0, 0, 0, 0, yaw], "size": [1.2, 0.8, 0.74]},
        {"class": "Knife", "id": "knife", "at": [0.0, 0.0], "on": "table"},
        {"class": tall, "id": "tall", "at": [0.35, 0.25], "on": "table"},
        {"class": "Spoon", "id": "spoon", "at": [-0.35, -0.25], "on": "table"}]}
    scene = scene_from_dict(doc)
    with World.from_scene(scene, seed=0, settle=False) as world:
        # put the neighbours across the knife's long side at the drawn footprint gaps
        kx, ky, kz, *_ = world.pose_of("knife")
        nx, ny = -math.sin(yaw), math.cos(yaw)             # the table's y axis: across the knife
        half_k = world.sizes["knife"][1] / 2
        for oid, gap, side in (("tall", gap_tall, 1.0), ("spoon", gap_flat, -1.0)):
            half = world.sizes[oid][1] / 2
            d = side * (half_k + gap + half)
            p.resetBasePositionAndOrientation(world.bodies[oid], (kx + nx * d, ky + ny * d,
                                              world.pose_of(oid)[2]), p.getQuaternionFromEuler((0, 0, yaw)),
                                              physicsClientId=world.client.id)
        graph = world.scene_graph()
        if graph.supporter.get("tall") != "table" or graph.supporter.get("spoon") != "table":
            return
        fp = footprint(world.pose_of("knife"), world.sizes["knife"])
        real = footprint(world.pose_of("tall"), world.sizes["tall"]).distance(fp)
        got = hemming(world, "knife", [], set(graph.relations))
        assert "spoon" not in got
        assert ("tall" in got) == (real <= ClearConfig().hem_gap)
