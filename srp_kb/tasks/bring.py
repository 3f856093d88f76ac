""""Bring me the coke": building-scale SRP (the opening of seed chapter 5).

Search for the object with SLiM (``srp_kb.tasks.search.find_in``), drive up to it, pick it,
carry it and place it on the target landmark, or hand it over at the spot the robot
started from (where the person asking is) when no target is given. Every step is the real
simulator: A* navigation, the camera and detector, IK grasps with contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.model import Scene

STANDOFF = (0.55, 0.7, 0.85, 1.0)  # m from the object's centre, tried in order


@dataclass
class BringResult:
    target: str
    success: bool
    object_id: str | None
    delivered_to: str
    reason: str = ""
    views: int = 0
    time_s: float = 0.0
    path_m: float = 0.0
    steps: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "object": self.target, "success": self.success, "object_id": self.object_id,
            "delivered_to": self.delivered_to, "reason": self.reason, "views": self.views,
            "time_s": round(self.time_s, 2), "path_m": round(self.path_m, 2), "steps": self.steps,
        }


def _approach(world: Any, grid: Any, xy: np.ndarray) -> Any:
    """Drive to a free pose facing ``xy`` at a grasping distance; the last result."""
    from srp_kb.sim.navigation import navigate_to

    res = None
    for r in STANDOFF:
        for k in range(12):
            a = 2 * math.pi * k / 12
            x, y = xy[0] + r * math.cos(a), xy[1] + r * math.sin(a)
            if not grid.free(x, y):
                continue
            res = navigate_to(world, (x, y, math.atan2(xy[1] - y, xy[0] - x)), grid)
            if res.ok:
                return res
    return res


def open_world(scene: Scene, seed: int, catalog: Catalog | None = None) -> Any:
    """A search environment (the pybullet Fetch in the world with its hidden placements
    sampled by ``seed``) that stays open across requests; close it with ``.close()``."""
    from srp_kb.scene.loader import resolve_placements
    from srp_kb.sim.world import World
    from srp_kb.tasks.search_env import SimSearchEnv

    world_scene = resolve_placements(scene, np.random.default_rng(seed)) if scene.placements else scene
    return SimSearchEnv(World.from_scene(world_scene, seed=seed), catalog or get_catalog(), seed)


def bring(
    kb: Any, scene: Scene, target: str, to: str | None = None, seed: int = 0,
    *, catalog: Catalog | None = None, strategy: str = "ihs", prior: str = "unknown", env: Any = None,
    room: str | None = None,
) -> dict[str, Any]:
    """Find ``target`` (a class), pick it and deliver it ``on`` landmark class ``to`` (or back
    to the start pose when ``to`` is None). Returns :meth:`BringResult.to_json`.

    ``env`` is an open world from :func:`open_world` (the shell keeps one); without it a new
    world is made for this request and closed afterwards. ``room`` (a room class: "from the kitchen")
    weights the search's room prior towards that room (:func:`srp_kb.tasks.search_setup.hint_room`)."""
    from srp_kb.errors import UnknownNameError
    from srp_kb.sim.manipulation import pick, place
    from srp_kb.tasks.search import find_in, ground_target
    from srp_kb.tasks.search_setup import hint_room, prepare

    catalog = catalog or get_catalog()
    target_cls = ground_target(catalog, target)
    own = env is None
    env = env if env is not None else open_world(scene, seed, catalog)
    world_scene = env.world.scene
    dest_id = None
    if to is not None:
        dests = [o.id for o in world_scene.objects if o.cls == to]
        if not dests:
            if own:
                env.close()
            raise UnknownNameError("place", to, sorted({o.cls for o in world_scene.objects}))
        dest_id = dests[0]
    setup = prepare(world_scene, catalog, target_cls, strategy, kb, None, None)
    if room is not None:
        try:
            hint_room(setup, room)
        except UnknownNameError:
            if own:
                env.close()
            raise
    torch.manual_seed(seed)
    world = env.world
    env.path_m = 0.0
    t_start = float(world.clock.t)
    start = env.robot_pose()
    out = BringResult(target_cls, False, None, dest_id or "you")
    try:
        found = find_in(setup, env, strategy, prior, seed)
        out.views, out.object_id = found.views, found.object_id
        out.steps.append(f"find: {'found ' + str(found.object_id) if found.found else 'not found'}")
        if not found.found or found.object_id is None:
            out.reason = f"I could not find the {target_cls}"
            return _finish(out, world, env, t_start)
        obj = found.object_id
        # drive up to where the robot's own confirmed sighting puts it (not the world's pose)
        assert found.position is not None
        nav = _approach(world, env.grid, np.asarray(found.position))
        if nav is None or not nav.ok:
            out.reason = f"I cannot get close to the {obj}"
            return _finish(out, world, env, t_start)
        env.path_m += float(getattr(nav, "path_m", 0.0))
        res = pick(world, obj)
        out.steps.append(f"pick {obj}: {'ok' if res.ok else res.reason}")
        if not res.ok:
            out.reason = f"the grasp failed: {res.reason}"
            return _finish(out, world, env, t_start)
        if dest_id is None:
            from srp_kb.sim.navigation import navigate_to

            nav = navigate_to(world, start, env.grid)
            env.path_m += float(getattr(nav, "path_m", 0.0))
            out.steps.append(f"carry to the start: {'ok' if nav.ok else nav.reason}")
            out.success = bool(nav.ok) and world.held == obj
            out.reason = "" if out.success else (nav.reason or "dropped on the way")
            return _finish(out, world, env, t_start)
        nav = _approach(world, env.grid, np.asarray(world.pose_of(dest_id)[:2]))
        if nav is None or not nav.ok:
            out.reason = f"I cannot reach the {dest_id}"
            return _finish(out, world, env, t_start)
        env.path_m += float(getattr(nav, "path_m", 0.0))
        res = place(world, obj, "on", dest_id)
        out.steps.append(f"place {obj} on {dest_id}: {'ok' if res.ok else res.reason}")
        out.success = bool(res.ok) and world.scene_graph().holds("on", obj, dest_id)
        out.reason = "" if out.success else (res.reason or "not on the target after placing")
        return _finish(out, world, env, t_start)
    finally:
        if own:
            env.close()


def _finish(out: BringResult, world: Any, env: Any, t_start: float) -> dict[str, Any]:
    out.time_s = float(world.clock.t) - t_start
    out.path_m = float(env.path_m)
    return out.to_json()
