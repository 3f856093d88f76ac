"""Compiled kernels of view selection (seed 5.5), for :mod:`models.search_views` and :mod:`models.search_map`.

View selection runs once per view and its arrays are small (100 particles, a few hundred
candidate poses), so eager torch spends most of its time dispatching ~100 tiny operations;
these numba kernels do the same arithmetic in one call each:

- :func:`grid_dijkstra`: d_nav of 5.5.2 (eq. 5.6's navigation distance), the shortest
  8-connected travel on the navigator's free-space grid, bounded by a limit (the graph of
  :func:`models.search_map._graph_of`: an edge between two free cells, a diagonal only where
  both side cells are free; what ``scipy.sparse.csgraph.dijkstra(..., limit=)`` returns on it);
  :func:`far_fill` puts the straight-line distance beyond the limit;
- :func:`visible_kernel`: the effective observation region E of eq. 5.2 for camera x point
  pairs (range, field of view, no wall cell on the sampled ray), the ray sampled as
  :func:`models.search_views.visible_pairs_reference` samples it;
- :func:`em_kernel`: the weighted EM of eq. 5.5 for k = 1..k_max components at once, with
  the farthest-point initialisation and BIC of :func:`models.search_views.fit_gmms`.

``cache=True``: the machine code is kept beside this file (or in ``NUMBA_CACHE_DIR``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _push(hk, hv, n, key, val):  # noqa: ANN001, ANN202
    """Binary min-heap insert (keys ``hk``, values ``hv``, size ``n``) -> new size."""
    i = n
    hk[i] = key
    hv[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return n + 1


@njit(cache=True)
def _pop(hk, hv, n):  # noqa: ANN001, ANN202
    """Remove the heap's minimum -> (key, value, new size)."""
    key, val = hk[0], hv[0]
    n -= 1
    hk[0], hv[0] = hk[n], hv[n]
    i = 0
    while True:
        a, b, s = 2 * i + 1, 2 * i + 2, i
        if a < n and hk[a] < hk[s]:
            s = a
        if b < n and hk[b] < hk[s]:
            s = b
        if s == i:
            break
        hk[s], hk[i] = hk[i], hk[s]
        hv[s], hv[i] = hv[i], hv[s]
        i = s
    return key, val, n


@njit(cache=True)
def grid_dijkstra(free, resolution, r0, c0, limit, corner_cutting):  # noqa: ANN001, ANN201
    """Shortest 8-connected travel ``[H, W]`` (float64, inf beyond ``limit`` or unreachable)
    from cell (r0, c0) over the cells ``free`` ``[H, W]`` bool (edges only between free cells;
    without ``corner_cutting`` a diagonal step needs both side cells free)."""
    h, w = free.shape
    dist = np.full((h, w), np.inf)
    dist[r0, c0] = 0.0
    if not free[r0, c0]:
        return dist
    cap = 8 * h * w + 1  # each cell is pushed at most once per neighbour
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    n = _push(hk, hv, 0, 0.0, r0 * w + c0)
    done = np.zeros((h, w), dtype=np.bool_)
    diag = resolution * math.sqrt(2.0)
    while n > 0:
        d, v, n = _pop(hk, hv, n)
        r, c = v // w, v % w
        if done[r, c]:
            continue
        done[r, c] = True
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if rr < 0 or rr >= h or cc < 0 or cc >= w or not free[rr, cc] or done[rr, cc]:
                    continue
                step = resolution
                if dr != 0 and dc != 0:
                    if not corner_cutting and not (free[r + dr, c] and free[r, c + dc]):
                        continue
                    step = diag
                nd = d + step
                if nd <= limit and nd < dist[rr, cc]:
                    dist[rr, cc] = nd
                    n = _push(hk, hv, n, nd, rr * w + cc)
    return dist


@njit(cache=True)
def far_fill(dist, labels, label, origin_x, origin_y, resolution, sx, sy, floor):  # noqa: ANN001, ANN201
    """Beyond a bounded search (``dist`` inf): the straight-line distance from (sx, sy), at
    least ``floor``, for the cells of the start's connected free region (``labels == label``)."""
    h, w = dist.shape
    if label <= 0:
        return dist
    for r in range(h):
        y = origin_y + resolution * (r + 0.5) - sy
        for c in range(w):
            if labels[r, c] == label and dist[r, c] == np.inf:
                x = origin_x + resolution * (c + 0.5) - sx
                dist[r, c] = max(math.sqrt(x * x + y * y), floor)
    return dist


@njit(cache=True)
def visible_kernel(walls, origin_x, origin_y, resolution, cams, yaws, hfov, points, ranges, diagonal):  # noqa: ANN001, ANN201, PLR0913
    """E of eq. 5.2: ``[C, P]`` (``diagonal``: ``[C]``, camera c with point c) bool. A pair is
    seen when the point lies within its range and half the field of view of the camera's yaw
    and no wall cell lies on the ray (sampled at ``steps`` points from the camera to 0.2 m short
    of the point, ``steps`` set by the longest ray in E, as the torch reference does)."""
    nc = cams.shape[0]
    npt = points.shape[0]
    h, w = walls.shape
    cols = 1 if diagonal else npt
    out = np.zeros((nc, cols), dtype=np.bool_)
    dist = np.zeros((nc, cols))
    longest = 0.0
    for i in range(nc):
        for j in range(cols):
            p = i if diagonal else j
            dx = points[p, 0] - cams[i, 0]
            dy = points[p, 1] - cams[i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            off = (math.atan2(dy, dx) - yaws[i] + math.pi) % TWO_PI - math.pi
            if d <= ranges[p] and abs(off) <= hfov / 2:
                out[i, j] = True
                dist[i, j] = d
                longest = max(longest, d)
    if not out.any():
        return out
    steps = int(math.ceil(longest / (resolution * 0.5))) + 1
    for i in range(nc):
        for j in range(cols):
            if not out[i, j]:
                continue
            p = i if diagonal else j
            dx = points[p, 0] - cams[i, 0]
            dy = points[p, 1] - cams[i, 1]
            sh = 1.0 - 0.2 / max(dist[i, j], 0.2)
            for s in range(steps):
                t = (s / (steps - 1) if steps > 1 else 0.0) * sh
                x = cams[i, 0] + t * dx
                y = cams[i, 1] + t * dy
                c = math.floor((x - origin_x) / resolution)
                r = math.floor((y - origin_y) / resolution)
                if 0 <= r < h and 0 <= c < w and walls[int(r), int(c)]:
                    out[i, j] = False
                    break
    return out


@njit(cache=True)
def _logn(x, y, mx, my, a, b, d):  # noqa: ANN001, ANN202
    det = max(a * d - b * b, 1e-10)
    u, v = x - mx, y - my
    q = (d * u * u - 2 * b * u * v + a * v * v) / det
    return -0.5 * q - 0.5 * math.log(det) - math.log(TWO_PI)


@njit(cache=True)
def em_kernel(points, weights, k_max, iterations, max_std):  # noqa: ANN001, ANN201, C901, PLR0912, PLR0915
    """Eq. 5.5 for B particle sets ``points`` ``[B, M, 2]``, ``weights`` ``[B, M]`` (normalised
    here): EM for every k in 1..k_max from farthest-point centres, then per set the k of the
    lowest BIC among those whose components (weight > 0.02) all have a standard deviation
    <= ``max_std`` (< 0: no constraint). -> means ``[B, K, 2]``, covs ``[B, K, 3]`` (a, b, d),
    weights ``[B, K]``."""
    nb, m, _ = points.shape
    mu_out = np.zeros((nb, k_max, 2))
    cov_out = np.zeros((nb, k_max, 3))
    pi_out = np.zeros((nb, k_max))
    logp = np.zeros((m, k_max))
    resp = np.zeros((m, k_max))
    for ob in range(nb):
        x = points[ob]
        tot = 0.0
        for i in range(m):
            tot += weights[ob, i]
        w = weights[ob] / tot
        # farthest-point initial centres, from the heaviest particle
        init = np.zeros((k_max, 2))
        first = 0
        for i in range(m):
            if w[i] > w[first]:
                first = i
        init[0, 0], init[0, 1] = x[first, 0], x[first, 1]
        mind = np.empty(m)
        for i in range(m):
            mind[i] = math.hypot(x[i, 0] - init[0, 0], x[i, 1] - init[0, 1])
        for k in range(1, k_max):
            nxt, best = 0, -1.0
            for i in range(m):
                v = mind[i] if w[i] > 0 else 0.0
                if v > best:
                    best, nxt = v, i
            init[k, 0], init[k, 1] = x[nxt, 0], x[nxt, 1]
            for i in range(m):
                mind[i] = min(mind[i], math.hypot(x[i, 0] - init[k, 0], x[i, 1] - init[k, 1]))
        best_bic = np.inf
        fb_mu, fb_cov, fb_pi = np.zeros((k_max, 2)), np.zeros((k_max, 3)), np.zeros(k_max)
        for kk in range(1, k_max + 1):
            mu = init[:kk].copy()
            cov = np.zeros((kk, 3))
            for k in range(kk):
                cov[k, 0], cov[k, 1], cov[k, 2] = 0.5, 0.0, 0.5
            pi = np.full(kk, 1.0 / kk)
            for _ in range(iterations + 1):
                for i in range(m):
                    top = -np.inf
                    for k in range(kk):
                        lp = _logn(x[i, 0], x[i, 1], mu[k, 0], mu[k, 1], cov[k, 0], cov[k, 1], cov[k, 2]) \
                            + math.log(max(pi[k], 1e-12))
                        logp[i, k] = lp
                        top = max(top, lp)
                    s = 0.0
                    for k in range(kk):
                        s += math.exp(logp[i, k] - top)
                    lse = top + math.log(s)
                    for k in range(kk):
                        resp[i, k] = math.exp(logp[i, k] - lse) * w[i]
                    logp[i, 0] = lse  # keep the log-likelihood of the last pass
                if _ == iterations:
                    break
                nk_sum = 0.0
                for k in range(kk):
                    nk, sx, sy, sxx, sxy, syy = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
                    for i in range(m):
                        r = resp[i, k]
                        nk += r
                        sx += r * x[i, 0]
                        sy += r * x[i, 1]
                        sxx += r * x[i, 0] * x[i, 0]
                        sxy += r * x[i, 0] * x[i, 1]
                        syy += r * x[i, 1] * x[i, 1]
                    nk = max(nk, 1e-8)
                    mu[k, 0], mu[k, 1] = sx / nk, sy / nk
                    cov[k, 0] = sxx / nk - mu[k, 0] ** 2 + 1e-3
                    cov[k, 1] = sxy / nk - mu[k, 0] * mu[k, 1]
                    cov[k, 2] = syy / nk - mu[k, 1] ** 2 + 1e-3
                    pi[k] = nk
                    nk_sum += nk
                for k in range(kk):
                    pi[k] /= nk_sum
            ll = 0.0
            for i in range(m):
                ll += logp[i, 0] * w[i]
            bic = -2.0 * ll * m + (6 * kk - 1) * math.log(m)
            wide = False
            if max_std >= 0 and kk < k_max:
                for k in range(kk):
                    a, b, d = cov[k, 0], cov[k, 1], cov[k, 2]
                    top = (a + d) / 2 + math.sqrt(((a - d) / 2) ** 2 + b * b)
                    if math.sqrt(max(top, 0.0)) > max_std and pi[k] > 0.02:
                        wide = True
            if not wide and bic < best_bic:
                best_bic = bic
                fb_mu[:] = 0.0
                fb_cov[:] = 0.0
                fb_pi[:] = 0.0
                fb_mu[:kk] = mu
                fb_cov[:kk] = cov
                fb_pi[:kk] = pi
        mu_out[ob] = fb_mu
        cov_out[ob] = fb_cov
        pi_out[ob] = fb_pi
    return mu_out, cov_out, pi_out


def warm() -> None:
    """Load (or, after an install, compile) every kernel once on tiny inputs, so that a
    search's first view selection is timed as the others are."""
    free = np.ones((3, 3), dtype=np.bool_)
    dist = grid_dijkstra(free, 0.1, 1, 1, 1.0, False)
    far_fill(dist, np.ones((3, 3), dtype=np.int32), 1, 0.0, 0.0, 0.1, 0.0, 0.0, 1.0)
    one = np.zeros((1, 2))
    visible_kernel(np.zeros((3, 3), dtype=np.bool_), 0.0, 0.0, 0.1, one, np.zeros(1), 1.0, one + 0.1, np.ones(1), False)
    em_kernel(np.zeros((1, 4, 2)), np.ones((1, 4)), 2, 1, 1.0)
