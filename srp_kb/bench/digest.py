"""`srp bench digest`: 6-DoF pose accuracy in clutter, DIGEST against ICP and FPFH (seed 3.6.1.2).

The dataset is ``srp_kb.bench.clutter``: 16 seeded scenes (4 with ``--quick``) of 3 to 7
objects dropped onto a table by physics, seen once by the Fetch head camera and the
simulated detector.  Every method gets the same detections: DIGEST its candidates and
hypotheses (N_c = the objects that stayed on the table); ICP and FPFH + RANSAC + ICP each
true-positive detection's box, with its argmax label.  An object counts as correctly
localised when its estimate is within delta-t and delta-theta (figure 3.7), rotation about a
symmetry axis ignored (``models.pose_metrics``); objects never detected count as wrong for
every method.  Rows: accuracy per (method, dt_m, dtheta_deg); then timing rows.

``--generated N`` measures DIGEST on the teach path instead: teach on N generated tabletop
goal scenes, the taught goal graph against the settled world's (:mod:`srp_kb.bench.tray_digest`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from models import baselines
from models.digest import DigestConfig, estimate_scene, floor_object
from models.pose_metrics import accuracy, object_model, pose_errors
from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.bench.clutter import LOOK_AT, clutter_scene, on_table

DT = (0.005, 0.01, 0.02, 0.03, 0.05)
DTHETA = (10.0, 20.0, 45.0)
METHODS = ("digest", "icp", "fpfh")
PAPER_SECONDS = 30.0


def _observe(seed: int, sensor: str = "kinect") -> tuple[Any, list[Any], list[Any], Any, Any]:
    """Build, settle and photograph one clutter scene with the ``sensor`` depth model
    (``--sensor``): (frame, detections, truth objects, table, catalog)."""
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.detector import Detector, DetectorConfig
    from srp_kb.sim.navigation import look_at
    from srp_kb.sim.world import World

    cat = get_catalog()
    with World.from_scene(clutter_scene(seed), seed=seed) as world:
        look_at(world, LOOK_AT)
        frame = Camera(world, sensor=sensor).capture()
        detections = Detector(DetectorConfig(), cat, seed=seed).detect(frame, world)
        states = world.object_states()
    table = next(s for s in states if s.id == "table")
    truth = [s for s in states if s.id != "table" and on_table(s.pose, s.size)]
    return frame, detections, truth, table, cat


def _warm_up(options: BenchOptions, config: DigestConfig) -> float:
    """CPU seconds of the one-off torch.compile of the renderer, 0 when not compiled: DIGEST
    with one filter step per object on the first scene, then the log weight of every object
    class's model once (torch.compile specialises on whether a model has none, one or more
    boxes, cylinders, spheres: each such variant compiles once per process)."""
    from models.digest_filter import _centred, log_weight
    from models.render import _FIELDS, DepthRenderer

    if not config.compiled:
        return 0.0
    c0 = time.process_time()
    frame, dets, truth, table, cat = _observe(options.seed * 1000, options.sensor)
    estimate_scene(frame, dets, len(truth), replace(config, iterations=len(truth), max_hypotheses=1),
                   seed=options.seed, classes=cat.object_classes, fixed=[table, floor_object()])
    r = DepthRenderer(frame.intrinsics, frame.T_world_cam, compiled=True)
    rays = r.rays(None, config.roi_grid)
    obs = r.observed(frame.depth, rays)
    params = torch.tensor([config.lambda_r, config.truncation, config.far, config.support_penalty, 0.74])
    poses = torch.zeros(config.num_particles, 6)
    poses[:, :3] = torch.tensor([1.0, 0.0, 0.8])
    for cls in cat.object_classes:
        if cat.get(cls).is_landmark:
            continue
        model = object_model(cls)
        prim = r.primitives(_centred(model))
        const = (rays.origin, rays.dirs, torch.full_like(obs, math.inf), *(getattr(prim, f) for f in _FIELDS), obs,
                 rays.point_scale(), torch.tensor(model.size, dtype=torch.float32) / 2.0, params)
        log_weight(poses, const, True)
    return time.process_time() - c0


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    if options.generated > 0:   # --generated N: DIGEST teach on generated tabletop scenes
        from srp_kb.bench.tray_digest import run as run_generated

        return run_generated(options, progress)
    torch.set_num_threads(1)  # the machine is shared; one thread avoids OpenMP oversubscription
    n_scenes = 4 if options.quick else 16
    config = DigestConfig(max_hypotheses=4, compiled=not options.quick)
    if options.quick:
        config = replace(config, num_particles=256, iterations=200, max_hypotheses=2)
    errors: dict[str, list[tuple[float, float]]] = {m: [] for m in METHODS}
    seconds: dict[str, list[float]] = {m: [] for m in METHODS}
    hyp_seconds: list[float] = []
    hyp_cpu: list[float] = []
    n_objs: list[int] = []
    total = 0
    compile_cpu = _warm_up(options, config)
    for k in range(n_scenes):
        seed = options.seed * 1000 + k
        progress(f"scene {k + 1}/{n_scenes}", k, n_scenes)
        frame, dets, truth, table, cat = _observe(seed, options.sensor)
        by_id = {s.id: s for s in truth}
        total += len(truth)
        # DIGEST on the whole frame
        t0 = time.perf_counter()
        res = estimate_scene(frame, dets, len(truth), config, seed=seed, classes=cat.object_classes,
                           fixed=[table, floor_object()])
        seconds["digest"].append(time.perf_counter() - t0)
        hyp_seconds.extend(h.seconds for h in res.hypotheses)
        hyp_cpu.extend(h.cpu_seconds for h in res.hypotheses)
        n_objs.extend(len(h.objects) for h in res.hypotheses)
        best: dict[str, tuple[float, float]] = {}
        for obj in res.objects:
            gid = dets[obj.detection].truth  # evaluation only
            if gid in by_id:
                e = pose_errors(obj.pose, by_id[gid].pose, object_model(by_id[gid].cls))
                if gid not in best or e < best[gid]:
                    best[gid] = e
        errors["digest"].extend(best.values())
        # the baselines on every true-positive box
        floor = floor_object()
        fixed = [(object_model("Table", tuple(table.size)).parts, tuple(table.pose)),
                 (object_model("Floor", floor.size).parts, floor.pose)]
        for method in ("icp", "fpfh"):
            best = {}
            for det in dets:
                if det.truth not in by_id or cat.get(det.label).is_landmark:
                    continue
                t0 = time.perf_counter()
                est = baselines.estimate(method, frame, det.box, det.label, fixed, seed=seed)
                seconds[method].append(time.perf_counter() - t0)
                g = by_id[det.truth]
                e = pose_errors(est.pose, g.pose, object_model(g.cls))
                if det.truth not in best or e < best[det.truth]:
                    best[det.truth] = e
            errors[method].extend(best.values())
    progress("done", n_scenes, n_scenes)
    rows: list[dict[str, Any]] = []
    for method in METHODS:
        for dtheta in DTHETA:
            for dt in DT:
                rows.append({"method": method, "dt_m": dt, "dtheta_deg": dtheta,
                             "accuracy": round(accuracy(errors[method], dt, dtheta, total), 4)})
    per_hyp = float(np.mean(hyp_seconds)) if hyp_seconds else math.nan
    cpu_hyp = float(np.mean(hyp_cpu)) if hyp_cpu else math.nan
    rows.append({"method": "digest", "seconds_per_hypothesis": round(per_hyp, 3),
                 "cpu_seconds_per_hypothesis": round(cpu_hyp, 3),
                 "objects_per_hypothesis": round(float(np.mean(n_objs)) if n_objs else math.nan, 2),
                 "hypotheses": len(hyp_seconds), "num_particles": config.num_particles,
                 "iterations": config.iterations, "rays_per_box": config.roi_grid[0] * config.roi_grid[1],
                 "paper_s_per_hypothesis": PAPER_SECONDS, "speedup_vs_paper": round(PAPER_SECONDS / per_hyp, 2),
                 "cpu_speedup_vs_paper": round(PAPER_SECONDS / cpu_hyp, 2),
                 "compile_cpu_s": round(compile_cpu, 1)})
    for method in ("icp", "fpfh"):
        rows.append({"method": method, "seconds_per_object": round(float(np.mean(seconds[method] or [math.nan])), 4)})
    plot = _plot(errors, total, options.out_dir)
    notes = [
        f"{n_scenes} scenes, {total} objects on the table (N_c per scene), the {options.sensor} depth sensor"
        " (srp_kb.sim.camera), detector noise as srp_kb.sim.detector;"
        " undetected objects count as wrong for every method.",
        f"DIGEST: {config.num_particles} particles x {config.iterations} iterations per hypothesis,"
        f" {config.roi_grid[0]}x{config.roi_grid[1]} rays per box, at most {config.max_hypotheses} hypotheses,"
        f" torch {'compiled' if config.compiled else 'eager'} on CPU, 1 thread; paper: about 30 s per"
        " hypothesis on a GTX 980M. The machine may be shared: seconds_per_hypothesis is"
        " wall time, cpu_seconds_per_hypothesis this process's CPU time (what a free core gives);"
        " the one-off torch.compile of the renderer before the first scene (a call of one filter"
        " step per object on it) is compile_cpu_s, not part of the per-hypothesis figures.",
    ]
    if options.quick:
        notes.append("--quick: a smaller filter budget than the paper's 625 x 400.")
    return BenchResult("DIGEST pose estimation (srp bench digest)", rows, [plot], notes)


def _plot(errors: dict[str, list[tuple[float, float]]], total: int, out_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "bench_digest_accuracy.png"
    grid = np.linspace(0.0, 0.06, 61)
    fig, axes = plt.subplots(1, len(DTHETA), figsize=(4 * len(DTHETA), 3.4), sharey=True)
    for ax, dtheta in zip(axes, DTHETA, strict=True):
        for method in METHODS:
            ax.plot(grid, [accuracy(errors[method], dt, dtheta, total) for dt in grid], label=method)
        ax.set_title(f"delta-theta = {dtheta:g} deg")
        ax.set_xlabel("delta-t (m)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("accuracy")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
