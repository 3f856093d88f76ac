"""``srp bench sim``: wall time of a camera frame, a detection pass, A* + driving, and one
pick-and-place (issue 3, section 7).

The scenes are built here from dictionaries (a tray-setting tabletop and a four-room flat
of 10 x 11 m like Table 5.1's), so the benchmark needs no shipped file.
"""

from __future__ import annotations

import importlib
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

from srp_kb.bench.base import BenchOptions, BenchResult, Progress

TABLETOP: dict[str, Any] = {
    "srp_scene": 1, "name": "bench_tabletop", "kind": "tabletop",
    "objects": [
        {"id": "table", "class": "Table", "pose": [0.95, 0.0, 0.0, 0.0, 0.0, 0.0]},
        {"id": "tray", "class": "Tray", "on": "table", "at": [-0.1, 0.2]},
        {"id": "cup", "class": "Cup", "on": "table", "at": [-0.15, -0.2]},
        {"id": "coke", "class": "Coke", "on": "table", "at": [0.15, -0.35]},
        {"id": "bowl", "class": "Bowl", "on": "table", "at": [0.2, 0.0]},
    ],
}

FLAT: dict[str, Any] = {
    "srp_scene": 1, "name": "bench_flat", "kind": "building",
    "objects": [
        {"id": "table", "class": "Table", "pose": [2.5, 8.0, 0.0, 0.0, 0.0, 0.0]},
        {"id": "sofa", "class": "Sofa", "pose": [7.5, 9.8, 0.0, 0.0, 0.0, 0.0]},
        {"id": "counter", "class": "Counter", "pose": [1.0, 2.0, 0.0, 0.0, 0.0, 1.5708]},
        {"id": "desk", "class": "Desk", "pose": [8.0, 2.0, 0.0, 0.0, 0.0, 0.0]},
        {"id": "cup", "class": "Cup", "on": "table"},
    ],
    "rooms": [
        {"id": "kitchen", "class": "Kitchen", "polygon": [[0, 0], [5, 0], [5, 5], [0, 5]]},
        {"id": "office", "class": "Office", "polygon": [[5, 0], [10, 0], [10, 5], [5, 5]]},
        {"id": "bedroom", "class": "Bedroom", "polygon": [[0, 5], [5, 5], [5, 11], [0, 11]]},
        {"id": "lounge", "class": "LivingRoom", "polygon": [[5, 5], [10, 5], [10, 11], [5, 11]]},
    ],
    "walls": [
        {"from": [0, 0], "to": [10, 0]}, {"from": [10, 0], "to": [10, 11]},
        {"from": [10, 11], "to": [0, 11]}, {"from": [0, 11], "to": [0, 0]},
        {"from": [5, 0], "to": [5, 2]}, {"from": [5, 3], "to": [5, 7]}, {"from": [5, 8], "to": [5, 11]},
        {"from": [0, 5], "to": [2, 5]}, {"from": [3, 5], "to": [7, 5]}, {"from": [8, 5], "to": [10, 5]},
    ],
    "robot": {"pose": [2.5, 2.5, 0.0]},
}


def _timed(fn: Callable[[], Any], n: int) -> tuple[float, Any, float]:
    """Median wall time (ms) of ``n`` calls, the last result, and the median CPU time (ms)
    of this process (less sensitive to other processes sharing the cores)."""
    times, cpu, out = [], [], None
    for _ in range(n):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        times.append(1000.0 * (time.perf_counter() - t))
        cpu.append(1000.0 * (time.process_time() - c))
    return statistics.median(times), out, statistics.median(cpu)


def _scene(doc: dict[str, Any]) -> Any:
    from srp_kb.scene.loader import scene_from_dict

    return scene_from_dict(doc, f"<{doc['name']}>")


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.detector import Detector
    from srp_kb.sim.navigation import look_at, navigate_to
    from srp_kb.sim.occupancy import OccupancyGrid
    from srp_kb.sim.world import World

    reps = 5 if options.quick else 20
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    stages = 6
    progress("tabletop world", 0, stages)
    with World.from_scene(_scene(TABLETOP), seed=options.seed) as world:
        look_at(world, (0.95, 0.0, 0.75))
        detector = Detector(seed=options.seed)
        for k, (w, h) in enumerate(((640, 480), (160, 120))):
            progress(f"camera {w}x{h}", 1 + 2 * k, stages)
            cam = Camera(world, w, h)
            ms, frame, cpu = _timed(cam.capture, reps)
            rows.append({"step": "camera frame", "resolution": f"{w}x{h}", "ms": ms, "cpu_ms": cpu, "runs": reps})
            progress(f"detection {w}x{h}", 2 + 2 * k, stages)
            ms, dets, cpu = _timed(lambda frame=frame: detector.detect(frame, world), reps)
            rows.append({"step": "detection pass", "resolution": f"{w}x{h}", "ms": ms, "cpu_ms": cpu, "runs": reps,
                         "detections": len(dets)})
        progress("pick and place", 5, stages)
        rows.append(_pick_and_place(world, notes))
    progress("navigation", 6, stages)
    with World.from_scene(_scene(FLAT), seed=options.seed) as world:
        ms_grid, grid, cpu = _timed(lambda: OccupancyGrid.from_world(world), 1 if options.quick else 3)
        rows.append({"step": "occupancy grid", "resolution": f"{grid.shape[1]}x{grid.shape[0]}",
                     "ms": ms_grid, "cpu_ms": cpu, "runs": 1 if options.quick else 3})
        ms, res, cpu = _timed(lambda: navigate_to(world, (8.0, 8.2, 0.0), grid), 1)
        if not res.ok:
            notes.append(f"navigate_to failed: {res.reason}")
        rows.append({"step": "navigate_to", "resolution": "", "ms": ms, "cpu_ms": cpu, "runs": 1, "ok": res.ok,
                     "path_m": round(res.path_m, 2), "sim_s": round(res.duration, 2)})
    progress("done", stages, stages)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes += [
        f"ms is wall time, cpu_ms this process's CPU time; load average {load:.1f} while it ran "
        f"on {os.cpu_count()} cores (the cores were shared)",
        "camera frame: RGB + depth + segmentation from the head camera, ER_TINY_RENDERER, DIRECT; "
        "detection pass: mask boxes, visible fractions and the noise model (srp_kb.sim.detector)",
        "occupancy grid: walls + furniture of a 10 x 11 m four-room flat at 0.05 m, inflated by 0.30 m; "
        "navigate_to: A*, smoothing and the turn-then-drive base from (2.5, 2.5) to (8, 8.2); "
        "sim_s is simulated robot time at 1 m/s and 1.7 rad/s",
        "pick + place: srp_kb.sim.manipulation picks the cup from the table and places it on the tray; "
        "ok means on(cup, tray) holds in the ground-truth scene graph afterwards",
    ]
    return BenchResult("sim: camera, detector, navigation and pick-and-place timings", rows, [], notes)


def _pick_and_place(world: Any, notes: list[str]) -> dict[str, Any]:
    """One pick of the cup and a place on the tray, timed (wall and simulated)."""
    try:
        manipulation = importlib.import_module("srp_kb.sim.manipulation")
    except ImportError:
        notes.append("pick-and-place not timed: srp_kb.sim.manipulation is not in this tree yet")
        return {"step": "pick + place", "resolution": "", "ms": float("nan"), "runs": 0}
    t0, c0, s0 = time.perf_counter(), time.process_time(), world.clock.t
    picked = manipulation.pick(world, "cup")
    placed = manipulation.place(world, "cup", "on", "tray") if picked.ok else picked
    ok = bool(picked.ok and placed.ok)
    if not ok:
        notes.append(f"pick-and-place failed: {placed.reason}")
    else:
        ok = ("on", "cup", "tray") in world.scene_graph().relations
    return {"step": "pick + place", "resolution": "", "ms": 1000.0 * (time.perf_counter() - t0),
            "cpu_ms": 1000.0 * (time.process_time() - c0), "runs": 1, "ok": ok, "sim_s": round(world.clock.t - s0, 2)}
