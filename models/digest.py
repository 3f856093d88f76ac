"""DIGEST: discriminatively-guided generative scene estimation from one RGB-D snapshot.

Seed section 3.4.1, as a Pyro program:

- candidates C_i = {argmax_L v(L | B_i), B_i} from the detector's boxes (eq. 3.1);
- hypotheses: every choice of N_c of the m candidates, or one with all of them when
  m < N_c (eq. 3.2);
- per hypothesis the objects are estimated one after another in order of detection
  confidence, each earlier one fixed at its most likely particle (3.5.2), the iteration
  budget split evenly between them;
- each object is a bootstrap particle filter over its 6-DoF pose with iterated likelihood
  weighting (eqs. 3.3, 3.4): the one observation is reused at every iteration and the motion
  model is zero-mean Gaussian diffusion, run as ``pyro.infer.SMCFilter`` with a model/guide
  pair (``pyro.sample`` for the diffusion, ``pyro.factor`` for the log weight);
- the weight is w = exp(-lambda_r d(z, r)) (eq. 3.5): d is the distance between the 3-D
  points back-projected from the observed depth z and from the depth r rendered for the
  particle (``models.render``, all particles at once) over the detection box, per ray
  truncated at ``truncation`` and averaged over the rays (so lambda_r is per metre of mean
  distance, whatever the ROI's ray count);
- each hypothesis is scored by the same likelihood of its whole estimated scene over all
  candidates' boxes, and the hypotheses are ranked by it (3.4.1.3); the estimate of an
  object is its most likely particle (eq. 3.6).

Particles are parameterised by the bounding-box centre (x, y, z) and extrinsic XYZ Euler
angles, so that diffusion in rotation does not drag the object; poses are reported in the
scene convention (frame at the bottom-face centre).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyro
import torch
from pyro.infer.smcfilter import SMCFailed
from scipy.spatial.transform import Rotation

from models.digest_filter import (
    PoseFilterGuide,
    PoseFilterModel,
    PoseSMC,
    _Best,
    _centred,
    _schedule,
    centre_to_scene_pose,
    depth_log_likelihood,
    initial_particles,
    log_weight,
)
from models.pose_metrics import object_model
from models.render import (
    _FIELDS,
    DepthRenderer,
    Primitives,
)

Pose6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class DigestConfig:
    """DIGEST settings (seed 3.5.2: 625 particles, 400 iterations per hypothesis)."""

    num_particles: int = 625
    #: filter iterations per hypothesis, split between its objects (3.5.2)
    iterations: int = 400
    #: rays sampled in each detection box (h, w): the renderer's cost knob
    roi_grid: tuple[int, int] = (16, 16)
    #: with a spacing (pixels), big boxes get more rays: one per ``ray_spacing`` pixels,
    #: between ``roi_grid`` and ``max_roi_grid`` per side (None: always ``roi_grid``)
    ray_spacing: float | None = None
    max_roi_grid: tuple[int, int] = (32, 32)
    #: lambda_r of eq. 3.5, per metre of mean truncated point distance
    lambda_r: float = 300.0
    #: per-ray truncation of the point distance (m): occluders and misses cost at most this
    truncation: float = 0.04
    #: depth standing in for "nothing hit" (m)
    far: float = 8.0
    #: diffusion standard deviations, annealed geometrically from the first to the second
    sigma_pos: tuple[float, float] = (0.015, 0.0015)
    sigma_rot: tuple[float, float] = (0.20, 0.015)
    #: initial spread of positions about the back-projected box centre (m)
    init_pos_spread: float = 0.02
    #: fraction of initial particles lying (on a side) rather than upright
    lying_fraction: float = 0.5
    #: at most this many hypotheses (the most confident combinations first)
    max_hypotheses: int = 20
    #: log-weight penalty per metre that a particle's lowest corner sinks below the support
    #: surface (the top of the fixed objects); 0 turns it off
    support_penalty: float = 1000.0
    #: importance resampling when ESS < this fraction of the particles (1.0: every step)
    ess_threshold: float = 1.0
    device: str = "cpu"
    #: fuse the renderer's kernels with torch.compile (faster after a one-off compile)
    compiled: bool = False
    #: score each estimate's look-alike classes' models on the depth (``models.digest_classes``)
    score_lookalikes: bool = False


@dataclass(frozen=True)
class Candidate:
    """Eq. 3.1: the most confident label of a box, with the box and its score vector."""

    index: int
    label: str
    score: float
    box: tuple[float, float, float, float]
    scores: dict[str, float]
    #: index of the detection it came from
    detection: int = -1


@dataclass
class EstimatedObject:
    """One estimated object (ObjectRecord-like: id, cls, pose, size, class_belief, likelihood)."""

    id: str
    cls: str
    pose: Pose6
    size: tuple[float, float, float]
    class_belief: dict[str, float]
    likelihood: float
    candidate: int
    box: tuple[float, float, float, float]
    #: index of the detection it came from
    detection: int = -1
    source: str = "digest"
    #: eq. 3.5's log-likelihood of each look-alike class's model fitted at this estimate
    #: (``models.digest_classes``; empty when not scored)
    class_loglik: dict[str, float] = field(default_factory=dict)
    #: where the robot stood when it saw this (its own index of the stand; views from one
    #: stand share a viewpoint, and a detector's confusions persist per viewpoint)
    stand: int = 0


@dataclass
class HypothesisResult:
    candidates: tuple[int, ...]
    objects: list[EstimatedObject]
    log_likelihood: float
    seconds: float
    #: CPU seconds of this process (the wall time on a machine with a free core)
    cpu_seconds: float = 0.0


@dataclass
class DigestResult:
    """The best hypothesis's objects, its log-likelihood (log of eq. 3.5 over all boxes) and
    every hypothesis ranked best first."""

    objects: list[EstimatedObject]
    likelihood: float
    hypotheses: list[HypothesisResult] = field(default_factory=list)
    candidates: list[Candidate] = field(default_factory=list)

    @property
    def seconds_per_hypothesis(self) -> float:
        return float(np.mean([h.seconds for h in self.hypotheses])) if self.hypotheses else 0.0


def candidates_from(detections: Sequence[Any], classes: Sequence[str] | None = None) -> list[Candidate]:
    """Eq. 3.1 for every detection (``box``, ``scores`` over ``classes``, ``label``, ``score``)."""
    out = []
    for i, det in enumerate(detections):
        scores: dict[str, float] = {}
        if classes is not None and getattr(det, "scores", None) is not None:
            vec = np.asarray(det.scores, dtype=float)
            scores = {c: float(v) for c, v in zip(classes, vec, strict=False) if v > 0.01}
            label, score = classes[int(vec.argmax())], float(vec.max())
        else:
            label, score = str(det.label), float(det.score)
            scores = {label: score}
        out.append(Candidate(i, label, score, tuple(float(b) for b in det.box), scores, i))
    return out


def hypotheses(candidates: Sequence[Candidate], n_objects: int, max_hypotheses: int = 20) -> list[tuple[int, ...]]:
    """Eq. 3.2: all C(m, N_c) choices of candidates (or the one with all m when m < N_c),
    the most confident (largest total score) first, at most ``max_hypotheses``."""
    m = len(candidates)
    if m == 0:
        return []
    if n_objects >= m or n_objects <= 0:
        return [tuple(range(m))]
    combos = list(itertools.combinations(range(m), n_objects))
    combos.sort(key=lambda c: (-sum(candidates[i].score for i in c), c))
    return combos[:max_hypotheses]


def _grid(box: Sequence[float], config: DigestConfig) -> tuple[int, int]:
    """Rays (h, w) for one detection box (``roi_grid``, or by ``ray_spacing``)."""
    if not config.ray_spacing:
        return config.roi_grid
    u0, v0, u1, v1 = box
    h = int(np.clip(round((v1 - v0) / config.ray_spacing), config.roi_grid[0], config.max_roi_grid[0]))
    w = int(np.clip(round((u1 - u0) / config.ray_spacing), config.roi_grid[1], config.max_roi_grid[1]))
    return h, w


class _View:
    """One frame's rays, observations and fixed-scene depth for every candidate box."""

    def __init__(self, frame: Any, candidates: Sequence[Candidate], fixed: Sequence[tuple[Any, Pose6]],
                 config: DigestConfig) -> None:
        self.renderer = DepthRenderer(frame.intrinsics, frame.T_world_cam, device=config.device,
                                      compiled=config.compiled)
        self.rays = [self.renderer.rays(c.box, _grid(c.box, config)) for c in candidates]
        self.observed = [self.renderer.observed(frame.depth, r) for r in self.rays]
        self.scale = [r.point_scale() for r in self.rays]
        self.fixed = [(self.renderer.primitives(p), pose) for p, pose, _ in fixed]
        self.support_z = max((top for _, _, top in fixed), default=-math.inf)


def _estimate_hypothesis(view: _View, candidates: Sequence[Candidate], chosen: tuple[int, ...],
                         config: DigestConfig, seed: int) -> HypothesisResult:
    t0, c0 = time.perf_counter(), time.process_time()
    r = view.renderer
    order = sorted(chosen, key=lambda i: (-candidates[i].score, i))
    per_object = max(1, config.iterations // max(len(order), 1))
    placed: list[tuple[Primitives, Pose6]] = []   # scene-pose objects fixed so far
    objects: list[EstimatedObject] = []
    gen = torch.Generator().manual_seed(seed)
    for ci in order:
        cand = candidates[ci]
        model = object_model(cand.label)
        prim = r.primitives(_centred(model))
        rays, obs, scale = view.rays[ci], view.observed[ci], view.scale[ci]
        background = r.render_scene(view.fixed + placed, rays)
        init = initial_particles(model, rays, obs, background, config.num_particles, config, gen)

        support_z = view.support_z if config.support_penalty > 0 and math.isfinite(view.support_z) else -1e6
        params = torch.tensor([config.lambda_r, config.truncation, config.far, config.support_penalty, support_z],
                              dtype=r.dtype, device=r.device)
        const = (rays.origin, rays.dirs, background, *(getattr(prim, f) for f in _FIELDS), obs, scale,
                 torch.tensor(model.size, dtype=r.dtype, device=r.device) / 2.0, params)

        def log_lik(pose: torch.Tensor, const: tuple = const) -> torch.Tensor:
            """log w [P] of particles [P, 6]: eq. 3.5 plus the support penalty."""
            return log_weight(pose, const, config.compiled)

        best = _Best()
        fmodel = PoseFilterModel(log_lik, init, _schedule(per_object, config).to(init), best)
        # the program is fixed and checked by the tests: Pyro's per-site validation (NaN/inf
        # scans of every log-prob, every step) is off in the filter's loop
        with torch.device(config.device) if config.device != "cpu" else contextlib.nullcontext(), \
                pyro.validation_enabled(False):
            smc = PoseSMC(fmodel, PoseFilterGuide(fmodel), num_particles=config.num_particles,
                            max_plate_nesting=0, ess_threshold=config.ess_threshold)
            try:
                smc.init()
                for k in range(per_object - 1):
                    smc.step(k)
            except SMCFailed:
                # every particle's weight is -inf / NaN: eq. 3.5 has nothing in this box the
                # object can explain; keep the best particle weighed so far (eq. 3.6), if any
                pass
        if best.pose is None or not bool(torch.isfinite(best.pose).all()):
            continue    # no feasible pose at all: the hypothesis goes without this object
        pose = centre_to_scene_pose(best.pose.cpu().numpy().astype(float), model.size)
        objects.append(EstimatedObject(
            id=f"{cand.label.lower()}_{len(objects) + 1}", cls=cand.label, pose=pose, size=model.size,
            class_belief=dict(cand.scores), likelihood=best.log_w, candidate=ci, box=cand.box,
            detection=cand.detection))
        placed.append((r.primitives(model.parts), pose))
    # score the whole hypothesis over every candidate's box (comparable across hypotheses)
    total = 0.0
    for rays, obs, scale in zip(view.rays, view.observed, view.scale, strict=True):
        depth = r.render_scene(view.fixed + placed, rays)
        total += float(depth_log_likelihood(depth[None, :], obs, scale, config)[0])
    total /= max(len(view.rays), 1)
    return HypothesisResult(tuple(chosen), objects, total, time.perf_counter() - t0, time.process_time() - c0)


@dataclass(frozen=True)
class FixedObject:
    """A known object rendered into every particle's image (cls, scene pose, size)."""

    cls: str
    pose: Pose6
    size: tuple[float, float, float]


def floor_object(z: float = 0.0, half: float = 15.0) -> FixedObject:
    """The floor as a fixed object: a slab 5 cm thick whose top is at ``z``."""
    return FixedObject("Floor", (0.0, 0.0, z - 0.05, 0.0, 0.0, 0.0), (2 * half, 2 * half, 0.05))


def _top(obj: Any) -> float:
    """World z of the top of an object's oriented bounding box."""
    rot = Rotation.from_euler("xyz", obj.pose[3:6]).as_matrix()
    half = np.asarray(obj.size, dtype=float) / 2.0
    centre = np.asarray(obj.pose[:3], dtype=float) + rot[:, 2] * half[2]
    return float(centre[2] + np.abs(rot[2, :]) @ half)


def estimate_scene(frame: Any, detections: Sequence[Any], n_objects: int, config: DigestConfig = DigestConfig(),
                   seed: int = 0, *, classes: Sequence[str] | None = None,
                   fixed: Sequence[Any] = ()) -> DigestResult:
    """DIGEST on one frame (seed 3.4.1): candidates (eq. 3.1), hypotheses (eq. 3.2), a pose
    filter per object (eqs. 3.3-3.5), hypotheses ranked by likelihood (3.4.1.3).

    :param frame: ``srp_kb.sim.camera.Frame`` (depth [H, W], intrinsics, T_world_cam).
    :param detections: detector output (``box``, ``scores`` over ``classes``, ``label``, ``score``).
    :param n_objects: N_c, the known number of objects to estimate.
    :param classes: the score vector's class order (``catalog.object_classes``).
    :param fixed: known objects (the support surface, furniture): objects with ``cls``,
        ``pose`` and ``size``, rendered into every particle's image; the highest top among
        them is the support surface no particle may sink into.  Detections labelled with a
        landmark class (furniture) are not candidates: furniture is known, not estimated.
    """
    from srp_kb.scene.catalog import get_catalog

    cat = get_catalog()
    if classes is None:
        classes = cat.object_classes
    skip = {c for c in classes if cat.get(c).is_landmark}
    pyro.set_rng_seed(seed)
    cands = [c for c in candidates_from(detections, classes) if c.label not in skip]
    cands = [Candidate(k, c.label, c.score, c.box, c.scores, c.detection) for k, c in enumerate(cands)]
    fixed_parts = [(object_model(o.cls, tuple(o.size)).parts, tuple(o.pose), _top(o)) for o in fixed]
    view = _View(frame, cands, fixed_parts, config)
    results = [
        _estimate_hypothesis(view, cands, h, config, seed * 1009 + k)
        for k, h in enumerate(hypotheses(cands, n_objects, config.max_hypotheses))
    ]
    # a hypothesis that lost an object (no feasible pose) ranks after every complete one
    results.sort(key=lambda h: (len(h.objects) < len(h.candidates), -h.log_likelihood))
    if not results:
        return DigestResult([], -math.inf, [], cands)
    if config.score_lookalikes:
        from models.digest_classes import score_lookalikes

        score_lookalikes(view, results[0].objects, config)
    return DigestResult(results[0].objects, results[0].log_likelihood, results, cands)
