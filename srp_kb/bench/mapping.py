"""``srp bench mapping``: CT-Map detection mAP (Table 4.1), pose accuracy (fig. 4.3), speed.

Data: ``srp_kb.bench.sequences`` -- 20 seeded sequences (tables with 3-5 objects of a theme,
a camera arc at Fetch head height, 320 x 240 frames rendered by pybullet, the simulated
detector of ``srp_kb.sim.detector`` with its default noise), plus the three cases of figure
4.4. Every method sees the same detections.

- mAP (4.6.1): ground truth per frame is every object the segmentation shows with at least
  25 % of its silhouette and 20 pixels. The detector's boxes are scored by their label's
  score; T-Map (no context potential) and CT-Map project every object of their *final*
  map into each frame (its shape ray-cast against the frame's depth, the box of the pixels
  where it is not occluded), scored by class belief times the track's detection rate.
  VOC average precision (all points) per class at IoU >= 0.5, mean over the classes.
- Pose accuracy (4.6.2, fig. 4.3): the final CT-Map estimate of each object (same class,
  nearest) against ICP and FPFH (+ RANSAC + ICP) on the point cloud of the frame where the
  object is seen best, cropped by its ground-truth box with the table's points removed
  (``models.baselines``); correct within (dt, dtheta), symmetry ignored.
- Speed: frames per second of the CT-Map filter alone, 2 iterations per frame, 10 mapped
  objects of 100 particles each, one torch thread.
- Ablations (same recorded frames, same detections): T-Map (no context potential), CT-Map
  with only the physical part of phi_c (no co-occurrence, no phi_ins), CT-Map whose existence
  posterior is the detection rate alone (no context there, ``models.ctmap_existence``), CT-Map without the
  past visit (no persistence), CT-Map with the ontology's phi_cat; per-class AP and the kinds
  of error (``srp_kb.bench.mapping_eval``) say where the lift comes from.

Cost: each sequence (and each case) is one task: rendered and detected once, then every
method runs on the same frames. The tasks run in up to two worker processes (spawned), each
with one torch thread: on a shared 2-core machine torch's intra-op threads spin against
each other and cost 5x the CPU time for the same result.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from models.ctmap import ClassTable, CTMap, CTMapConfig, MapObject
from srp_kb.bench.base import BenchOptions, BenchResult, Progress
from srp_kb.bench.mapping_eval import APAccumulator, error_kinds, map_boxes
from srp_kb.bench.sequences import CASES, MappingSequence, benchmark_sequences, make_sequence

DT = (0.02, 0.05, 0.10)
DTHETA = (15.0, 30.0)
PAPER = {"detector": 0.607, "T-Map": 0.715, "CT-Map": 0.871}


@dataclass
class Recorded:
    """One rendered frame: the filter's inputs and the evaluation's ground truth."""

    view: Any                 # CameraView
    boxes: torch.Tensor       # [D, 4]
    scores: torch.Tensor      # [D, C]
    dets: list[Any]           # Detection (label, score, box, truth)
    truth: list[Any]          # VisibleObject with enough of it in view
    frame: Any                # sim Frame (for the baselines)


def _perturb(seq: MappingSequence, k: int, dets: list[Any], index: dict[str, int], rng: np.random.Generator) -> list[Any]:
    """The case's detector fault (figure 4.4) applied to one frame's detections."""
    from srp_kb.sim.detector import Detection

    if seq.case is None:
        return dets
    prm = seq.params
    out = []
    for d in dets:
        if d.truth != prm["object"]:
            out.append(d)
            continue
        if seq.case == "table":
            if k < int(prm["miss_from"]):  # type: ignore[call-overload]
                out.append(d)
            continue
        if rng.random() >= float(prm["rate"]):  # type: ignore[arg-type]
            out.append(d)
            continue
        wrong = str(prm["as"])
        true_cls = {o.id: o.cls for o in seq.scene.objects}[d.truth]
        scores = np.full(len(index), 0.1 / len(index))
        scores[index[wrong]] = float(prm["score"])  # type: ignore[arg-type]
        scores[index[true_cls]] = float(prm.get("true_score", 0.25))  # type: ignore[arg-type]
        out.append(Detection(d.box, scores, wrong, float(scores[index[wrong]]), d.truth))
    return out


def record(seq: MappingSequence, classes: ClassTable, seed: int, width: int = 320, height: int = 240,
           sensor: str = "kinect") -> tuple[list[Recorded], list[Any]]:
    """Render the sequence in pybullet and run the detector: (frames, final object states)."""
    from models.ctmap import camera_view, detections_tensors
    from srp_kb.sim.camera import Camera, look_at_matrix
    from srp_kb.sim.detector import Detector, DetectorConfig
    from srp_kb.sim.world import World

    rng = np.random.default_rng(seed)
    index = {c: i for i, c in enumerate(classes.names)}
    out: list[Recorded] = []
    with World.from_scene(seq.scene, seed=seed) as world:
        cam = Camera(world, width, height, sensor=sensor, seed=seed)
        det = Detector(DetectorConfig(sensor=sensor), seed=seed)
        for k, cp in enumerate(seq.path):
            frame = cam.capture(look_at_matrix(np.array(cp.eye), np.array(cp.target)))
            vis = det.visible(frame, world)
            dets = _perturb(seq, k, det.sample(vis, frame.intrinsics), index, rng)
            boxes, scores = detections_tensors(dets, len(classes.names))
            truth = [v for v in vis if v.visible >= 0.25 and v.pixels >= 20]
            out.append(Recorded(camera_view(frame), boxes, scores, dets, truth, frame))
        states = world.object_states()
    return out, states


def run_filter(frames: list[Recorded], classes: ClassTable, config: CTMapConfig, seed: int,
               past: list[Recorded] | None = None, interval: float = 3600.0) -> tuple[CTMap, float]:
    """CT-Map (or T-Map) over recorded frames: (filter, seconds spent in ``step``). With
    ``past``, the same filter first maps a past visit (then ``end_visit``); the scored visit
    follows ``interval`` seconds later."""
    m = CTMap(classes, config, seed=seed)
    spent = 0.0
    offset = 0.0
    if past:
        for r in past:
            m.step(r.view, r.boxes, r.scores)
        m.end_visit()
        offset = interval + max(r.view.time for r in past)
    for r in frames:
        view = replace(r.view, time=r.view.time + offset) if offset else r.view
        t0 = time.perf_counter()
        m.step(view, r.boxes, r.scores)
        spent += time.perf_counter() - t0
    return m, spent


def past_visit(seq: MappingSequence) -> MappingSequence:
    """The sequence's scene seen from the other side: every eye mirrored through the point
    it looks at (other viewpoint bins, so other persistent confusions)."""
    from srp_kb.bench.sequences import CameraPose

    path = [CameraPose((2 * p.target[0] - p.eye[0], 2 * p.target[1] - p.eye[1], p.eye[2]), p.target) for p in seq.path]
    return replace(seq, name=f"{seq.name}_past", path=path)


def learnt_classes(classes: ClassTable, seed: int, count: int = 20) -> ClassTable:
    """``phi_cat`` learnt from ``count`` past visits of other generated scenes (their objects
    sharing a support co-occur), the ontology's affinity as prior (models.ctmap_context)."""
    from models.ctmap_context import learnt_affinity
    from srp_kb.bench.sequences import make_sequence as _make
    from srp_kb.errors import SrpError

    pairs = []
    k = 0
    for attempt in range(3 * count):
        if k == count:
            break
        try:
            seq = _make(10_000 + seed * 1000 + attempt, 2)
        except SrpError:  # a generated layout the loader rejects (objects interpenetrate)
            continue
        k += 1
        by_support: dict[str, list[str]] = {}
        cls = {o.id: o.cls for o in seq.scene.objects}
        for o in seq.scene.objects:
            sup = getattr(o, "on", None)
            if sup:
                by_support.setdefault(sup, []).append(o.cls)
        for sup, members in by_support.items():
            for i, a in enumerate(members):
                pairs.append((a, cls[sup], seq.name))
                pairs += [(a, b, seq.name) for b in members[i + 1:]]
    return replace(classes, affinity=learnt_affinity(classes.names, classes.affinity, pairs))


def _nearest(estimates: list[MapObject], cls: str, pose: tuple, radius: float = 0.5) -> MapObject | None:
    cands = [e for e in estimates if e.cls == cls and math.dist(e.pose[:2], pose[:2]) < radius]
    return min(cands, key=lambda e: math.dist(e.pose[:3], pose[:3])) if cands else None


def _baseline_errors(frames: list[Recorded], states: list[Any], quick: bool, seed: int) -> dict[str, list[tuple[float, float] | None]]:
    """ICP and FPFH per object on its best-seen frame's point cloud, cropped by the true box."""
    from models import baselines
    from models.pose_metrics import object_model, pose_errors
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    cfg = baselines.BaselineConfig(ransac_iterations=10000 if quick else 100000)
    by_id = {s.id: s for s in states}
    out: dict[str, list[tuple[float, float] | None]] = {"ICP": [], "FPFH": []}
    for s in states:
        seen = [(v.visible * v.pixels, r, v) for r in frames for v in r.truth if v.id == s.id]
        if not seen:
            continue
        _, r, v = max(seen, key=lambda t: t[0])
        support = [o for o in states if o.id != s.id and cat.get(o.cls).is_landmark]
        fixed = [(cat.shape_parts(o.cls, o.size), o.pose) for o in support] if not cat.get(s.cls).is_landmark else []
        model = object_model(s.cls, tuple(s.size))
        for name, method in (("ICP", "icp"), ("FPFH", "fpfh")):
            try:
                est = baselines.estimate(method, r.frame, v.box, s.cls, fixed, cfg, seed)
                out[name].append(pose_errors(est.pose, by_id[s.id].pose, model))
            except Exception:  # a crop too small to register: counted as a failure
                out[name].append(None)
    return out


def _speed(classes: ClassTable, seed: int, frames: int) -> tuple[float, float]:
    """FPS of the filter with 10 mapped objects x 100 particles, 2 iterations per frame:
    (per CPU second of this process, per wall-clock second; one torch thread)."""
    seq = make_sequence(seed)
    rec, states = record(replace(seq, path=seq.path[:frames]), classes, seed)
    m = CTMap(classes, CTMapConfig(num_particles=100, iterations_per_frame=2), seed=seed)
    for k in range(10):
        s = states[k % len(states)]
        pose = torch.tensor(s.pose, dtype=torch.float32)
        pose[0] += 0.3 * (k // len(states))
        m.add_object(classes.index(s.cls), pose, 0.0)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        m.step(rec[0].view, rec[0].boxes, rec[0].scores)  # warm-up
        t0, c0 = time.perf_counter(), time.process_time()
        for r in rec[1:]:
            m.step(r.view, r.boxes, r.scores)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    finally:
        torch.set_num_threads(threads)
    return (len(rec) - 1) / max(dc, 1e-9), (len(rec) - 1) / dt


def methods(classes: ClassTable, prior: ClassTable) -> dict[str, tuple[CTMapConfig, bool, ClassTable]]:
    """(config, past visit?, class table) per method: T-Map = CT-Map without the context potential."""
    return {
        "T-Map": (CTMapConfig(use_context=False), True, classes),
        "CT-Map": (CTMapConfig(), True, classes),
        "CT-Map physical context only": (CTMapConfig(use_cooccurrence=False), True, classes),
        "CT-Map w/o context in existence": (CTMapConfig(existence_context=False), True, classes),
        "CT-Map w/o persistence": (CTMapConfig(), False, classes),
        "CT-Map ontology phi_cat": (CTMapConfig(), True, prior),
    }


_TABLES: dict[int, tuple[ClassTable, ClassTable]] = {}


def _tables(seed: int) -> tuple[ClassTable, ClassTable]:
    """(ontology prior, learnt) class tables, once per process."""
    if seed not in _TABLES:
        from srp_kb.scene.catalog import get_catalog

        prior = ClassTable.from_catalog(get_catalog())
        _TABLES[seed] = (prior, learnt_classes(prior, seed))
    return _TABLES[seed]


def sequence_task(n: int, seq: MappingSequence, seed: int, sensor: str, quick: bool) -> dict[str, Any]:
    """One scored sequence: record it (and its past visit) once, run every method on those
    frames. Returns per frame the truth and each method's boxes, and the pose errors."""
    torch.set_num_threads(1)
    from models.pose_metrics import object_model, pose_errors

    prior, classes = _tables(seed)
    rec, states = record(seq, classes, seed + n, sensor=sensor)
    past, _ = record(past_visit(seq), classes, seed + n + 7919, sensor=sensor)
    preds: dict[str, list[Any]] = {"detector": [[(d.label, d.score, d.box) for d in r.dets] for r in rec]}
    pose_err: dict[str, list[tuple[float, float] | None]] = {"CT-Map": []}
    for name, (cfg, with_past, table) in methods(classes, prior).items():
        est = run_filter(rec, table, cfg, seed + n, past if with_past else None)[0].estimates()
        preds[name] = [map_boxes(est, classes, r.view) for r in rec]
        if name == "CT-Map":
            for s in states:
                e = _nearest(est, s.cls, s.pose)
                pose_err[name].append(pose_errors(e.pose, s.pose, object_model(s.cls, tuple(s.size))) if e else None)
    pose_err.update(_baseline_errors(rec, states, quick, seed + n))
    return {"truth": [[(v.cls, v.box) for v in r.truth] for r in rec], "preds": preds, "pose": pose_err}


def _in_workers(fn: Callable[..., Any], tasks: list[tuple], progress: Callable[[int], None]) -> list[Any]:
    """``fn(*task)`` for every task, in up to two spawned worker processes (one torch thread
    each); results in task order. One task, or one core: in this process."""
    workers = min(2, os.cpu_count() or 1, len(tasks))
    if workers <= 1:
        out = []
        for k, t in enumerate(tasks):
            out.append(fn(*t))
            progress(k + 1)
        return out
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: list[Any] = [None] * len(tasks)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, *t): k for k, t in enumerate(tasks)}
        for done, f in enumerate(as_completed(futures), 1):
            results[futures[f]] = f.result()
            progress(done)
    return results


def run(options: BenchOptions, progress: Progress) -> BenchResult:
    quick = options.quick
    frames = 12 if quick else 24
    count = options.generated or (6 if quick else 20)
    sensor = options.sensor
    seqs = benchmark_sequences(count, options.seed, frames)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        prior, classes = _tables(options.seed)
        names = ["detector", *methods(classes, prior)]
        total = len(seqs) + len(CASES) + 1
        tasks = [(sequence_task, (n, seq, options.seed, sensor, quick)) for n, seq in enumerate(seqs)]
        tasks += [(case_task, (name, frames, options.seed, sensor)) for name in CASES]
        progress(f"{len(seqs)} sequences, {len(CASES)} cases", 0, total)
        out = _in_workers(_call, tasks, lambda k: progress(f"{k} of {len(tasks)} sequences and cases", k, total))
        progress("speed", total - 1, total)
        fps, fps_wall = _speed(classes, options.seed, frames)
    finally:
        torch.set_num_threads(threads)
    acc = {name: APAccumulator() for name in names}
    kinds: dict[str, Counter] = {name: Counter() for name in names}
    pose_err: dict[str, list[tuple[float, float] | None]] = {"CT-Map": [], "ICP": [], "FPFH": []}
    for res in out[:len(seqs)]:
        for k, truth in enumerate(res["truth"]):
            for name in names:
                acc[name].add_frame(res["preds"][name][k], truth)
                kinds[name] += error_kinds(res["preds"][name][k], truth)
        for name in pose_err:
            pose_err[name] += res["pose"][name]
    rows: list[dict[str, Any]] = [{"method": m, "mAP": round(a.mean_ap(), 4), "paper": PAPER.get(m), "sensor": sensor}
                                  for m, a in acc.items()]
    for name, errs in pose_err.items():
        row: dict[str, Any] = {"method": name, "sensor": sensor}
        for dt in DT:
            for dth in DTHETA:
                ok = sum(1 for e in errs if e is not None and e[0] <= dt and e[1] <= dth)
                row[f"pose acc {dt * 100:.0f}cm/{dth:.0f}deg"] = round(ok / max(len(errs), 1), 3)
        rows.append(row)
    rows += _where_from(acc, kinds)
    for case_rows in out[len(seqs):]:
        rows += case_rows
    rows.append({"method": "CT-Map", "fps (CPU time)": round(fps, 2), "fps (wall clock)": round(fps_wall, 2),
                 "objects": 10, "particles": 100, "iterations_per_frame": 2})
    progress("done", total, total)
    notes = [f"{len(seqs)} sequences of {frames} frames (320 x 240), sensor {sensor}, seed {options.seed}; "
             "each scored visit follows a past visit from the mirrored side (w/o persistence: no past visit)",
             "phi_cat learnt from 20 past visits of other generated scenes (ontology phi_cat: the prior alone); "
             "physical context only: phi_c without co-occurrence and phi_ins (no interpenetration, no floating)",
             "error kinds per ground-truth box in a frame (right, wrong class, mislocated, missed) and per "
             "predicted box that is no true positive (FP ...); AP per class for T-Map and CT-Map",
             "paper Table 4.1: Faster R-CNN 0.607, T-Map 0.715, CT-Map 0.871; paper speed 1 FPS on a GTX 980M"]
    return BenchResult("CT-Map semantic mapping (Table 4.1, fig. 4.3, fig. 4.4)", rows, [], notes)


def _call(fn: Callable[..., Any], args: tuple) -> Any:
    return fn(*args)


def _where_from(acc: dict[str, APAccumulator], kinds: dict[str, Counter]) -> list[dict[str, Any]]:
    """Rows: error kinds per method, then AP per class (detector, T-Map, CT-Map, the lift)."""
    keys = ("right", "wrong class", "mislocated", "missed", "FP wrong class", "FP mislocated", "FP phantom")
    rows: list[dict[str, Any]] = [{"errors of": m, **{k: int(c.get(k, 0)) for k in keys}} for m, c in kinds.items()]
    per = {m: acc[m].per_class() for m in ("detector", "T-Map", "CT-Map", "CT-Map physical context only")}
    for cls in sorted(per["detector"]):
        ap = {m: round(p.get(cls, 0.0), 3) for m, p in per.items()}
        rows.append({"class": cls, "positives": acc["detector"].positives[cls], **{f"AP {m}": v for m, v in ap.items()},
                     "CT-Map - T-Map": round(ap["CT-Map"] - ap["T-Map"], 3)})
    return rows


def case_task(name: str, frames: int, seed: int, sensor: str = "kinect") -> list[dict[str, Any]]:
    """Figure 4.4's confusion ``name``, one row per method: the object's label or presence."""
    torch.set_num_threads(1)
    _, classes = _tables(seed)
    rows: list[dict[str, Any]] = []
    make = CASES[name]
    n = max(frames, 24)  # the cases are short: always at full length
    seq = make(n if name != "table" else 2 * n)
    rec, states = record(seq, classes, seed, sensor=sensor)
    target = next(s for s in states if s.id == seq.params["object"])
    labels = [d.label for r in rec for d in r.dets if d.truth == target.id]
    late = [d for r in rec[len(rec) // 2:] for d in r.dets if d.truth == target.id]
    det_label = max(set(labels), key=labels.count) if labels else None
    rows.append({"case": name, "method": "detector", "truth": target.cls,
                 "label": det_label if name != "table" else (target.cls if late else None),
                 "correct": (det_label == target.cls) if name != "table" else bool(late)})
    for mname, cfg in (("T-Map", CTMapConfig(use_context=False)), ("CT-Map", CTMapConfig())):
        est = run_filter(rec, classes, cfg, seed)[0].estimates()
        # the map object standing for the target: within a radius that grows with its size
        reach = max(0.15, 0.4 * max(target.size[0], target.size[1]))
        cands = [e for e in est if math.dist(e.pose[:2], target.pose[:2]) < reach]
        if name == "table":  # the question is whether the table is still in the map
            cands = [e for e in cands if e.size[2] > 0.3] or cands
        near = min(cands, key=lambda e: math.dist(e.pose[:2], target.pose[:2]), default=None)
        label = near.cls if near is not None else None
        rows.append({"case": name, "method": mname, "truth": target.cls, "label": label, "correct": label == target.cls})
    return rows
