"""The search loop (seed 5.5) on the navigator's free space: snapping, failed goals, stopping."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from models.search_goals import FailedGoals, reachable_now, snap_goal
from models.search_views import visible_pairs
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.loader import scene_from_dict


def _world(table_xy: tuple[float, float], door: float, closed: bool = False, box: bool = False) -> dict:
    """Two 4 x 4 m rooms side by side, a door in the dividing wall at y = door (or none), a table."""
    walls = [{"from": [0, 0], "to": [8, 0]}, {"from": [8, 0], "to": [8, 4]}, {"from": [8, 4], "to": [0, 4]},
             {"from": [0, 4], "to": [0, 0]}]
    if closed:
        walls.append({"from": [4, 0], "to": [4, 4]})
    else:
        walls += [{"from": [4, 0], "to": [4, door - 0.6]}, {"from": [4, door + 0.6], "to": [4, 4]}]
    objects = [{"id": "table", "class": "Table", "pose": [table_xy[0], table_xy[1], 0, 0, 0, 0]},
               {"id": "sofa", "class": "Sofa", "pose": [6.5, 3.4, 0, 0, 0, math.pi]}]
    placements: dict = {}
    if box:
        objects.append({"id": "box", "class": "Box", "on": "table"})
        objects.append({"id": "coke", "class": "Coke"})
        placements = {"coke": [{"p": 1.0, "in": "box"}]}
    else:
        objects.append({"id": "cup", "class": "Cup"})
        placements = {"cup": [{"p": 0.7, "on": "table"}, {"p": 0.3, "on": "sofa"}]}
    return {"srp_scene": 1, "name": "unseen", "kind": "building",
            "rooms": [{"id": "kitchen", "class": "Kitchen", "polygon": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                      {"id": "living_room", "class": "LivingRoom", "polygon": [[4, 0], [8, 0], [8, 4], [4, 4]]}],
            "walls": walls, "robot": {"pose": [6.0, 1.5, math.pi]}, "objects": objects, "placements": placements}


def _setup(doc: dict, target: str = "Cup", strategy: str = "ihs"):
    from srp_kb.tasks.search_setup import attach_free_space, free_space_grid, prepare

    cat = get_catalog()
    scene = scene_from_dict(doc)
    grid = free_space_grid(scene, cat)
    return scene, grid, attach_free_space(prepare(scene, cat, target, strategy), grid)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tx=st.floats(1.2, 2.8), ty=st.floats(1.2, 2.8), door=st.floats(1.0, 3.0),
       gx=st.floats(-0.5, 0.5), gy=st.floats(-0.4, 0.4))
def test_a_snapped_goal_is_reachable_by_the_navigator(tx: float, ty: float, door: float, gx: float, gy: float) -> None:
    _, grid, setup = _setup(_world((tx, ty), door))
    start = (6.0, 1.5)
    goal = (tx + gx, ty + gy)  # on the table: the base cannot stand there
    assert not grid.free(*goal)
    snapped = snap_goal(setup.map, start, goal, (tx, ty), 2.0)
    assert snapped is not None
    (sx, sy), yaw = snapped
    assert grid.free(sx, sy)
    path = grid.astar(grid.nearest_free(*start, 0.6) or start, (sx, sy))
    assert path is not None and len(path) >= 2  # the navigator's own A* on the same grid reaches it
    # the aim point is still in view (range, field of view, no wall between)
    seen = visible_pairs(setup.map, torch.tensor([[sx, sy]]), torch.tensor([yaw]), math.radians(60),
                         torch.tensor([[tx, ty]]), torch.tensor([2.0]), diagonal=True)
    assert bool(seen[0])


class _FlakyEnv:
    """A geometric env whose base fails on a seeded share of the goals (a navigation failure
    the map does not predict); records every goal proposed."""

    def __init__(self, inner, fail_p: float, seed: int) -> None:
        import numpy as np

        self.inner = inner
        self.fail_p = fail_p
        self.rng = np.random.default_rng(seed)
        self.proposed: list[tuple[tuple[float, float], bool]] = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def move_to(self, x: float, y: float, yaw: float, d_nav: float) -> bool:
        ok = bool(self.rng.random() >= self.fail_p) and self.inner.move_to(x, y, yaw, d_nav)
        self.proposed.append(((x, y), ok))
        return ok


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=(Phase.explicit, Phase.generate))
@given(seed=st.integers(0, 50), fail_p=st.floats(0.2, 0.6), door=st.floats(1.2, 2.8))
def test_a_failed_goal_is_never_proposed_again(seed: int, fail_p: float, door: float) -> None:
    from srp_kb.tasks.search import find_in
    from srp_kb.tasks.search_env import GeometricSearchEnv

    scene, grid, setup = _setup(_world((2.0, 2.0), door))
    env = _FlakyEnv(GeometricSearchEnv(scene, get_catalog(), setup.map, seed, grid=grid), fail_p, seed)
    res = find_in(setup, env, "ihs", "unknown", seed, budget_s=60.0, max_views=12)
    failed: list[tuple[float, float]] = []
    for (x, y), ok in env.proposed:
        assert all(math.hypot(x - fx, y - fy) > FailedGoals().radius for fx, fy in failed), (x, y, failed)
        if not ok:
            failed.append((x, y))
    assert res.stop in ("found", "budget", "no-view", "unreachable")
    # every goal proposed was reachable on the navigator's grid (failures here are injected)
    pts = torch.tensor([p for p, _ in env.proposed], dtype=torch.float32).reshape(-1, 2)
    assert bool(torch.from_numpy(reachable_now(setup.map, (6.0, 1.5), pts)).all())


def _best_detection_probability(setup, belief, start, p_det: float) -> float:
    """The largest P_TP x belief mass in E over reachable poses (every 4th cell x 16 yaws)."""
    parts, weights = (torch.as_tensor(b) for b in belief)
    cells = torch.from_numpy(setup.map.reachable_cells(start)).float()[::4]
    yaws = torch.arange(16) * (2 * math.pi / 16)
    cams = cells.repeat_interleave(16, 0)
    yy = yaws.repeat(cells.shape[0])
    rng = torch.full((parts.shape[0],), setup.objects[0].range_m)
    best = 0.0
    for k in range(0, cams.shape[0], 2000):
        seen = visible_pairs(setup.map, cams[k:k + 2000], yy[k:k + 2000], math.radians(60), parts, rng)
        best = max(best, float((seen.float() * weights).sum(1).max()))
    return best * p_det


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=(Phase.explicit, Phase.generate))
@given(seed=st.integers(0, 30), budget=st.floats(20.0, 60.0), closed=st.booleans())
@example(seed=26, budget=59.81, closed=True)  # stopped "no-view" at 39 s: a lattice pose saw 0.021 of the belief
def test_a_search_never_stops_early_while_a_reachable_view_could_see_the_target(seed: int, budget: float,
                                                                                 closed: bool) -> None:
    from srp_kb.tasks.search import EPSILON, find_in
    from srp_kb.tasks.search_env import GeometricSearchEnv

    doc = _world((2.0, 2.0), 2.0, closed=closed)  # closed: the kitchen (and the cup's table) out of reach
    scene, grid, setup = _setup(doc)
    env = GeometricSearchEnv(scene, get_catalog(), setup.map, seed, grid=grid)
    res = find_in(setup, env, "ihs", "unknown", seed, budget_s=budget)
    assert res.stop in ("found", "budget", "no-view", "unreachable")
    if res.stop == "found":
        return
    if res.stop == "budget":
        assert res.search_time_s >= budget - 0.01  # reported to the centisecond
        return
    assert res.search_time_s < budget
    p_det = 0.7
    best = _best_detection_probability(setup, res.belief, env.robot_pose()[:2], p_det)
    assert best <= 2 * EPSILON, (res.stop, best)


def test_find_json_says_why_it_stopped_and_the_report_names_rooms() -> None:
    from srp_kb.tasks.search import find

    scene = scene_from_dict(_world((2.0, 2.0), 2.0))
    res = find(None, scene, "cup", "ihs", "unknown", seed=3, env="geometric", budget_s=120)
    out = res.to_json()
    assert out["stop"] in ("found", "budget", "no-view", "unreachable")
    assert (out["stop"] == "found") == out["found"]
    rows = dict(res.report())
    if res.found:
        assert rows["where"] in ("in the kitchen", "in the living room")
        assert "kitchen" not in (res.object_id or "")


@pytest.mark.slow
def test_an_unseen_building_box_on_a_table_is_found_in_nine_of_ten_seeds() -> None:
    """Two rooms, a box on a table holding the coke, on the pybullet Fetch (seeds 0-9)."""
    from srp_kb.tasks.search import find

    scene = scene_from_dict(_world((2.0, 2.2), 2.0, box=True))
    found = sum(find(None, scene, "coke", "ihs", "unknown", seed=s, env="sim").found for s in range(10))
    assert found >= 9


def test_a_second_look_comes_from_another_viewpoint() -> None:
    """check_pose: reachable (free on the navigator's grid) and >= 60 degrees off the first bearing."""
    import math as _m

    import torch as _t

    from models.search_goals import LookAlikes, check_pose
    from models.slim_types import SlimObservation
    from srp_kb.paths import scenes_dir
    from srp_kb.scene import load_scene
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.tasks.search_setup import build_map, free_space_grid, free_space_of

    scene = load_scene(scenes_dir() / "building" / "lounge.yaml")
    catalog = get_catalog()
    smap = build_map(scene, catalog).with_free_space(free_space_of(free_space_grid(scene, catalog)))
    start = smap.nearest_free((2.0, 2.0))
    checked = 0
    for bearing in (0.0, 1.0, 2.5, -2.0):
        sighting = (start[0] + 1.5 * _m.cos(bearing + _m.pi), start[1] + 1.5 * _m.sin(bearing + _m.pi), bearing, 1.5)
        got = check_pose(smap, start, sighting, 2.5, _m.radians(60))
        if got is None:
            continue
        (x, y), _ = got
        assert bool(smap.free(_t.tensor([[x, y]], dtype=_t.float32))[0])
        b = _m.atan2(y - sighting[1], x - sighting[0])
        assert abs((b - bearing + _m.pi) % (2 * _m.pi) - _m.pi) >= _m.radians(60) - 1e-6
        checked += 1
    assert checked >= 2
    assert LookAlikes("Coke", ()).next_check() is None
    del SlimObservation


def test_a_named_room_takes_the_targets_room_prior_and_an_absent_one_is_refused() -> None:
    from srp_kb.errors import UnknownNameError
    from srp_kb.tasks.search_setup import ROOM_HINT_ELSEWHERE, hint_room

    _, _, setup = _setup(_world((2.0, 2.0), 2.0))
    before = setup.room_weights[0].clone()
    room = setup.map.rooms[0].cls
    hint_room(setup, room)
    for k, r in enumerate(setup.map.rooms):
        want = before[k] * (1.0 if r.cls == room else ROOM_HINT_ELSEWHERE)
        assert abs(float(setup.room_weights[0, k]) - float(want)) < 1e-6
    with pytest.raises(UnknownNameError) as err:
        hint_room(setup, "Garage")
    assert err.value.exit_code == 2


def test_bring_refuses_a_room_the_world_lacks_before_anything_moves() -> None:
    from srp_kb.errors import UnknownNameError
    from srp_kb.tasks.bring import bring

    scene = scene_from_dict(_world((2.0, 2.0), 2.0))
    with pytest.raises(UnknownNameError) as err:
        bring(None, scene, "Cup", room="Garage", seed=0)
    assert err.value.exit_code == 2 and "Garage" in " ".join(err.value.lines)
