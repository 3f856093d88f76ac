"""CT-Map's per-object filter as a Pyro model and guide driven by ``pyro.infer.SMCFilter``
(seed 4.3, Algorithm 1).

One :class:`ObjectsSMC` (a :class:`pyro.infer.SMCFilter`) runs the ``N`` per-object filters
of the map at once: its particle plate (``"particles"``, dim -2, ``M`` particles) and the
model's ``"objects"`` plate (dim -1) make every site's batch shape ``[M, N]``, and the state
(``pose`` [M, N, 6], ``cls`` [M, N]) keeps that layout. Each ``SMCFilter.step`` is one
iteration of Algorithm 1:

- the guide (:class:`PredictionGuide`) samples the prediction ``o_t ~ phi_p`` (eq. 4.2-4.4):
  the sites ``move``, ``support``, ``spot``, ``noise``, ``redraw`` and ``class`` of
  :func:`sample_prediction`, with the parameters of :class:`Proposal` (computed from the
  particles before the step);
- the model (:class:`CTMapModel`) replays them through the same sites (a bootstrap proposal:
  the same distributions, sites marked ``bootstrap``, so ``log p - log q = 0`` is skipped),
  turns them into the new particles (:func:`predict`) and weighs them
  with ``pyro.factor`` sites: ``measurement`` (``log phi_m``, eq. 4.6), ``extent``
  (``models.ctmap_extent``) and ``context`` (``log prod_j phi_c``, eq. 4.5);
- :meth:`ObjectsSMC._update_weights` adds those log-probabilities per object (pyro's own
  sums them over all batch dims, i.e. one joint weight per particle index: wrong for N
  independent filters), and :meth:`ObjectsSMC._maybe_importance_resample` resamples each
  object whose effective sample size is below ``ess_threshold * M`` with pyro's systematic
  sampler, batched over the objects.

The potentials themselves (:func:`measurement`, :func:`context`) live here too; the map
bookkeeping (tracks, furniture, estimates) stays in ``models.ctmap``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import pyro
import pyro.distributions as dist
import torch
from pyro.infer import SMCFilter
from pyro.infer.smcfilter import SMCFailed
from pyro.poutine.util import prune_subsample_sites
from torch import Tensor

from models.ctmap_explain import explained_rays
from models.ctmap_potentials import (
    CameraView,
    box_area,
    context_log_potential,
    depth_log_similarity,
    io_min,
    physical_log_potential,
    project_boxes,
)
from models.ctmap_render import floor_at, render_shape, visible_share
from models.ctmap_rooms import inside_rooms
from models.ctmap_tracks import detection_roi
from models.resample import systematic_resample

__all__ = ["CTMapModel", "FrameInputs", "ObjectsSMC", "PredictionGuide", "Proposal", "context", "measurement",
           "predict", "sample_prediction"]


@dataclass(frozen=True)
class Proposal:
    """The parameters of ``phi_p`` for one iteration, from the particles before it."""

    p_move: Tensor          # [N, M] probability of u_move (eq. 4.3, 4.4)
    support_probs: Tensor   # [N, N] which mapped support a moved object lands on
    class_probs: Tensor     # [N, C] class redraw distribution (scores x extent evidence)
    scale: Tensor           # [N, M, 6] Sigma of eq. 4.2 (standard deviations)
    jitter: float           # class_jitter
    was_in_view: Tensor     # [N, M] bool
    seen_now: Tensor        # [N] bool, an associated detection in this frame
    assigned: Tensor        # [N, D] bool
    best_pose: Tensor       # [N, 6] each object's most likely particle (the neighbours)
    best_cls: Tensor        # [N]
    extent: Tensor          # [N, C] log e(s | c), best class 0
    #: [R, E, 4] the room outlines' edges (:mod:`models.ctmap_rooms`); None: no building known
    rooms: Tensor | None = None
    #: [N] long, each object's holding container (:func:`models.ctmap_explain.holders`), -1 none; None: no explained rays
    holder: Tensor | None = None
    #: the prediction's distributions, built once and shared by guide and model
    dists: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class FrameInputs:
    """What model and guide both get: the frame and the proposal."""

    view: CameraView
    det_boxes: Tensor       # [D, 4]
    det_scores: Tensor      # [D, C]
    proposal: Proposal





def sample_prediction(prop: Proposal) -> dict[str, Tensor]:
    """The sample sites of ``phi_p`` (batch [M, N]: called inside the particle plate and the
    ``objects`` plate), marked ``bootstrap``. Returns the draws in the filter's [N, M, ...] layout."""
    N, M = prop.p_move.shape
    C = prop.class_probs.shape[-1]
    if not prop.dists:
        prop.dists.update(
            move=dist.Bernoulli(prop.p_move.T, validate_args=False),
            support=dist.Categorical(prop.support_probs.expand(M, N, N), validate_args=False),
            spot=dist.Uniform(-0.45, 0.45, validate_args=False).expand([M, N, 2]).to_event(1),
            noise=dist.Normal(torch.zeros(6), prop.scale.transpose(0, 1), validate_args=False).to_event(1),
            redraw=dist.Bernoulli(torch.full((M, N), prop.jitter), validate_args=False),
            cls=dist.Categorical(prop.class_probs.expand(M, N, C), validate_args=False),
        )
    d = prop.dists
    move = pyro.sample("move", d["move"], infer={"bootstrap": True})
    target = pyro.sample("support", d["support"], infer={"bootstrap": True})
    spot = pyro.sample("spot", d["spot"], infer={"bootstrap": True})
    noise = pyro.sample("noise", d["noise"], infer={"bootstrap": True})
    redraw = pyro.sample("redraw", d["redraw"], infer={"bootstrap": True})
    drawn = pyro.sample("class", d["cls"], infer={"bootstrap": True})
    return {"move": move.T.bool(), "support": target.T, "spot": spot.transpose(0, 1), "noise": noise.transpose(0, 1),
            "redraw": redraw.T.bool(), "class": drawn.T}


def predict(prev_pose: Tensor, prev_cls: Tensor, d: dict[str, Tensor], prop: Proposal, classes: Any) -> tuple[Tensor, Tensor]:
    """``o_t`` from ``o_{t-1}`` and the draws (4.3.1): pose [N, M, 6], class [N, M].

    Eq. 4.2 while in view; out of view u_stay keeps the pose, u_move puts it on the support
    region of object ``support`` (its top, or a container's inside); classes are redrawn only
    for objects the detector sees now (evidence to judge them)."""
    ct = classes
    cls = torch.where(d["redraw"] & prop.seen_now[:, None], d["class"], prev_cls)
    noise, spot = d["noise"], d["spot"]
    pose = prev_pose + noise * prop.was_in_view[..., None]
    target = d["support"]
    t_pose, t_cls = prop.best_pose[target], prop.best_cls[target]  # [N, M, 6], [N, M]
    t_size = ct.size[t_cls]
    cy, sy = t_pose[..., 5].cos(), t_pose[..., 5].sin()
    ox, oy = spot[..., 0] * t_size[..., 0], spot[..., 1] * t_size[..., 1]
    moved = torch.stack(
        [
            t_pose[..., 0] + cy * ox - sy * oy,
            t_pose[..., 1] + sy * ox + cy * oy,
            # a container's inside is its inner floor (a sink's basin over its base block)
            torch.where(ct.container[t_cls], t_pose[..., 2] + ct.floor_of(t_cls), t_pose[..., 2] + t_size[..., 2]),
            torch.zeros_like(ox),
            torch.zeros_like(ox),
            prev_pose[..., 5] + noise[..., 5] * 50,
        ],
        -1,
    )
    pose = torch.where(d["move"][..., None], moved, pose)
    if prop.rooms is not None:  # nothing leaves the building's rooms (models.ctmap_rooms)
        pose = torch.where(inside_rooms(pose[..., :2], prop.rooms)[..., None], pose, prev_pose)
    # nothing sinks through the floor (z = 0); angles wrapped to [-pi, pi)
    pose = torch.cat([pose[..., :2], pose[..., 2:3].clamp(min=0.0),
                      torch.remainder(pose[..., 3:] + math.pi, 2 * math.pi) - math.pi], -1)
    return pose, cls


def measurement(cfg: Any, ct: Any, view: CameraView, pose: Tensor, cls: Tensor, det_boxes: Tensor, det_scores: Tensor,
                assigned: Tensor, holder: tuple[Tensor, Tensor, Tensor] | None = None) -> Tensor:
    """``log phi_m`` (4.3.2): ``log delta`` out of view, ``log(f * sum_k h l)`` over the
    detections associated with the object, ``log f`` when none is (occluded or missed). [N, M].

    The rays: over the associated detection's box for a detected object, the same rays for
    all its particles (a hypothesis is judged by how much of the detected region it explains,
    so a smaller class nested in the object gains nothing); over the particle's own box
    otherwise. ``holder`` (each object's holding container, :func:`models.ctmap_explain.holders`:
    has [N] bool, its most likely pose [N, 6] and class [N]): rays the container's shape
    explains give a hypothesis of the contained object no gain (eq. 4.6 against the known
    background, :func:`models.ctmap_explain.explained_rays`)."""
    N, M = cls.shape
    flat_pose, flat_size = pose.reshape(N * M, 6), ct.size[cls].reshape(N * M, 3)
    boxes, in_view = project_boxes(flat_pose, flat_size, view, ct.view_range(cls.reshape(-1), cfg.max_range))
    detected = assigned.any(-1)  # [N]
    roi = detection_roi(det_boxes, assigned)  # [N, 4]
    roi = torch.where(detected[:, None, None], roi[:, None, :], boxes.reshape(N, M, 4)).reshape(N * M, 4)
    # classes whose shape is more than its bounding box (tables, bowls, ...): their parts
    rendered, observed, hit = render_shape(flat_pose, cls.reshape(-1), roi, view, cfg.ray_grid, ct)
    occ_score = torch.where(detected, -3.0, 0.0)[:, None].expand(N, M).reshape(-1)
    floor = floor_at(roi, view, cfg.ray_grid)
    explained = hidden = None
    if holder is not None and bool(holder[0].any()):
        has, h_pose, h_cls = holder
        explained, hidden = explained_rays(has[:, None].expand(N, M).reshape(-1), roi,
                                           h_pose[:, None].expand(N, M, 6).reshape(-1, 6),
                                           h_cls[:, None].expand(N, M).reshape(-1), view, cfg.ray_grid, ct,
                                           cfg.depth_sigma, rendered)
    log_f = depth_log_similarity(rendered, observed, hit, cfg.depth_lambda, cfg.depth_sigma, occ_score, floor,
                                 explained, hidden).reshape(N, M)
    if det_boxes.shape[0]:
        agree = box_agreement(boxes, det_boxes, cfg.box_agree_sides) ** cfg.box_agree_power
        l_ = (io_min(boxes, det_boxes) * agree).reshape(N, M, -1)
        h = det_scores.T[cls]  # [N, M, D]
        hl = (h * l_ * assigned[:, None, :]).sum(-1)
    else:
        hl = torch.zeros(N, M)
    if cfg.miss_p_detect > 0:
        # not detected although in view (beyond 4.3.2, which scores such a particle by f alone):
        # the detector missed what the particle shows of the object, with probability
        # 1 - p_d * (the share of its rays not occluded); out of view nothing was to be seen
        # (the ratio to an object elsewhere is 1). Without this term a particle that "moved"
        # (eq. 4.3) onto a support in view, where nothing is detected, outweighs the ones that
        # stayed out of view, and the track leaves its object.
        unoccluded = visible_share(rendered, observed, hit)
        log_miss = torch.log1p(-cfg.miss_p_detect * unoccluded).reshape(N, M)
        log_g = torch.where(detected[:, None], log_f + torch.log(hl + cfg.hl_floor), log_f + log_miss)
        out_view = torch.where(detected[:, None], torch.full_like(log_g, cfg.log_delta), torch.zeros_like(log_g))
        return torch.where(in_view.reshape(N, M), log_g, out_view)
    log_g = torch.where(detected[:, None], log_f + torch.log(hl + cfg.hl_floor), log_f)
    return torch.where(in_view.reshape(N, M), log_g, torch.full_like(log_g, cfg.log_delta))


def box_agreement(boxes: Tensor, det_boxes: Tensor, sides: bool = False) -> Tensor:
    """How well each projected box ``[P, 4]`` matches each detection's ``[D, 4]`` in size: the
    ratio of the smaller area to the larger, or with ``sides`` the product of the same ratio of
    the widths and of the heights (<= the areas' ratio; 1 only for the same width and height). [P, D]"""
    if not sides:
        ratio = box_area(boxes)[:, None] / box_area(det_boxes)[None, :].clamp(min=1e-6)
        return torch.minimum(ratio, 1 / ratio.clamp(min=1e-6))
    w_p, h_p = (boxes[:, 2] - boxes[:, 0]).clamp(min=1e-6), (boxes[:, 3] - boxes[:, 1]).clamp(min=1e-6)
    w_d, h_d = (det_boxes[:, 2] - det_boxes[:, 0]).clamp(min=1e-6), (det_boxes[:, 3] - det_boxes[:, 1]).clamp(min=1e-6)
    rw = torch.minimum(w_p[:, None], w_d[None]) / torch.maximum(w_p[:, None], w_d[None])
    rh = torch.minimum(h_p[:, None], h_d[None]) / torch.maximum(h_p[:, None], h_d[None])
    return rw * rh


def neighbours(cfg: Any, ct: Any, best_pose: Tensor, best_cls: Tensor, hits: Tensor) -> Tensor:
    """``Gamma(i)``: objects whose footprint lies within ``neighbour_gap`` of i's. [N, N] bool."""
    size = ct.size[best_cls]
    radius = 0.5 * size[:, :2].norm(dim=-1)
    d = torch.cdist(best_pose[:, :2], best_pose[:, :2]) - radius[:, None] - radius[None, :]
    N = best_pose.shape[0]
    mature = hits >= cfg.mature_hits  # a fresh track is no reliable context yet
    return (d < cfg.neighbour_gap) & ~torch.eye(N, dtype=torch.bool) & mature[None, :]


def context(cfg: Any, ct: Any, pose: Tensor, cls: Tensor, prop: Proposal, hits: Tensor, ins_mean: Tensor,
            ins_prec: Tensor) -> Tensor:
    """``log prod_j phi_c(o_i^(k), o_j*)`` (eq. 4.5), physical terms included. [N, M].

    The co-occurrence part weighs in only for objects detected in this frame: it arbitrates
    between the classes the detector offers; applied in frames without a detection it would
    compound, iteration after iteration, into a verdict of its own."""
    best_pose, best_cls = prop.best_pose, prop.best_cls
    mask = neighbours(cfg, ct, best_pose, best_cls, hits)
    phys_mask = mask
    if cfg.physical_all:
        # "no object intersection is allowed", no object floats (4.3.3): a property of every pair, not only of
        # the neighbours of i's best particle; a support holds what rests on it before it is a reliable context
        N = best_cls.shape[0]
        phys_mask = ((hits >= cfg.mature_hits) | ct.support[best_cls])[None, :] & ~torch.eye(N, dtype=torch.bool)
    log_phys = physical_log_potential(
        pose, ct.size[cls], best_pose, ct.size[best_cls], phys_mask, ct.container[best_cls],
        cfg.sigma_float, cfg.cap_float, cfg.kappa_penetration, own_container=ct.container[cls],
        nb_floor=ct.floor_of(best_cls), own_support=ct.support[cls] if cfg.sunk_uncapped else None,
        thin_share=cfg.penetration_thin_share,
    )
    if prop.rooms is not None:
        log_phys = log_phys - cfg.outside_penalty * (~inside_rooms(pose[..., :2], prop.rooms)).float()
    if not cfg.use_cooccurrence:
        return log_phys
    ins_known = ins_prec > 0
    ins_var = cfg.ins_obs_sigma**2 + 1.0 / ins_prec.clamp(min=1e-6)
    log_ctx = context_log_potential(
        cls, pose, best_cls, best_pose, mask, ct.affinity, ins_mean, ins_var, ins_known,
        cfg.w_cat, cfg.w_ins, cfg.sigma_cat, cfg.floor_cat,
    )
    return log_ctx * prop.seen_now[:, None] + log_phys


class PredictionGuide:
    """The proposal: ``phi_p`` itself (bootstrap), read-only on the state."""

    def init(self, state: Any) -> None:
        return None

    def step(self, state: Any, inputs: FrameInputs) -> None:
        with pyro.plate("objects", inputs.proposal.p_move.shape[0], dim=-1):
            sample_prediction(inputs.proposal)


class CTMapModel:
    """The generative model of one iteration: prediction sites, then the weighting factors."""

    def __init__(self, filt: Any) -> None:
        self.filt = filt  # the CTMap: settings, class table, hits and phi_ins for the context

    def init(self, state: Any) -> None:
        return None

    def step(self, state: Any, inputs: FrameInputs) -> None:
        f, prop = self.filt, inputs.proposal
        cfg, ct = f.config, f.classes
        prev_pose, prev_cls = state["pose"].transpose(0, 1), state["cls"].T
        N = prev_cls.shape[0]
        with pyro.plate("objects", N, dim=-1):
            pose, cls = predict(prev_pose, prev_cls, sample_prediction(prop), prop, ct)
            state["pose"] = pose.transpose(0, 1).contiguous()
            state["cls"] = cls.T.contiguous()
            held = None
            if prop.holder is not None:
                h = prop.holder.clamp(min=0)
                held = (prop.holder >= 0, prop.best_pose[h], prop.best_cls[h])
            log_m = measurement(cfg, ct, inputs.view, pose, cls, inputs.det_boxes, inputs.det_scores, prop.assigned, held)
            pyro.factor("measurement", log_m.T)
            pyro.factor("extent", torch.gather(prop.extent, 1, cls).T)
            if cfg.use_context and N > 1:
                pyro.factor("context", context(cfg, ct, pose, cls, prop, f.hits, f.ins_mean, f.ins_prec).T)


class ObjectsSMC(SMCFilter):
    """``N`` independent particle filters of ``M`` particles in one :class:`SMCFilter`.

    ``state._log_weights`` is [M, N]: one weight per particle and object. ``fitness`` [M, N]
    keeps, after a resampling, the weight each surviving particle had (the "most likely
    particle" of eq. 4.5's neighbours and of the estimates' orientation)."""

    def __init__(self, model: CTMapModel, guide: PredictionGuide, num_particles: int, ess_threshold: float = 1.0) -> None:
        super().__init__(model, guide, num_particles, max_plate_nesting=1, ess_threshold=ess_threshold)
        self.state._log_weights = torch.zeros(num_particles, 0)
        self.fitness = torch.zeros(num_particles, 0)
        self.init()

    @torch.no_grad()
    def _update_weights(self, model_trace: Any, guide_trace: Any) -> None:
        """``w_t = w_{t-1} p(y_t | z_t) p(z_t | z_{t-1}) / q(z_t)``, per object (not summed over it)."""
        model_trace = prune_subsample_sites(model_trace)
        guide_trace = prune_subsample_sites(guide_trace)

        def shared(name: str) -> bool:
            # the bootstrap proposal: the model's site replays the guide's value under the very
            # same distribution object, so log p - log q is exactly 0 and is not computed
            g, m = guide_trace.nodes.get(name), model_trace.nodes.get(name)
            return (g is not None and m is not None and g["type"] == "sample" and m["value"] is g["value"]
                    and bool(g["infer"].get("bootstrap")) and bool(m["infer"].get("bootstrap")))

        model_trace.compute_log_prob(lambda name, site: not shared(name))
        guide_trace.compute_log_prob(lambda name, site: not shared(name))
        logw = self.state._log_weights
        for name, guide_site in guide_trace.nodes.items():
            if guide_site["type"] == "sample" and not shared(name):
                logw = logw + model_trace.nodes[name]["log_prob"] - guide_site["log_prob"]
        for site in model_trace.nodes.values():
            if site["type"] == "sample" and site["is_observed"]:
                logw = logw + site["log_prob"]
        if logw.numel() and not bool((logw.amax(0) > -math.inf).all()):
            raise SMCFailed("an object has no feasible particle left")
        self.state._log_weights = logw - logw.amax(0, keepdim=True) if logw.numel() else logw

    def _maybe_importance_resample(self) -> None:
        """Systematic resampling (:func:`models.resample.systematic_resample`, batched) of the objects whose ESS is low."""
        logw = self.state._log_weights
        if not self.state or logw.numel() == 0:
            return
        M, N = logw.shape
        probs = torch.softmax(logw.T, -1)  # [N, M]
        ess = probs.pow(2).sum(-1).reciprocal()
        rows = ess < self.ess_threshold * M
        if not bool(rows.any()):
            self.fitness = logw.clone()
            return
        index = systematic_resample(probs)
        index = torch.where(rows[:, None], index, torch.arange(M)).T  # [M, N]
        for key, value in list(self.state.items()):
            idx = index.reshape(M, N, *([1] * (value.dim() - 2))).expand_as(value)
            self.state[key] = torch.gather(value, 0, idx).contiguous()
        self.fitness = torch.gather(logw, 0, index)
        self.state._log_weights = torch.where(rows[None], torch.zeros_like(logw), logw)
