"""The SLiM belief update (seed 5.4, Algorithm 2) as one compiled kernel (numba), for :mod:`models.slim`.

The same model as :meth:`models.slim.SlimFilter._step_reference` (the batched torch step), with
the same draws in the same order (one ``torch.rand`` per step, :class:`models.slim_sampling.Draws`'
layout), so a seed gives the same belief: systematic resampling, the random walk phi_p, the
reinvigoration from rooms and related objects (5.4.1), the greedy association, the proposals
inside unexplained detections, the measurement potential of eq. 5.2 (P_TP / P_FP inside an
associated detection, P_FN / P_TN inside / outside E, E from the pose's depth profile), the
context potential of eq. 5.3 as the change since the last step, the release of refuted anchors
(the pose's depth profile and the view memory raster: :mod:`models.slim_fused_views`). Eager torch spends 15-35 us of dispatch on each of the ~300 small
operations of a step; here a step is one kernel call over the same arrays (float32 state,
float64 arithmetic, cumulative sums accumulated in float64 as torch's CPU cumsum does).

The hot loops run without libm calls, in SIMD lanes (:mod:`models.slim_fused_math`: the Box-Muller
normals, the weights' exponentials, the context change of eq. 5.3 in float32) and branch-free
(the resampling walk, the measurement potentials of eq. 5.2).

``cache=True``: the machine code is kept beside this file (or in ``NUMBA_CACHE_DIR``), so only
the first process after an install pays the compilation (some 10-30 s on a loaded 2-core machine).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from models.slim_fused_math import _context_change, _normalise, normals

TWO_PI = 2.0 * math.pi
#: sha256 of models/slim_fused_math.py, whose kernels this file's cached machine code inlines: numba
#: keys the cache on this file's source only, so an edit there must change this line to recompile
#: the step (tests/test_slim_fused_beliefs.py checks that it matches)
MATH_SHA256 = "f1895d64c93703b1fca2776a80f93fca180b7e55c3b398f4b2448562d2f78322"


@njit(cache=True)
def _ss(cdf, x):  # noqa: ANN001, ANN202
    """torch.searchsorted (left): the first i with cdf[i] >= x (len(cdf) when none)."""
    lo, hi = 0, cdf.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if cdf[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _cumsum(row, out):  # noqa: ANN001, ANN202
    acc = 0.0
    for i in range(row.shape[0]):
        acc += row[i]
        out[i] = np.float32(acc)


@njit(cache=True)
def _cell(x, y, org_x, org_y, res, w, h):  # noqa: ANN001, ANN202
    """Flat index of the cell of (x, y) in the grid padded by one cell (clipped to the padding)."""
    cx = min(max(math.floor((x - org_x) / res), -1.0), float(w))
    cy = min(max(math.floor((y - org_y) / res), -1.0), float(h))
    return int(cx) + int(cy) * (w + 2) + (w + 3)


@njit(cache=True)
def _wrap(a):  # noqa: ANN001, ANN202
    """a into [-pi, pi) (remainder(a + pi, 2 pi) - pi)."""
    r = (a + math.pi) % TWO_PI
    return r - math.pi


@njit(cache=True, fastmath=True)
def localised_kernel(parts, w, pinned, anchored, held, spread2):  # noqa: ANN001, ANN201
    """:meth:`SlimFilter.localised`: pinned, or anchored with one mode (the weight within the spread
    of a particle) of at least 0.6 (0.3 while ``held``) -> bool ``[N]``; only the anchored, not
    pinned objects need the modes, and a mode of 0.6 settles it."""
    n, m = w.shape
    on = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if pinned[i]:
            on[i] = True
            continue
        if not anchored[i]:
            continue
        best = 0.0
        for a in range(m):
            s = 0.0
            ax, ay = parts[i, a, 0], parts[i, a, 1]
            for b in range(m):
                dx, dy = parts[i, b, 0] - ax, parts[i, b, 1] - ay
                s += w[i, b] if dx * dx + dy * dy <= spread2 else 0.0
            best = max(best, s)
            if best >= 0.6:
                break
        on[i] = best >= 0.6 or (held[i] and best >= 0.3)
    return on


@njit(cache=True)
def _seen(lx, ly, prof, scale, bins, lim):  # noqa: ANN001, ANN202
    """E of eq. 5.2 for a point in the camera frame (:meth:`ViewBank.seen`); ``lim`` = range - 0.2."""
    c = (ly / max(lx, 1e-6)) * scale + (bins / 2 + 1)
    col = int(min(max(c, 0.0), float(bins + 1))) if lx > 0.0 else 0  # behind the camera: the padding
    return min(prof[col], lim) > math.sqrt(lx * lx + ly * ly) - 0.2


@njit(cache=True)
def _representatives(parts, w, c, reps, rw):  # noqa: ANN001, ANN202
    """``c`` representatives of each belief (systematic, weight 1 / c) -> ``reps`` ``[N, c, 2]``,
    ``rw`` ``[N, c]``; all particles as they are when ``c >= M``."""
    n, m, _ = parts.shape
    if c >= m:
        reps[:] = parts
        rw[:] = w
        return
    cdf = np.empty(m, dtype=np.float32)
    for i in range(n):
        _cumsum(w[i], cdf)
        j = 0  # the positions rise with q: torch.searchsorted (left) as one merge over the cdf
        for q in range(c):
            x = np.float32((q + 0.5) / c) * cdf[m - 1]
            while j < m and cdf[j] < x:
                j += 1
            idx = min(j, m - 1)
            reps[i, q, 0], reps[i, q, 1] = parts[i, idx, 0], parts[i, idx, 1]
            rw[i, q] = np.float32(1.0 / c)


@njit(cache=True)
def step_kernel(prev, prev_w, u, z, k, n_rel, k_det, on, held, pinned, anchored, evidence, move,  # noqa: ANN001, ANN201, C901, PLR0912, PLR0913, PLR0915
                room_pad, grid, cell_cdf, cooccur, edges, rel_norm, box_half, gauss, ei, ej, table,
                ctx_reps, ctx_rep_w, n_ctx, obj_range, cls_index, cam, frame, prof, det_cls, det, raster, range_row,
                view_count, par, inbox, hides, out_parts, out_w, out_reps, out_rep_w, out_in_view):
    """One step from ``prev`` ``[N, M, 2]`` / ``prev_w`` ``[N, M]`` with the step's uniforms ``u`` and
    normals ``z`` (consumed as the reference does). ``grid`` = (origin x, y, resolution, W, H);
    ``cam`` = (x, y, yaw, hfov, scale); ``det`` ``[D, 3]`` (lo, hi, range or -1), ``det_cls`` ``[D]``
    (-1: untracked class); ``par`` the config's numbers (see :func:`models.slim_step.params`);
    ``inbox`` ``[padded cells]`` the cells of located open containers, ``hides`` ``[N]`` the objects
    that may lie inside one (their particles there: E and the view memory to the container depth).

    Writes the particles, weights, the new representatives and their weights and the share of
    each belief in E into the ``out_*`` arrays (``anchored``, ``evidence`` in place); returns the
    number of associated pairs.
    """
    n, m = prev_w.shape
    log_tp, log_fp, log_fn, log_tn = par[0], par[1], par[2], par[3]
    gain, cap, margin, rtol, det_prop = par[4], par[5], par[6], par[7], par[8]
    free_log, low_log, view_memory, use_low = par[9], par[10], par[11] > 0.5, par[12] > 0.5
    box_lim, box_row = np.float32(par[14]) - np.float32(0.2), int(par[15])
    org_x, org_y, res, w, h = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    cx, cy, yaw, scale = cam[0], cam[1], cam[2], cam[4]
    cs, sn = math.cos(yaw), math.sin(yaw)
    bins = prof.shape[0] - 2
    # 1. systematic resampling, 4. the random walk (a step off the rooms stays put)
    parts = out_parts
    cdf = np.empty(m, dtype=np.float32)
    pick = np.empty(m, dtype=np.int64)
    for i in range(n):
        _cumsum(prev_w[i], cdf)
        step = np.float32(cdf[m - 1] / np.float32(m))
        j = 0  # the positions rise with a: torch.searchsorted (left) as one merge over the cdf
        for a in range(m):
            x = (np.float32(a) + u[i]) * step
            while j < m and cdf[j] < x:
                j += 1
            pick[a] = min(j, m - 1)
        mv = move[i]
        for a in range(m):  # branch-free: the walk, its cell and the choice in SIMD lanes
            px, py = prev[i, pick[a], 0], prev[i, pick[a], 1]
            wx = px + z[2 * (i * m + a)] * mv
            wy = py + z[2 * (i * m + a) + 1] * mv
            ok = room_pad[_cell(wx, wy, org_x, org_y, res, w, h)] >= 0
            parts[i, a, 0], parts[i, a, 1] = (wx if ok else px), (wy if ok else py)
    at = n
    fresh_log = np.zeros((n, m), dtype=np.float32)
    if k > 0:
        # reinvigoration (5.4.1): room samples [N, k], the first n_rel replaced around related objects
        fresh = np.empty((n, k, 2), dtype=np.float32)
        nc = cell_cdf.shape[1]
        for i in range(n):
            for q in range(k):
                b = at + (i * k + q) * 3
                idx = min(_ss(cell_cdf[i], u[b]), nc - 1)
                fresh[i, q, 0] = org_x + res * ((idx % w) + 0.5) + (u[b + 1] - 0.5) * res
                fresh[i, q, 1] = org_y + res * ((idx // w) + 0.5) + (u[b + 2] - 0.5) * res
        at += n * k * 3
        zr = 2 * n * m
        joint = np.empty(6 * n, dtype=np.float32)
        wcdf = np.empty(m, dtype=np.float32)
        for i in range(n):
            has = False
            for j in range(n):
                if edges[i, j] and on[j] and cooccur[i, j] != 0.0:
                    has = True
            acc = 0.0
            for j in range(n):
                co = cooccur[i, j] if (edges[i, j] and on[j]) else 0.0
                base = co if has else co + 1.0
                for r in range(6):
                    acc += np.float32(base * rel_norm[i, j, r])
                    joint[j * 6 + r] = np.float32(acc)
            if not has:
                continue
            for q in range(n_rel):
                b = at + (i * n_rel + q) * 4
                jr = min(_ss(joint, u[b] * joint[6 * n - 1]), 6 * n - 1)
                j = jr // 6
                _cumsum(prev_w[j], wcdf)
                li = min(_ss(wcdf, u[b + 1] * wcdf[m - 1]), m - 1)
                e = i * 6 * n + jr
                zq = zr + 2 * (i * n_rel + q)
                fresh[i, q, 0] = prev[j, li, 0] + (u[b + 2] * 2 - 1) * box_half[e, 0] + z[zq] * gauss[e]
                fresh[i, q, 1] = prev[j, li, 1] + (u[b + 3] * 2 - 1) * box_half[e, 1] + z[zq + 1] * gauss[e]
        at += n * n_rel * 4
        slot = np.argsort(u[at:at + m])[:k]
        at += m
        for i in range(n):
            for q in range(k):
                if pinned[i]:
                    fresh[i, q, 0], fresh[i, q, 1] = parts[i, slot[q], 0], parts[i, slot[q], 1]
                parts[i, slot[q], 0], parts[i, slot[q], 1] = fresh[i, q, 0], fresh[i, q, 1]
                lg = 0.0
                if view_memory and view_count > 0 and not (on[i] or pinned[i]):
                    cell = _cell(fresh[i, q, 0], fresh[i, q, 1], org_x, org_y, res, w, h)
                    row = box_row if hides[i] and inbox[cell] else range_row[i]
                    lg = raster[row].ravel()[cell] * free_log
                if use_low and on[i] and not pinned[i]:
                    lg += low_log
                fresh_log[i, slot[q]] = lg
    else:
        at += m
    # association (greedy by the mass inside each box); the match table [D, N, M]
    nd = det.shape[0]
    match = np.zeros((nd, n, m), dtype=np.bool_)
    pairs_i = np.full(nd, -1, dtype=np.int64)
    pairs_d = np.full(nd, -1, dtype=np.int64)
    n_pairs = _associate(parts, det, det_cls, cls_index, on, par[13], cx, cy, margin, rtol, match, pairs_i, pairs_d)
    if n_pairs > 0:
        moved = False
        for p in range(n_pairs):
            i, d = pairs_i[p], pairs_d[p]
            anchored[i] = True
            evidence[i] = min(evidence[i] + gain, cap * gain)
            frac = match[d, i].sum() / m
            if pinned[i] or frac >= det_prop:
                continue
            ud = u[at + d * (m + 2 * k_det):at + (d + 1) * (m + 2 * k_det)]
            slot_d = np.argsort(ud[:m])[:k_det]
            lo, rng = det[d, 0], det[d, 2]
            span = _wrap(det[d, 1] - lo)
            for q in range(k_det):
                u0, u1 = ud[m + 2 * q], ud[m + 2 * q + 1]
                bear = lo + span * u0
                dist = rng + rtol * 0.8 * (2 * u1 - 1) if rng >= 0 else 0.3 + (obj_range[i] - 0.3) * u1
                parts[i, slot_d[q], 0] = cx + dist * math.cos(bear)
                parts[i, slot_d[q], 1] = cy + dist * math.sin(bear)
            moved = True
        if moved:
            _match_all(parts, det, cx, cy, margin, rtol, match)
    # 5-6. weights: context (eq. 5.3) as the change since the last step, measurement (eq. 5.2)
    reps, rep_w = out_reps, out_rep_w
    _representatives(prev, prev_w, n_ctx, reps, rep_w)
    logw = fresh_log
    _context_change(parts, on, held, reps, rep_w, ctx_reps, ctx_rep_w, ei, ej, table, logw)
    in_view = out_in_view
    paired = np.full(n, -1, dtype=np.int64)
    for p in range(n_pairs):
        paired[pairs_i[p]] = pairs_d[p]
    cells = np.empty(m, dtype=np.int64)
    vis = np.zeros(m, dtype=np.bool_)
    for i in range(n):  # per object: the cells, E, then the potentials (each loop branch-free)
        for a in range(m):
            cells[a] = _cell(parts[i, a, 0], parts[i, a, 1], org_x, org_y, res, w, h)
        seen = 0
        if frame:
            lim0 = obj_range[i] - np.float32(0.2)
            box_i = min(lim0, box_lim) if hides[i] else lim0
            for a in range(m):
                dx, dy = parts[i, a, 0] - cx, parts[i, a, 1] - cy
                lim = box_i if inbox[cells[a]] else lim0
                vis[a] = _seen(dx * cs + dy * sn, -dx * sn + dy * cs, prof, scale, bins, lim)
            for a in range(m):
                seen += vis[a]
        d = paired[i]
        for a in range(m):
            if d >= 0:
                lg = log_tp if match[d, i, a] else log_fp
            else:
                lg = log_fn if (frame and vis[a]) else log_tn
            lg = lg - 20.0 if room_pad[cells[a]] < 0 else lg  # objects are inside rooms
            logw[i, a] += lg
        in_view[i] = seen / m
    if frame:  # negative evidence against anchors no detection confirmed
        for i in range(n):
            if not anchored[i] or paired[i] >= 0 or pinned[i]:
                continue
            if in_view[i] >= 0.5:
                evidence[i] = evidence[i] + in_view[i] * (log_fn - log_tn)
                if evidence[i] <= 0:
                    anchored[i] = False
            if not on[i]:
                anchored[i] = False
                evidence[i] = 0.0
    _normalise(logw, out_w)
    return n_pairs


@njit(cache=True)
def _match_all(parts, det, cx, cy, margin, rtol, match):  # noqa: ANN001, ANN202
    """``pi(o) in z`` of eq. 5.2 for every particle and detection -> ``match`` ``[D, N, M]``: the bearing
    within half the box's span (+ margin) of its middle, tested as the angle to the middle's unit
    vector (cos >= cos(half), no atan2 per particle; the frame's rotation cancels), and the range."""
    n, m, _ = parts.shape
    for d in range(det.shape[0]):
        lo, rng = det[d, 0], det[d, 2]
        span = _wrap(det[d, 1] - lo)
        mid = lo + span / 2
        half = abs(span) / 2 + margin
        ux, uy, ch = math.cos(mid), math.sin(mid), math.cos(min(half, math.pi))
        for i in range(n):
            for a in range(m):
                dx, dy = parts[i, a, 0] - cx, parts[i, a, 1] - cy
                r = math.sqrt(dx * dx + dy * dy)
                ok = half >= math.pi or dx * ux + dy * uy >= r * ch
                if ok and rng >= 0:
                    ok = abs(r - rng) <= rtol
                match[d, i, a] = ok


@njit(cache=True)
def _associate(parts, det, det_cls, cls_index, on, gate, cx, cy, margin, rtol, match, pairs_i, pairs_d):  # noqa: ANN001, ANN202, PLR0913
    """Greedy data association (:meth:`SlimFilter.associate`, equal weights): the detection with the
    highest score first takes its best free object of its class; an object localised elsewhere
    (``on``) with less than ``gate`` of its particles in the box is no candidate. Returns the pair count."""
    nd, n, m = match.shape
    if nd == 0 or det_cls.max() < 0:
        return 0
    _match_all(parts, det, cx, cy, margin, rtol, match)
    score = np.zeros((nd, n))
    ok = np.zeros((nd, n), dtype=np.bool_)
    for d in range(nd):
        for i in range(n):
            frac = np.float32(match[d, i].sum()) / np.float32(m)
            ok[d, i] = det_cls[d] == cls_index[i] and not (gate > 0.0 and on[i] and frac < gate)
            if ok[d, i]:
                score[d, i] = frac + 1e-3
    best = np.zeros(nd)
    for d in range(nd):
        best[d] = score[d].max()
    order = np.argsort(-best, kind="mergesort")  # stable: ties keep the detections' order
    taken = np.zeros(n, dtype=np.bool_)
    np_ = 0
    for d in order:
        pick, top = -1, -1.0
        for i in range(n):
            if ok[d, i] and not taken[i] and score[d, i] > top:
                pick, top = i, score[d, i]
        if pick >= 0:
            taken[pick] = True
            pairs_i[np_], pairs_d[np_] = pick, d
            np_ += 1
    return np_


@njit(cache=True)
def full_step(prev, prev_w, buf, n_uniform, n_normal, k, n_rel, k_det, held, pinned, anchored, evidence,  # noqa: ANN001, ANN201, PLR0913
              spread2, move, room_pad, grid, cell_cdf, cooccur, edges, rel_norm, box_half, gauss, ei, ej, table,
              ctx_reps, ctx_rep_w, n_ctx, obj_range, cls_index, cam, frame, prof, det_cls, det, raster, range_row,
              view_count, par, inbox, hides, out_parts, out_w, out_reps, out_rep_w, out_in_view, out_on):
    """The whole step in one call: localisation, normals and :func:`step_kernel`, given the pose's
    depth profile ``prof`` (:func:`models.slim_fused_views.view_profile`). Writes :func:`step_kernel`'s
    arrays into the ``out_*`` arrays (boxing returned arrays costs more than the caller's
    ``np.empty``); ``anchored`` and ``evidence`` are updated in place."""
    on = localised_kernel(prev, prev_w, pinned, anchored, held, spread2)
    z = normals(buf, n_uniform, n_normal)
    step_kernel(prev, prev_w, buf[:n_uniform], z, k, n_rel, k_det, on, held, pinned, anchored, evidence, move,
                room_pad, grid, cell_cdf, cooccur, edges, rel_norm, box_half, gauss, ei, ej, table, ctx_reps,
                ctx_rep_w, n_ctx, obj_range, cls_index, cam, frame, prof, det_cls, det, raster, range_row,
                view_count, par, inbox, hides, out_parts, out_w, out_reps, out_rep_w, out_in_view)
    out_on[:] = on
