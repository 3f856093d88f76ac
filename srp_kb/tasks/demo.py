"""The headline run of ``srp demo``: teach a tray goal, do it from another start, and find
the coke in the familiar building, writing the pictures to runs/.

Stages report through ``log(stage, line)``; nothing here prints.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srp_kb.kb import KnowledgeBase
from srp_kb.paths import scenes_dir

GOAL = "tabletop/goal_breakfast.yaml"
START = "tabletop/start_breakfast_a.yaml"
WORLD = "building/lounge.yaml"
TASK = "breakfast"
PAST_VISITS = 20

Log = Callable[[str, str], None]


@dataclass
class DemoResult:
    teach: dict[str, Any] = field(default_factory=dict)
    do: dict[str, Any] = field(default_factory=dict)
    memories: dict[str, Any] = field(default_factory=dict)
    find: dict[str, Any] = field(default_factory=dict)
    pictures: list[Path] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)
    #: CPU seconds of this process per stage (what the stage costs on a machine not shared)
    cpu_seconds: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return bool(self.do.get("success")) and bool(self.find.get("found"))

    def to_json(self) -> dict[str, Any]:
        return {"teach": self.teach, "do": self.do, "memories": self.memories, "find": self.find,
                "pictures": [str(p) for p in self.pictures], "seconds": self.seconds,
                "cpu_seconds": self.cpu_seconds, "success": self.success}

    def stamp(self, stage: str, wall0: float, cpu0: float) -> None:
        self.seconds[stage] = round(time.perf_counter() - wall0, 1)
        self.cpu_seconds[stage] = round(time.process_time() - cpu0, 1)


def _camera_picture(goal: Path, out: Path, seed: int) -> Path:
    from srp_kb.sim.drawing import show_scene

    return show_scene(goal, out, seed=seed).out


def _graph_picture(kb: KnowledgeBase, out: Path) -> Path:
    from srp_kb.scene.graph import ObjectState, compute_scene_graph
    from srp_kb.tasks.pictures import draw_scene_graph

    record = kb.task(TASK)
    states = [ObjectState(o.id, o.cls, tuple(o.pose), tuple(o.size)) for o in record.objects]
    graph = compute_scene_graph(states, "tabletop")
    return draw_scene_graph(graph, {o.id: o.cls for o in record.objects}, out,
                            f"task '{TASK}': the goal scene graph as perceived ({record.perception})")


def remember_visits(kb: KnowledgeBase, world_path: Path, seed: int) -> dict[str, Any]:
    """Fill the KB with the relation observations of past visits when it holds none of this
    building (simulated memories from the world's hidden placements, seed 5.6.3.1)."""
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import load_scene
    from srp_kb.tasks.memories import generate_visits

    scene = load_scene(world_path)
    catalog = get_catalog()
    movers = sorted(scene.placements)
    landmarks = [o.id for o in scene.objects if catalog.get(o.cls).is_landmark or catalog.is_container(o.cls)]
    if any(sum(kb.relation_counts(m, lm).values()) for m in movers[:1] for lm in landmarks):
        return {"visits": 0, "observations": 0, "note": "the KB already remembers this building"}
    obs = generate_visits(scene, movers, [m for m in landmarks if m not in movers], PAST_VISITS, seed)
    with kb.transaction() as txn:
        kb.add_observations(obs, txn=txn)
    return {"visits": PAST_VISITS, "observations": len(obs), "note": "simulated past visits (bench memories)"}


def _search_picture(world_path: Path, found: Any, seed: int, out: Path) -> Path:
    """The target's belief particles when the search ended, over the floor map, with the path
    the robot took (seed figures 5.3 and 5.7)."""
    from srp_kb.scene.graph import states_of
    from srp_kb.scene.loader import load_scene, resolve_placements
    from srp_kb.tasks.pictures import draw_search

    world_scene = resolve_placements(load_scene(world_path), np.random.default_rng(seed))
    parts, w = found.belief
    robot = world_scene.robot or (0.0, 0.0, 0.0)
    path = [tuple(robot[:2])] + [(x, y) for x, y, _ in found.trace]
    found_xy = next((tuple(o.pose[:2]) for o in world_scene.objects if o.id == found.object_id), None)
    verdict = f"found {found.object_id}" if found.found else "not found"
    title = (f"find the {found.target.lower()} ({found.strategy.upper()}, {found.prior} prior): {verdict}, "
             f"{found.views} views, {found.search_time_s:.0f} s, {found.path_m:.1f} m")
    return draw_search(world_scene, states_of(world_scene), robot, parts, w, path, found.target, found_xy,
                       out, title)


def run_demo(kb: KnowledgeBase, out_dir: Path, seed: int = 0, oracle: bool = False,
             log: Log = lambda stage, line: None) -> DemoResult:
    """Teach perceives the goal with the head camera and DIGEST, and the closed-loop ``do``
    perceives the start with DIGEST and tracks its belief after every action
    (srp_kb.tasks.tracking); ``oracle``: both from ground truth. The task is saved under
    :data:`TASK`, replacing one of that name (the CLI asks for --replace first)."""
    from srp_kb.tasks.search import find
    from srp_kb.tasks.srp import do, teach

    res = DemoResult()
    goal, start, world = scenes_dir() / GOAL, scenes_dir() / START, scenes_dir() / WORLD
    t, c = time.perf_counter(), time.process_time()
    how = "ground truth" if oracle else "DIGEST"
    log("teach", f"the head camera looks at {GOAL}; poses by {how}")
    res.pictures.append(_camera_picture(goal, out_dir / "demo_camera.png", seed))
    res.teach = teach(kb, goal, TASK, oracle=oracle, seed=seed, log=lambda line: log("teach", line))
    res.pictures.append(_graph_picture(kb, out_dir / "demo_scene_graph.png"))
    res.stamp("teach", t, c)
    t, c = time.perf_counter(), time.process_time()
    log("do", f"from {START}; poses by {how}, tracked after every action")
    res.do = do(kb, TASK, start, oracle=oracle, seed=seed, log=lambda line: log("do", line))
    res.stamp("do", t, c)
    t, c = time.perf_counter(), time.process_time()
    res.memories = remember_visits(kb, world, seed)
    log("find", f"memories: {res.memories['note']} ({res.memories['observations']} observations)")
    found = find(kb, _load(world), "Coke", strategy="ihs", prior="unknown", seed=seed)
    res.find = found.to_json()
    res.pictures.append(_search_picture(world, found, seed, out_dir / "demo_search.png"))
    res.stamp("find", t, c)
    return res


def _load(path: Path) -> Any:
    from srp_kb.scene.loader import load_scene

    return load_scene(path)
