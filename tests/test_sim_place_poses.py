"""Place-pose sampling: the relation holds at every sample and the palm clears taller objects."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.paths import scenes_dir
from srp_kb.scene.generate import generate_task
from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.scene.loader import load_scene, scene_from_dict
from srp_kb.sim.place_poses import (
    Hand,
    PlaceConfig,
    _palm_footprints,
    sample_place_poses,
    yaw_options,
)
from srp_kb.sim.world import World

CROWDED = scenes_dir() / "tabletop" / "start_breakfast_b.yaml"   # cup mid-tray, bowl beside it


def test_palm_aware_near_places_clear_the_taller_neighbours() -> None:
    """A plate held at its middle fits near the bowl on the crowded tray once the palm's own
    footprint (not a band around the whole plate) is kept off the cup and the bowl."""
    with World.from_scene(load_scene(CROWDED), seed=1) as world:
        yaws = yaw_options(world.pose_of("plate")[5])
        cfg = PlaceConfig(near_draws=3000, samples=10_000)
        blind = sample_place_poses(world, "plate", "near", "bowl", yaws, cfg)
        hand = Hand(0.0, 0.0, math.pi / 2)              # closing across the plate's narrow side
        poses = sample_place_poses(world, "plate", "near", "bowl", yaws, cfg, hand)
        assert len(poses) > len(blind)
        tall = [footprint(world.pose_of(o), world.sizes[o]) for o in ("cup", "bowl")]
        bowl = tall[1]
        arr = np.array(poses)
        palms = _palm_footprints(arr[:, 0], arr[:, 1], arr[:, 5], hand, cfg)
        for pose, palm in zip(poses, palms, strict=True):
            plate = footprint(pose, world.sizes["plate"])
            assert cfg.near_gap[0] - 1e-6 <= plate.distance(bowl) <= cfg.near_gap[1] + 1e-6
            assert not any(shapely.intersects(palm, t) for t in tall)
            assert not any(plate.intersects(t) for t in tall)


def test_a_hand_over_the_neighbour_rules_the_pose_out() -> None:
    """With the hand held far off the plate's middle, towards where the cup stands, the
    poses' palms all still clear the cup."""
    with World.from_scene(load_scene(CROWDED), seed=1) as world:
        yaws = yaw_options(world.pose_of("plate")[5])
        cfg = PlaceConfig(near_draws=3000, samples=10_000)
        hand = Hand(0.09, 0.0, math.pi / 2)
        poses = sample_place_poses(world, "plate", "near", "bowl", yaws, cfg, hand)
        cup = footprint(world.pose_of("cup"), world.sizes["cup"])
        if poses:
            arr = np.array(poses)
            palms = _palm_footprints(arr[:, 0], arr[:, 1], arr[:, 5], hand, cfg)
            assert not any(shapely.intersects(p, cup) for p in palms)


@st.composite
def _near_cases(draw: st.DrawFn) -> tuple[int, int, int]:
    return draw(st.integers(0, 2**31 - 1)), draw(st.integers(0, 50)), draw(st.integers(0, 50))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_near_cases())
def test_near_places_on_generated_tables_make_near_hold(case: tuple[int, int, int]) -> None:
    """On generated tables (not the shipped files): every near pose the sampler gives puts
    the object on the anchor's supporter, near the anchor by the scene-graph rule, and on
    no other object; with a preferred partner the poses near it come first."""
    seed, i, j = case
    _, start = generate_task(np.random.default_rng(seed))
    scene = scene_from_dict(start)
    with World.from_scene(scene, seed=seed, settle=False) as world:
        graph = world.scene_graph()
        movable = [o.id for o in scene.objects if o.id not in world.static_ids and o.id in graph.clear]
        if len(movable) < 2:
            return
        obj = movable[i % len(movable)]
        anchor = [o for o in movable if o != obj][j % (len(movable) - 1)]
        others = [o for o in movable if o not in (obj, anchor)
                  and graph.supporter.get(o) == graph.supporter.get(anchor)]
        prefer = others[:1]
        poses = sample_place_poses(world, obj, "near", anchor, yaw_options(world.pose_of(obj)[5]),
                                   hand=Hand(0.0, 0.0, math.pi / 2), prefer_near=prefer)
        states = world.object_states()
        first_near = None
        for pose in poses:
            moved = [ObjectState(s.id, s.cls, tuple(pose) if s.id == obj else s.pose, s.size) for s in states]
            g = compute_scene_graph(moved, scene.kind)
            assert g.supporter[obj] == graph.supporter[anchor]
            assert g.holds("near", obj, anchor)
            fp = footprint(pose, world.sizes[obj])
            assert not any(fp.intersects(footprint(s.pose, s.size)) for s in states
                           if s.id not in (obj, graph.supporter[anchor]) and s.id != graph.supporter.get(graph.supporter[anchor]))
            near_partner = bool(prefer) and g.holds("near", obj, prefer[0])
            if first_near is None:
                first_near = near_partner
            elif near_partner:
                assert first_near, "a pose near the preferred partner came after one that is not"
