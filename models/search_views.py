"""Search strategy (seed 5.5): GMMs over particles, view-pose generation, U_DS and U_HS.

- :func:`fit_gmms` fits eq. 5.5, a Gaussian mixture per object to its weighted particles by
  EM, the number of components chosen by BIC (1..k_max), vectorised over objects and k in torch
  (a weighted EM: sklearn's GaussianMixture takes no sample weights, and a batched fit keeps
  view selection within its 50 ms budget).
- :func:`view_candidates` samples camera positions on circles around each component mean and
  projects them onto the constraints of 5.5.1: the base collision-free on the occupancy grid,
  the camera turned to look at the mean (the objective 1 - v . (x - c)/|x - c| is then 0) and
  the mean inside the effective observation region E (range, no wall in between), reachable.
- :func:`utilities`: U_DS (eq. 5.6) and U_HS (5.5.2.2) with alpha = 0.1, beta = 0.4, sigma = 0.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from models.search_map import SearchMap


@dataclass(frozen=True)
class SearchConfig:
    """Utility weights of 5.5.2 and the view generator's circle."""

    alpha: float = 0.1
    beta: float = 0.4
    sigma: float = 0.5
    #: d_nav floor (m): 1 / arctan(sigma d) is unbounded as d -> 0
    d_min: float = 1.0
    k_max: int = 8
    k_max_landmarks: int = 4
    em_iterations: int = 6
    #: m, the widest component a view can cover (the GMM resolution constraint)
    max_std: float = 1.2
    radii: tuple[float, ...] = (0.9, 1.5, 2.2, 3.0)
    #: circles at these shares of the object's range are added to ``radii``
    range_shares: tuple[float, ...] = (0.5, 0.75, 0.9)
    angles: int = 12
    #: "mass": omega_n is the target's belief mass inside the view's effective region;
    #: "component": the GMM component's weight, as eq. 5.6 writes it
    omega: str = "mass"
    #: U_HS in "mass" mode: the landmark term max_j CoOccur(o, o_j) * (o_j's mass in view),
    #: evaluated on the best candidates by U_DS, with this many points per landmark
    hybrid_candidates: int = 32
    hybrid_points: int = 12
    hfov: float = math.radians(60.0)
    #: "seed": omega + alpha / arctan(sigma d_nav) (eq. 5.6); "rate": omega / (view_s + d_nav / v),
    #: the detection probability per second of travel and observation (a greedy search that
    #: empties nearby places before long trips: the seed's additive term barely separates 3 m
    #: from 30 m once omega is a belief mass)
    utility: str = "rate"
    view_s: float = 4.0
    speed: float = 1.0
    #: after each belief update, redraw the target's particles from its exact negative-evidence
    #: posterior on the map grid while no detection anchors it (``SlimFilter.refresh``)
    refresh: bool = True


@dataclass(frozen=True)
class Mixture:
    """GMMs of B objects: ``means`` ``[B, K, 2]``, ``covs`` ``[B, K, 2, 2]``, ``weights`` ``[B, K]``
    (zero for unused components)."""

    means: torch.Tensor
    covs: torch.Tensor
    weights: torch.Tensor


def _log_gauss(x: torch.Tensor, mu: torch.Tensor, cov: torch.Tensor) -> torch.Tensor:
    """log N(x | mu, cov) for x ``[R, M, 2]``, mu ``[R, K, 2]``, cov ``[R, K, 2, 2]`` -> ``[R, M, K]``."""
    a, b, d = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 1]
    det = (a * d - b * b).clamp_min(1e-10)
    dx = x.unsqueeze(2) - mu.unsqueeze(1)  # [R, M, K, 2]
    u, v = dx[..., 0], dx[..., 1]
    q = (d.unsqueeze(1) * u * u - 2 * b.unsqueeze(1) * u * v + a.unsqueeze(1) * v * v) / det.unsqueeze(1)
    return -0.5 * q - 0.5 * det.log().unsqueeze(1) - math.log(2 * math.pi)


def fit_gmms(
    points: torch.Tensor, weights: torch.Tensor, k_max: int = 4, iterations: int = 12, max_std: float | None = None
) -> Mixture:
    """Eq. 5.5 for each of B particle sets (``points`` ``[B, M, 2]``, ``weights`` ``[B, M]``): the
    model of :func:`fit_gmms_reference` (EM for every k in 1..k_max from farthest-point centres,
    the k of the lowest BIC whose components fit in a view) as one compiled kernel
    (:func:`models.search_kernels.em_kernel`, float64)."""
    from models.search_kernels import em_kernel

    mu, cov, pi = em_kernel(points.detach().double().numpy(), weights.detach().double().numpy(), int(k_max),
                            int(iterations), -1.0 if max_std is None else float(max_std))
    a, b, d = (torch.from_numpy(cov[..., i]).float() for i in range(3))
    covs = torch.stack([torch.stack([a, b], -1), torch.stack([b, d], -1)], -2)
    return Mixture(torch.from_numpy(mu).float(), covs, torch.from_numpy(pi).float())


def fit_gmms_reference(
    points: torch.Tensor, weights: torch.Tensor, k_max: int = 4, iterations: int = 12, max_std: float | None = None
) -> Mixture:
    """Eq. 5.5 for each of B particle sets: ``points`` ``[B, M, 2]``, ``weights`` ``[B, M]``.

    Runs EM for every k in 1..k_max at once (farthest-point initialisation, deterministic),
    then keeps per object the k with the lowest BIC = -2 M sum_m w_m log p(x_m) + (6k - 1) log M
    among the k whose components all have a standard deviation <= ``max_std`` (a component
    must fit in what one view covers; k_max when none does).
    """
    b, m, _ = points.shape
    w = weights / weights.sum(1, keepdim=True)
    # farthest-point initial centres [B, k_max, 2], starting from the heaviest particle
    first = w.argmax(1)
    centres = [points[torch.arange(b), first]]
    mind = (points - centres[0].unsqueeze(1)).norm(dim=-1)
    for _ in range(1, k_max):
        nxt = (mind * (w > 0)).argmax(1)
        c = points[torch.arange(b), nxt]
        centres.append(c)
        mind = torch.minimum(mind, (points - c.unsqueeze(1)).norm(dim=-1))
    init = torch.stack(centres, 1)
    runs = b * k_max
    x = points.repeat_interleave(k_max, 0)  # [R, M, 2], run r = object r // k_max, k = r % k_max + 1
    wr = w.repeat_interleave(k_max, 0)  # [R, M]
    mu = init.repeat_interleave(k_max, 0).clone()  # [R, K, 2]
    k_of = torch.arange(k_max).repeat(b) + 1  # [R]
    active = torch.arange(k_max).unsqueeze(0) < k_of.unsqueeze(1)  # [R, K]
    cov = torch.eye(2).expand(runs, k_max, 2, 2) * 0.5
    pi = active.float() / k_of.unsqueeze(1)
    for _ in range(iterations):
        logp = _log_gauss(x, mu, cov) + pi.clamp_min(1e-12).log().unsqueeze(1)
        logp = logp.masked_fill(~active.unsqueeze(1), -1e30)
        resp = torch.softmax(logp, dim=2) * wr.unsqueeze(2)  # [R, M, K]
        nk = resp.sum(1).clamp_min(1e-8)  # [R, K]
        mu = torch.bmm(resp.transpose(1, 2), x) / nk.unsqueeze(-1)  # [R, K, 2]
        # second moments by one batched product: E[x x^T] - mu mu^T (no einsum path search)
        xx = torch.stack([x[..., 0] * x[..., 0], x[..., 0] * x[..., 1], x[..., 1] * x[..., 1]], -1)  # [R, M, 3]
        m2 = torch.bmm(resp.transpose(1, 2), xx) / nk.unsqueeze(-1)  # [R, K, 3]
        a_ = m2[..., 0] - mu[..., 0] ** 2 + 1e-3
        b_ = m2[..., 1] - mu[..., 0] * mu[..., 1]
        d_ = m2[..., 2] - mu[..., 1] ** 2 + 1e-3
        cov = torch.stack([torch.stack([a_, b_], -1), torch.stack([b_, d_], -1)], -2)
        pi = nk * active / (nk * active).sum(1, keepdim=True)
    logp = _log_gauss(x, mu, cov) + pi.clamp_min(1e-12).log().unsqueeze(1)
    logp = logp.masked_fill(~active.unsqueeze(1), -1e30)
    ll = (torch.logsumexp(logp, 2) * wr).sum(1) * m  # [R]
    bic = -2 * ll + (6 * k_of - 1) * math.log(m)
    if max_std is not None:
        # resolution constraint: a component a view cannot cover (std > max_std) disqualifies k
        a_, b_, d_ = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 1]
        top = (a_ + d_) / 2 + torch.sqrt(((a_ - d_) / 2) ** 2 + b_ * b_)  # largest eigenvalue [R, K]
        wide = ((top.sqrt() > max_std) & active & (pi > 0.02)).any(1)
        wide = wide.reshape(b, k_max)
        wide[:, -1] = False
        bic = torch.where(wide.reshape(-1), torch.full_like(bic, float("inf")), bic)
    best = bic.reshape(b, k_max).argmin(1)
    sel = torch.arange(b) * k_max + best
    weights_out = pi[sel] * active[sel]
    return Mixture(mu[sel], cov[sel], weights_out)


@dataclass(frozen=True)
class Views:
    """Candidate view poses: base/camera position ``xy`` ``[C, 2]``, ``yaw`` ``[C]`` (looking at the
    component mean ``target`` ``[C, 2]``), the component ``component`` ``[C]``, its weight ``omega``
    ``[C]`` and the travel distance ``d_nav`` ``[C]``."""

    xy: torch.Tensor
    yaw: torch.Tensor
    target: torch.Tensor
    component: torch.Tensor
    omega: torch.Tensor
    d_nav: torch.Tensor


def view_candidates(
    smap: SearchMap, mixture: Mixture, obj: int, range_m: float, dist_field: torch.Tensor, config: SearchConfig
) -> Views:
    """View poses of 5.5.1 for the components of object ``obj`` in ``mixture`` (feasible ones only)."""
    means = mixture.means[obj]
    omega = mixture.weights[obj]
    comps = torch.nonzero(omega > 1e-4, as_tuple=True)[0]
    # the configured circles inside the range, plus circles at fixed shares of it: a small
    # object's E (1.5 m deep) would otherwise leave one circle of 12 poses around a component
    radii = torch.tensor(sorted({r for r in config.radii if r <= range_m * 0.95}
                                | {round(range_m * f, 3) for f in config.range_shares}))
    ang = torch.arange(config.angles) * (2 * math.pi / config.angles)
    ring = torch.stack(
        [radii.reshape(-1, 1) * torch.cos(ang), radii.reshape(-1, 1) * torch.sin(ang)], dim=-1
    ).reshape(-1, 2)  # [S, 2]
    centre = means[comps]  # [K, 2]
    xy = (centre.unsqueeze(1) + ring.unsqueeze(0)).reshape(-1, 2)  # [K * S, 2]
    comp = comps.repeat_interleave(ring.shape[0])
    tgt = means[comp]
    d = tgt - xy
    yaw = torch.atan2(d[:, 1], d[:, 0])
    ok = smap.free(xy)
    d_nav = smap.lookup(dist_field, xy)
    ok &= torch.isfinite(d_nav)
    sel = torch.nonzero(ok, as_tuple=True)[0]
    if sel.numel():
        rng = torch.full((sel.numel(),), float(range_m))
        seen = visible_pairs(smap, xy[sel], yaw[sel], config.hfov, tgt[sel], rng, diagonal=True)
        sel = sel[seen]
    return Views(xy[sel], yaw[sel], tgt[sel], comp[sel], omega[comp[sel]], d_nav[sel])


def subset(views: Views, keep: torch.Tensor) -> Views:
    """The views at indices ``keep`` ``[K]``."""
    return Views(views.xy[keep], views.yaw[keep], views.target[keep], views.component[keep], views.omega[keep],
                 views.d_nav[keep])


def particle_views(
    smap: SearchMap, particles: torch.Tensor, weights: torch.Tensor, range_m: float, dist_field: torch.Tensor,
    config: SearchConfig, min_weight: float = 0.0,
) -> Views:
    """Views of 5.5.1 aimed at single particles ``[M, 2]`` (the heaviest 24 above ``min_weight``),
    on the same circles as :func:`view_candidates`: the fallback when no component's view sees
    enough of the belief (a belief spread thin, or its components' circles unreachable)."""
    order = torch.argsort(weights, descending=True)[:24]
    order = order[weights[order] > min_weight * 0.5]
    if order.numel() == 0:
        return Views(torch.zeros(0, 2), torch.zeros(0), torch.zeros(0, 2), torch.zeros(0, dtype=torch.long),
                     torch.zeros(0), torch.zeros(0))
    k = order.numel()
    mix = Mixture(particles[order].unsqueeze(0), torch.eye(2).expand(1, k, 2, 2) * 0.01,
                  weights[order].unsqueeze(0) + 1e-3)
    return view_candidates(smap, mix, 0, range_m, dist_field, config)


def lattice_views(smap: SearchMap, range_m: float, dist_field: torch.Tensor, spacing_m: float = 0.2,
                  n_yaw: int = 16) -> Views:
    """Every reachable pose of the navigator's free space on a ``spacing_m`` lattice, ``n_yaw``
    headings each: the last resort before a search stops for "no view" (no reachable pose
    sees enough of the belief), so that stop is decided over all of the free space, not only
    over the 5.5.1 circles around the belief's components and heavy particles."""
    cells = torch.from_numpy(smap.lattice_cells(spacing_m)).float()
    d_cell = smap.lookup(dist_field, cells) if cells.shape[0] else torch.zeros(0)
    keep = torch.isfinite(d_cell)
    cells, d_cell = cells[keep], d_cell[keep]
    yaws = torch.arange(n_yaw) * (2 * math.pi / n_yaw)
    xy = cells.repeat_interleave(n_yaw, 0)
    yaw = yaws.repeat(cells.shape[0])
    tgt = xy + 0.5 * range_m * torch.stack([torch.cos(yaw), torch.sin(yaw)], dim=-1)
    n = xy.shape[0]
    return Views(xy, yaw, tgt, torch.zeros(n, dtype=torch.long), torch.ones(n), d_cell.repeat_interleave(n_yaw))


def visible_pairs(
    smap: SearchMap,
    cams: torch.Tensor,
    yaws: torch.Tensor,
    hfov: float,
    points: torch.Tensor,
    ranges: torch.Tensor,
    diagonal: bool = False,
) -> torch.Tensor:
    """E for many cameras: cams ``[C, 2]``, yaws ``[C]``, points ``[P, 2]``, ranges ``[P]`` -> ``[C, P]``
    (``diagonal``: camera c with point c only -> ``[C]``): :func:`visible_pairs_reference`'s
    model as one compiled kernel (:func:`models.search_kernels.visible_kernel`)."""
    from models.search_kernels import visible_kernel

    if cams.shape[0] == 0 or points.shape[0] == 0:
        return torch.zeros((cams.shape[0],) if diagonal else (cams.shape[0], points.shape[0]), dtype=torch.bool)
    walls = smap.walls.numpy()
    out = visible_kernel(walls, float(smap.origin[0]), float(smap.origin[1]), float(smap.resolution),
                         cams.detach().double().numpy().reshape(-1, 2), yaws.detach().double().numpy().reshape(-1),
                         float(hfov), points.detach().double().numpy().reshape(-1, 2),
                         ranges.detach().double().numpy().reshape(-1), bool(diagonal))
    out = torch.from_numpy(out)
    return out[:, 0] if diagonal else out


def visible_pairs_reference(
    smap: SearchMap,
    cams: torch.Tensor,
    yaws: torch.Tensor,
    hfov: float,
    points: torch.Tensor,
    ranges: torch.Tensor,
    diagonal: bool = False,
) -> torch.Tensor:
    """E for many cameras: cams ``[C, 2]``, yaws ``[C]``, points ``[P, 2]``, ranges ``[P]`` -> ``[C, P]``
    (``diagonal``: camera c with point c only -> ``[C]``)."""
    if diagonal:
        d = points - cams
        rng = ranges
    else:
        d = points.unsqueeze(0) - cams.unsqueeze(1)  # [C, P, 2]
        rng = ranges.unsqueeze(0)
    dist = d.norm(dim=-1)
    bearing = torch.atan2(d[..., 1], d[..., 0])
    yw = yaws if diagonal else yaws.unsqueeze(1)
    off = torch.remainder(bearing - yw + math.pi, 2 * math.pi) - math.pi
    inside = (dist <= rng) & (off.abs() <= hfov / 2)
    if not bool(inside.any()):
        return inside
    steps = int(math.ceil(float(dist[inside].max()) / (smap.resolution * 0.5))) + 1
    t = torch.linspace(0.0, 1.0, steps)
    shrink = 1.0 - 0.2 / dist.clamp_min(0.2)
    base = cams if diagonal else cams.unsqueeze(1).expand_as(d)
    idx = torch.nonzero(inside, as_tuple=True)
    dd, bb, sh = d[idx], base[idx], shrink[idx]
    ray = bb.unsqueeze(1) + (t.reshape(1, -1, 1) * sh.reshape(-1, 1, 1)) * dd.unsqueeze(1)
    r, c, ok = smap.cells(ray)
    blocked = (smap.walls[r, c] & ok).any(1)
    out = inside.clone()
    out[idx] = ~blocked
    return out


def view_mass(
    smap: SearchMap, views: Views, particles: torch.Tensor, weights: torch.Tensor, range_m: float | torch.Tensor,
    hfov: float,
) -> torch.Tensor:
    """The belief mass of one object inside each view's effective region: particles ``[M, 2]``,
    weights ``[M]`` -> ``[C]`` (the probability that the view sees the object, up to P_TP);
    ``range_m`` the depth of E, one for all or ``[M]`` per particle (a particle in a located box:
    the container depth, :meth:`models.slim.SlimFilter.particle_ranges`)."""
    if views.xy.shape[0] == 0:
        return torch.zeros(0)
    if isinstance(range_m, torch.Tensor):
        rng = range_m.to(torch.float32).reshape(-1)
    else:
        rng = torch.full((particles.shape[0],), float(range_m))
    seen = visible_pairs(smap, views.xy, views.yaw, hfov, particles, rng)  # [C, M]
    return (seen.float() * weights.reshape(1, -1)).sum(1)


def with_omega(views: Views, omega: torch.Tensor) -> Views:
    """``views`` with ``omega`` replaced."""
    return Views(views.xy, views.yaw, views.target, views.component, omega, views.d_nav)


def utilities(
    views: Views,
    config: SearchConfig,
    hybrid: bool = False,
    smap: SearchMap | None = None,
    landmark_means: torch.Tensor | None = None,
    landmark_weights: torch.Tensor | None = None,
    landmark_ranges: torch.Tensor | None = None,
    cooccur: torch.Tensor | None = None,
) -> torch.Tensor:
    """U_DS (eq. 5.6) or U_HS (5.5.2.2) of every candidate -> ``[C]``.

    U_DS = omega_n + alpha / arctan(sigma d_nav);
    U_HS = U_DS + beta max_{j,n} CoOccur(o, o_j) omega_n^j I_n^j, with I_n^j = 1 when landmark j's
    n-th component mean (``landmark_means`` ``[L, K, 2]``, ``landmark_weights`` ``[L, K]``) lies in
    the effective region of the view (range ``landmark_ranges`` ``[L]``), CoOccur ``[L]`` =
    1 - B(R_target,j = Disjoint).
    """
    d = views.d_nav.clamp_min(config.d_min)
    if config.utility == "rate":
        u = views.omega / (config.view_s + views.d_nav.clamp_min(0.0) / config.speed)
    else:
        u = views.omega + config.alpha / torch.atan(config.sigma * d)
    if not hybrid or landmark_means is None or views.xy.shape[0] == 0 or landmark_means.numel() == 0:
        return u
    assert smap is not None and landmark_weights is not None and landmark_ranges is not None and cooccur is not None
    n_l, k, _ = landmark_means.shape
    pts = landmark_means.reshape(-1, 2)
    rng = landmark_ranges.repeat_interleave(k)
    seen = visible_pairs(smap, views.xy, views.yaw, config.hfov, pts, rng)  # [C, L * K]
    score = (cooccur.reshape(-1, 1) * landmark_weights).reshape(1, -1) * seen.float()
    bonus = config.beta * score.max(1).values
    if config.utility == "rate":
        bonus = bonus / (config.view_s + views.d_nav.clamp_min(0.0) / config.speed)
    return u + bonus
