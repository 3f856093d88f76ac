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
import pyro.distributions as dist
import torch
from pyro.infer import SMCFilter
from scipy.spatial.transform import Rotation

from models.pose_metrics import ObjectModel, object_model
from models.render import (
    _FIELDS,
    DepthRenderer,
    Primitives,
    RaySet,
    _render_core,
    euler_to_matrix,
    primitives_from_parts,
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


def depth_log_likelihood(rendered: torch.Tensor, observed: torch.Tensor, scale: torch.Tensor,
                         config: DigestConfig) -> torch.Tensor:
    """log w of eq. 3.5: -lambda_r * mean over rays of min(|z - r| |d|, truncation).

    :param Tensor rendered: shape [P, R]; ``observed`` [R]; ``scale`` [R] = |d| per ray.
    :returns: shape [P]
    """
    far = config.far
    r = torch.nan_to_num(rendered, posinf=far).clamp(max=far)
    z = torch.nan_to_num(observed, posinf=far).clamp(max=far)
    d = ((r - z[None, :]).abs() * scale[None, :]).clamp(max=config.truncation)
    return -config.lambda_r * d.mean(-1)


def support_log_penalty(poses: torch.Tensor, size: Sequence[float], support_z: float,
                        config: DigestConfig) -> torch.Tensor:
    """-penalty * max(0, support_z - 3 mm - lowest bounding-box corner): no particle sinks
    into the table (an addition to eq. 3.5, as CT-Map's no-interpenetration context).

    :param Tensor poses: shape [P, 6] (centre xyz, roll pitch yaw) -> shape [P]
    """
    if config.support_penalty <= 0 or not math.isfinite(support_z):
        return torch.zeros(poses.shape[0], dtype=poses.dtype, device=poses.device)
    half = torch.tensor(size, dtype=poses.dtype, device=poses.device) / 2.0
    signs = torch.tensor(list(itertools.product((-1.0, 1.0), repeat=3)), dtype=poses.dtype, device=poses.device)
    R = euler_to_matrix(poses[:, 3:])                        # [P, 3, 3]
    corner_z = poses[:, None, 2] + torch.einsum("kj,pj->pk", signs * half, R[:, 2, :])   # [P, 8]
    below = (support_z - 0.003 - corner_z.amin(-1)).clamp_min(0.0)
    return -config.support_penalty * below


_CORNERS = torch.tensor(list(itertools.product((-1.0, 1.0), repeat=3)))
_COMPILED_WEIGHT: Any = None


def _log_weight_core(poses: torch.Tensor, origin: torch.Tensor, dirs: torch.Tensor, background: torch.Tensor,
                     box_c: torch.Tensor, box_h: torch.Tensor, box_cos: torch.Tensor, box_sin: torch.Tensor,
                     cyl_c: torch.Tensor, cyl_r: torch.Tensor, cyl_hh: torch.Tensor, sph_c: torch.Tensor,
                     sph_r: torch.Tensor, observed: torch.Tensor, scale: torch.Tensor, half_size: torch.Tensor,
                     params: torch.Tensor) -> torch.Tensor:
    """Render, eq. 3.5 and the support penalty as one graph (fused by torch.compile).

    ``params`` = [lambda_r, truncation, far, support_penalty, support_z] -> log w [P]."""
    lam, trunc, far, pen, support_z = params.unbind(0)
    depth = _render_core(poses, origin, dirs, background, box_c, box_h, box_cos, box_sin, cyl_c, cyl_r,
                         cyl_hh, sph_c, sph_r)
    r = torch.where(torch.isfinite(depth), depth, far).clamp(max=far)
    z = torch.where(torch.isfinite(observed), observed, far).clamp(max=far)
    d = torch.minimum((r - z[None, :]).abs() * scale[None, :], trunc)
    R = euler_to_matrix(poses[:, 3:])
    corner_z = poses[:, None, 2] + torch.einsum("kj,pj->pk", _CORNERS.to(poses) * half_size, R[:, 2, :])
    below = (support_z - 0.003 - corner_z.amin(-1)).clamp_min(0.0)
    return -lam * d.mean(-1) - pen * below


def _centred(model: ObjectModel) -> Primitives:
    """The model's parts relative to the bounding-box centre (the particles' position)."""
    prim = primitives_from_parts(model.parts)
    shift = torch.tensor([0.0, 0.0, model.size[2] / 2.0])
    return Primitives(prim.box_c - shift, prim.box_h, prim.box_cos, prim.box_sin, prim.cyl_c - shift,
                      prim.cyl_r, prim.cyl_hh, prim.sph_c - shift, prim.sph_r)


def centre_to_scene_pose(centre_pose: np.ndarray, size: Sequence[float]) -> Pose6:
    """(centre xyz, roll pitch yaw) -> scene pose (bottom-face centre, canonical Euler angles)."""
    rot = Rotation.from_euler("xyz", centre_pose[3:6])
    origin = np.asarray(centre_pose[:3], dtype=float) - rot.apply([0.0, 0.0, float(size[2]) / 2.0])
    r, p, y = rot.as_euler("xyz")
    return (float(origin[0]), float(origin[1]), float(origin[2]), float(r), float(p), float(y))


class _Best:
    """The most likely particle seen so far (eq. 3.6)."""

    def __init__(self) -> None:
        self.pose: torch.Tensor | None = None
        self.log_w = -math.inf

    def update(self, poses: torch.Tensor, log_w: torch.Tensor) -> None:
        i = int(log_w.argmax())
        if float(log_w[i]) > self.log_w:
            self.log_w = float(log_w[i])
            self.pose = poses[i].detach().clone()


class PoseFilterModel:
    """Model of one object's pose filter, the ``init``/``step`` contract of SMCFilter.

    ``init``: x_0 ~ N(init_loc, 1e-3) (init_loc drawn from the box, see ``initial_particles``);
    ``step(k)``: x_k ~ N(x_{k-1}, sigma_k) (eq. 3.4's diffusion) and a factor log w (eq. 3.5).
    State: ``state["pose"]`` shape [P, 6] (centre xyz, roll pitch yaw).
    """

    def __init__(self, log_likelihood: Any, init_loc: torch.Tensor, sigmas: torch.Tensor, best: _Best) -> None:
        self.log_likelihood = log_likelihood
        self.init_loc = init_loc
        self.sigmas = sigmas  # [K, 6]
        self.best = best

    def _weigh(self, pose: torch.Tensor) -> None:
        log_w = self.log_likelihood(pose)
        self.best.update(pose, log_w)
        pyro.factor("depth_likelihood", log_w)

    def init(self, state: Any) -> None:
        pose = pyro.sample("pose_init", dist.Normal(self.init_loc, 1e-3, validate_args=False).to_event(1))
        state["pose"] = pose
        self._weigh(pose)

    def step(self, state: Any, k: int) -> None:
        pose = pyro.sample("pose", dist.Normal(state["pose"], self.sigmas[k], validate_args=False).to_event(1))
        state["pose"] = pose
        self._weigh(pose)


class PoseFilterGuide:
    """Bootstrap proposal: the same diffusion as the model (so the weight is the factor)."""

    def __init__(self, model: PoseFilterModel) -> None:
        self.model = model

    def init(self, state: Any) -> None:
        pyro.sample("pose_init", dist.Normal(self.model.init_loc, 1e-3, validate_args=False).to_event(1))

    def step(self, state: Any, k: int) -> None:
        pyro.sample("pose", dist.Normal(state["pose"], self.model.sigmas[k], validate_args=False).to_event(1))


def initial_particles(model: ObjectModel, rays: RaySet, observed: torch.Tensor, background: torch.Tensor,
                      n: int, config: DigestConfig, generator: torch.Generator) -> torch.Tensor:
    """Initial particles [n, 6] from the box back-projected with the observed depth (3.5.2):
    positions about the box's central ray at its observed depth (or, where the fixed scene
    explains that ray, the median of the box's points in front of the fixed scene), pushed
    back along the view by half the object's smallest extent, spread by
    max(init_pos_spread, 0.15 x the largest extent); orientations upright (yaw uniform) or
    lying on a side (roll or pitch +-pi/2, yaw uniform)."""
    dev, dt = observed.device, observed.dtype
    fg = torch.isfinite(observed) & (observed < torch.nan_to_num(background, posinf=1e9) - 0.004)
    if int(fg.sum()) < 3:
        fg = torch.isfinite(observed)
    if int(fg.sum()) == 0:
        z = torch.full_like(observed, 1.0)
        fg = torch.ones_like(observed, dtype=torch.bool)
    else:
        z = observed
    pts = rays.origin[None, :] + z[fg, None] * rays.dirs[fg]
    c0 = pts.median(0).values
    h, w = rays.shape
    centre = (h // 2) * w + w // 2
    if bool(fg[centre]):
        c0 = rays.origin + observed[centre] * rays.dirs[centre]
    view = c0 - rays.origin
    view = view / view.norm().clamp_min(1e-6)
    c0 = c0 + view * (min(model.size) / 2.0)
    spread = max(config.init_pos_spread, 0.15 * max(model.size))
    pos = c0[None, :] + spread * torch.randn(n, 3, generator=generator).to(dev, dt)
    ang = torch.zeros(n, 3, dtype=dt)
    ang[:, 2] = (torch.rand(n, generator=generator) * 2 - 1) * math.pi
    u = torch.rand(n, generator=generator)
    lying = u < config.lying_fraction
    on_roll = lying & (u < config.lying_fraction / 2)
    on_pitch = lying & ~on_roll
    sign = torch.where(torch.rand(n, generator=generator) < 0.5, -1.0, 1.0).to(dt)
    ang[on_roll, 0] = sign[on_roll] * math.pi / 2
    ang[on_pitch, 1] = sign[on_pitch] * math.pi / 2
    return torch.cat([pos, ang.to(dev)], -1)


def _schedule(k: int, config: DigestConfig) -> torch.Tensor:
    """Diffusion sigmas [k, 6], geometric from the first to the second of each pair."""
    f = torch.linspace(0.0, 1.0, max(k, 1))[:, None]
    sp = config.sigma_pos[0] * (config.sigma_pos[1] / config.sigma_pos[0]) ** f
    sr = config.sigma_rot[0] * (config.sigma_rot[1] / config.sigma_rot[0]) ** f
    return torch.cat([sp.expand(-1, 3), sr.expand(-1, 3)], -1)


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
            global _COMPILED_WEIGHT
            if config.compiled:
                if _COMPILED_WEIGHT is None:
                    _COMPILED_WEIGHT = torch.compile(_log_weight_core, dynamic=True)
                try:
                    return _COMPILED_WEIGHT(pose, *const)
                except Exception:  # no compiler toolchain: eager from here on
                    _COMPILED_WEIGHT = _log_weight_core
            return _log_weight_core(pose, *const)

        best = _Best()
        fmodel = PoseFilterModel(log_lik, init, _schedule(per_object, config).to(init), best)
        with torch.device(config.device) if config.device != "cpu" else contextlib.nullcontext():
            smc = SMCFilter(fmodel, PoseFilterGuide(fmodel), num_particles=config.num_particles,
                            max_plate_nesting=0, ess_threshold=config.ess_threshold)
            smc.init()
            for k in range(per_object - 1):
                smc.step(k)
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
    results.sort(key=lambda h: -h.log_likelihood)
    if not results:
        return DigestResult([], -math.inf, [], cands)
    return DigestResult(results[0].objects, results[0].log_likelihood, results, cands)
