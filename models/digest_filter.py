"""DIGEST's per-object pose filter (seed 3.4.1.2, 3.5.2): the SMCFilter model/guide pair,
the initial particles from a detection box, the diffusion schedule and the log weight.

The log weight is eq. 3.5, log w = -lambda_r * mean over the box's rays of
min(|z - r| |d|, truncation), plus a penalty for sinking into the support surface; the
rendering and both terms form one tensor graph (``_log_weight_core``), fused by
``torch.compile`` when ``DigestConfig.compiled``.  See ``models.digest`` for the program.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro.infer import SMCFilter
from scipy.spatial.transform import Rotation

from models.pose_metrics import ObjectModel
from models.render import Primitives, RaySet, _render_core, euler_to_matrix, primitives_from_parts
from models.resample import systematic_resample

if TYPE_CHECKING:
    from models.digest import DigestConfig

Pose6 = tuple[float, float, float, float, float, float]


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


class Diffusion(dist.TorchDistribution):
    """The filter's Gaussian diffusion N(loc, scale) over a pose [P, 6] (batch [P], event
    [6]), drawn exactly as ``Normal(loc, scale).to_event(1)`` draws it (``loc + eps * scale``).

    The model and the guide propose with the same diffusion (a bootstrap filter), so the
    importance weight p(x_k | x_k-1) / q(x_k) is exactly 1 and SMCFilter's weight is the
    ``pyro.factor`` of eq. 3.5 alone: ``log_prob`` is that cancelled term, 0, instead of two
    Gaussian densities computed per step only to be subtracted from each other."""

    arg_constraints: dict = {}
    support = dist.constraints.real_vector
    has_rsample = True

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor | float) -> None:
        self.loc = loc
        self.scale = torch.as_tensor(scale, dtype=loc.dtype, device=loc.device).expand(loc.shape)
        super().__init__(loc.shape[:-1], loc.shape[-1:], validate_args=False)

    def expand(self, batch_shape: Any, _instance: Any = None) -> Diffusion:
        shape = torch.Size(batch_shape) + self.event_shape
        return Diffusion(self.loc.expand(shape), self.scale.expand(shape))

    def rsample(self, sample_shape: Any = torch.Size()) -> torch.Tensor:
        shape = self._extended_shape(sample_shape)
        eps = torch.empty(shape, dtype=self.loc.dtype, device=self.loc.device).normal_()
        return self.loc + eps * self.scale

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        return value.new_zeros(value.shape[: value.dim() - 1])


class PoseSMC(SMCFilter):
    """Pyro's :class:`SMCFilter` with :func:`systematic_resample` (always a valid index)."""

    def _importance_resample(self, probs: torch.Tensor) -> None:
        self.state._resample(systematic_resample(probs))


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
        pose = pyro.sample("pose_init", Diffusion(self.init_loc, 1e-3))
        state["pose"] = pose
        self._weigh(pose)

    def step(self, state: Any, k: int) -> None:
        pose = pyro.sample("pose", Diffusion(state["pose"], self.sigmas[k]))
        state["pose"] = pose
        self._weigh(pose)


class PoseFilterGuide:
    """Bootstrap proposal: the same diffusion as the model (so the weight is the factor)."""

    def __init__(self, model: PoseFilterModel) -> None:
        self.model = model

    def init(self, state: Any) -> None:
        pyro.sample("pose_init", Diffusion(self.model.init_loc, 1e-3))

    def step(self, state: Any, k: int) -> None:
        pyro.sample("pose", Diffusion(state["pose"], self.model.sigmas[k]))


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



def log_weight(pose: torch.Tensor, const: tuple, compiled: bool) -> torch.Tensor:
    """``_log_weight_core(pose, *const)``, compiled once per process when asked (eager where
    no compiler toolchain exists).  :param Tensor pose: shape [P, 6] -> shape [P]."""
    global _COMPILED_WEIGHT
    if compiled:
        if _COMPILED_WEIGHT is None:
            _COMPILED_WEIGHT = torch.compile(_log_weight_core, dynamic=True)
        try:
            return _COMPILED_WEIGHT(pose, *const)
        except Exception:  # noqa: BLE001 - no compiler toolchain: eager from here on
            _COMPILED_WEIGHT = _log_weight_core
    return _log_weight_core(pose, *const)
