"""Place-pose sampling: the relation holds at every sample and the palm clears taller objects."""

from __future__ import annotations

import math

import numpy as np
import shapely

from srp_kb.paths import scenes_dir
from srp_kb.scene.geometry import footprint
from srp_kb.scene.loader import load_scene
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
        cfg = PlaceConfig(raw_draws=3000)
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
            assert 0.03 - 1e-6 <= plate.distance(bowl) <= 0.08 + 1e-6
            assert not any(shapely.intersects(palm, t) for t in tall)
            assert not any(plate.intersects(t) for t in tall)


def test_a_hand_over_the_neighbour_rules_the_pose_out() -> None:
    """The same draws with the hand held far off the plate's middle, towards where the cup
    stands, give poses whose palms all still clear the cup."""
    with World.from_scene(load_scene(CROWDED), seed=1) as world:
        yaws = yaw_options(world.pose_of("plate")[5])
        cfg = PlaceConfig(raw_draws=3000)
        hand = Hand(0.09, 0.0, math.pi / 2)
        poses = sample_place_poses(world, "plate", "near", "bowl", yaws, cfg, hand)
        cup = footprint(world.pose_of("cup"), world.sizes["cup"])
        if poses:
            arr = np.array(poses)
            palms = _palm_footprints(arr[:, 0], arr[:, 1], arr[:, 5], hand, cfg)
            assert not any(shapely.intersects(p, cup) for p in palms)
        centred = sample_place_poses(world, "plate", "near", "bowl", yaws, cfg, Hand(0.0, 0.0, math.pi / 2))
        assert len(centred) >= len(poses)
