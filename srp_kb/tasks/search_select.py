"""View selection of the search loop (seed 5.5): the best reachable view by U_DS / U_HS among those
whose detection probability clears ``EPSILON``, the candidates tried in widening sets (5.5.1's
circles around the GMM components, then poses aimed at single heavy particles, then every
reachable pose on a lattice) so that :func:`srp_kb.tasks.search.find_in` stops for "no view"
only when no reachable pose sees enough of the belief."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from models.search_goals import FailedGoals
from models.search_views import (
    SearchConfig,
    fit_gmms,
    lattice_views,
    particle_views,
    subset,
    utilities,
    view_candidates,
    view_mass,
    visible_pairs,
    with_omega,
)
from srp_kb.tasks.search_setup import SearchSetup

#: a view is worth taking while its detection probability (P_TP x belief mass in E) exceeds this
EPSILON = 0.01


@dataclass(frozen=True)
class ViewChoice:
    """A chosen view: base position ``xy`` [2], yaw, aim point [2], its detection probability."""

    xy: torch.Tensor
    yaw: float
    aim: torch.Tensor
    p_detect: float


def select_view(setup: SearchSetup, filt: Any, strategy: str, dist_field: torch.Tensor, cfg: SearchConfig,
                failed: FailedGoals | None = None, p_det: float = 0.7, eps: float = EPSILON) -> ViewChoice | None:
    """The best reachable view by U_DS / U_HS among those whose detection probability (P_TP
    times the target's belief mass in E) exceeds ``eps``; None when there is none.

    Candidates: poses around the GMM components (5.5.1) on the navigator's free space (finite
    d_nav: reachable), not near a ``failed`` goal. When none of them clears ``eps``, poses
    looking at each heavy particle are tried as well, so that the loop stops for "no view" only
    when no reachable pose sees enough of the belief.
    """
    hybrid = strategy == "ihs" and len(setup.objects) > 1
    rng_t = setup.objects[0].range_m
    mix = fit_gmms(filt.particles[:1], filt.weights[:1], cfg.k_max, cfg.em_iterations, cfg.max_std)
    views = _usable(view_candidates(setup.map, mix, 0, rng_t, dist_field, cfg), failed)
    depth = filt.particle_ranges(0)  # [M]: a particle in a located box is seen only by a view into it
    mass = _seen_mass(setup, filt, views, depth, cfg, p_det)
    good = mass * p_det > eps
    if not bool(good.any()):
        views = _usable(particle_views(setup.map, filt.particles[0], filt.weights[0], rng_t, dist_field, cfg,
                                       eps / p_det), failed)
        mass = _seen_mass(setup, filt, views, depth, cfg, p_det)
        good = mass * p_det > eps
        if not bool(good.any()):  # before "no view": every reachable pose on a 0.2 m lattice
            views = _usable(lattice_views(setup.map, rng_t, dist_field), failed)
            mass = _seen_mass(setup, filt, views, depth, cfg, p_det)
            good = mass * p_det > eps
        if not bool(good.any()):
            return None
    keep = torch.nonzero(good).squeeze(1)
    views = subset(views, keep)
    mass = mass[keep]
    if cfg.omega == "mass":
        views = with_omega(views, mass)
    if hybrid and cfg.omega == "mass":
        u = utilities(views, cfg)
        top = torch.topk(u, min(cfg.hybrid_candidates, u.shape[0])).indices
        reps = filt.representatives(cfg.hybrid_points)[1:]  # [L, C, 2]
        n_l, c, _ = reps.shape
        ranges = filt.range[1:].repeat_interleave(c)
        seen = visible_pairs(setup.map, views.xy[top], views.yaw[top], cfg.hfov, reps.reshape(-1, 2), ranges)
        lm_mass = seen.reshape(top.shape[0], n_l, c).float().mean(-1)  # [C', L]: landmark j's mass in view
        # a landmark already localised has nothing left to explore: weight by its spread (<= 1 m)
        mean = (filt.particles[1:] * filt.weights[1:].unsqueeze(-1)).sum(1, keepdim=True)
        spread = (((filt.particles[1:] - mean) ** 2).sum(-1) * filt.weights[1:]).sum(1).sqrt()
        co = filt.cooccur[0, 1:] * spread.clamp_max(1.0)
        bonus = cfg.beta * (co.unsqueeze(0) * lm_mass).max(1).values
        if cfg.utility == "rate":
            bonus = bonus / (cfg.view_s + views.d_nav[top].clamp_min(0.0) / cfg.speed)
        u = torch.full_like(u, -1e9).index_put_((top,), u[top] + bonus)
    elif hybrid:
        co = filt.cooccur[0, 1:]
        lm = fit_gmms(filt.particles[1:], filt.weights[1:], cfg.k_max_landmarks, cfg.em_iterations, cfg.max_std)
        u = utilities(views, cfg, True, setup.map, lm.means, lm.weights, filt.range[1:], co)
    else:
        u = utilities(views, cfg)
    k = int(u.argmax())
    return ViewChoice(views.xy[k], float(views.yaw[k]), views.target[k], float(mass[k] * p_det))


def _seen_mass(setup: SearchSetup, filt: Any, views: Any, depth: torch.Tensor, cfg: SearchConfig,
               p_det: float) -> torch.Tensor:
    """The target's belief mass each view sees ``[C]``, in units of E's P_TP: the mass in E, plus
    the mass beyond E within the detector's range (``SlimObject.far_m``) at its lower P_TP
    (1 - ``SlimConfig.p_fn_far``), the graded miss model the refreshed posterior uses."""
    mass = view_mass(setup.map, views, filt.particles[0], filt.weights[0], depth, cfg.hfov)
    far = float(filt.objects[0].far_m)
    if not cfg.refresh or far <= float(filt.range[0]) or mass.numel() == 0:
        return mass
    deep = torch.where(depth < filt.range[0], depth, torch.full_like(depth, far))  # a located box: no far band
    outer = view_mass(setup.map, views, filt.particles[0], filt.weights[0], deep, cfg.hfov) - mass
    return mass + outer.clamp_min(0.0) * ((1.0 - filt.config.p_fn_far) / p_det)


def _usable(views: Any, failed: FailedGoals | None) -> Any:
    """The views not near a failed goal."""
    if failed is None or len(failed) == 0 or views.xy.shape[0] == 0:
        return views
    return subset(views, torch.nonzero(~failed.near(views.xy)).squeeze(1))
