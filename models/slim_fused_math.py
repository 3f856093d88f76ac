"""The math of the compiled SLiM step (:mod:`models.slim_fused`, seed 5.4, Algorithm 2) without libm
calls in the hot loops, so that each loop runs in SIMD lanes: the logarithm and cosine of the
Box-Muller normals, the exponentials of the weights (step 6) and of the Proximity potential, and the
context potential of eq. 5.3 as the change since the last step, summed in float32.

:mod:`models.slim_fused` inlines these kernels into its cached machine code, which numba keys on
that file's source only: an edit here must update ``MATH_SHA256`` there (a test checks it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True)
def _log_unit(v):  # noqa: ANN001, ANN202
    """log v for positive normal v (float64, no libm call: vectorisable over an array): v = m 2^e, m in
    [sqrt(1/2), sqrt(2)), log m = 2 atanh(s), s = (m - 1) / (m + 1) in [-0.172, 0.172], by its series
    to s^15 (error < 2e-14)."""
    bits = v.view(np.int64)
    n = v.shape[0]
    out = np.empty(n)
    mb = np.empty(n, dtype=np.int64)
    ex = np.empty(n)
    for q in range(n):
        b = bits[q]
        e = (b >> 52) - 1023
        mb[q] = (b & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000
        ex[q] = e
    mant = mb.view(np.float64)
    for q in range(n):
        m, e = mant[q], ex[q]
        big = m > 1.4142135623730951
        m = m * 0.5 if big else m
        e = e + 1.0 if big else e
        s = (m - 1.0) / (m + 1.0)
        s2 = s * s
        p = 1.0 + s2 * (1.0 / 3 + s2 * (1.0 / 5 + s2 * (1.0 / 7 + s2 * (1.0 / 9 + s2 * (1.0 / 11 + s2 * (1.0 / 13 + s2 * (1.0 / 15)))))))
        out[q] = e * 0.6931471805599453 + 2.0 * s * p
    return out


@njit(cache=True, fastmath=True)
def _cos_turn(a):  # noqa: ANN001, ANN202
    """cos a for a in [0, 2 pi] (float64, no libm call): -cos(a - pi), the cosine of a quarter of that by
    its Taylor series to degree 12 (error < 1e-12), then cos 2t = 2 cos^2 t - 1 twice."""
    t = (a - math.pi) * 0.25
    t2 = t * t
    c = 1.0 - t2 * (1.0 / 2 - t2 * (1.0 / 24 - t2 * (1.0 / 720 - t2 * (1.0 / 40320 - t2 * (
        1.0 / 3628800 - t2 * (1.0 / 479001600))))))
    c = 2.0 * c * c - 1.0
    return 1.0 - 2.0 * c * c


@njit(cache=True, fastmath=True)
def normals(buf, n_uniform, n_normal):  # noqa: ANN001, ANN201
    """The step's standard normals from the tail of its one draw (Box-Muller, as :class:`Draws`):
    r = sqrt(-2 log(1 - u1)), angle 2 pi u2 (the float32 product, as torch), sin from cos and the
    half turn; the logs and cosines as polynomials (:func:`_log_unit`, :func:`_cos_turn`), so each
    loop runs in SIMD lanes."""
    half = (n_normal + 1) // 2
    v = np.empty(half)
    for q in range(half):
        v[q] = 1.0 - np.float64(buf[n_uniform + q])
    lg = _log_unit(v)
    z = np.empty(2 * half, dtype=np.float32)
    for q in range(half):
        r = math.sqrt(max(-2.0 * lg[q], 0.0))
        a = np.float64(buf[n_uniform + half + q] * np.float32(2 * math.pi))
        c = _cos_turn(a)
        s = math.sqrt(max(1.0 - c * c, 0.0))
        z[q], z[half + q] = r * c, r * (-s if a > math.pi else s)
    return z


F32 = np.float32
E1, E2, E3, E4, E5, E6, E7, E8 = (F32(1.0 / math.factorial(q)) for q in range(1, 9))


@njit(cache=True, fastmath=True)
def _exp32(e):  # noqa: ANN001, ANN202
    """e^e for float32 e in [-40, 0] without a libm call (vectorisable): (e^(e/64))^64, e^(e/64) by
    its Taylor series to degree 8 (relative error ~3e-6 after the squarings: float32 rounding)."""
    x = e * F32(1.0 / 64.0)
    p = F32(1.0) + x * (E1 + x * (E2 + x * (E3 + x * (E4 + x * (E5 + x * (E6 + x * (E7 + x * E8)))))))
    p *= p
    p *= p
    p *= p
    p *= p
    p *= p
    return p * p


@njit(cache=True, fastmath=True)
def _exp_neg(e):  # noqa: ANN001, ANN202
    """e^e for float64 e in [-80, 0] without a libm call (vectorisable): (e^(e/128))^128, e^(e/128)
    by its Taylor series to degree 10 (relative error < 3e-8, under float32's rounding)."""
    x = e * (1.0 / 128.0)
    p = 1.0 + x * (1.0 + x * (1.0 / 2 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120 + x * (
        1.0 / 720 + x * (1.0 / 5040 + x * (1.0 / 40320 + x * (1.0 / 362880 + x * (1.0 / 3628800))))))))))
    p *= p
    p *= p
    p *= p
    p *= p
    p *= p
    p *= p
    return p * p


@njit(cache=True, fastmath=True)
def _phi_sum(px, py, reps, rep_w, tab, acc):  # noqa: ANN001, ANN202
    """sum_l alpha_j(l) phi_c(o_i(k) | o_j(l)) of eq. 5.3 without B(Disjoint) -> ``acc`` ``[M]`` (float32),
    for the particles ``px``, ``py`` ``[M]`` against o_j's representatives, in float32 (the sum over
    the C <= 16 representatives in order; relative error ~1e-6, under the reference's float32
    tolerance); Proximity taken as 0 where its exponent is below -40, e^-40 c_prox being far under
    the 1e-9 floor. Branch-free over the particles, so the loop runs in SIMD lanes."""
    hjx, hjy, hix, hiy, c_in, c_con, c_prox, g = tab[0], tab[1], tab[2], tab[3], tab[4], tab[5], tab[6], tab[7]
    m = px.shape[0]
    zero, lim = F32(0.0), F32(-40.0)
    for a in range(m):
        acc[a] = zero
    for q in range(reps.shape[0]):
        rx, ry, wq = reps[q, 0], reps[q, 1], rep_w[q]
        for a in range(m):
            dx, dy = abs(px[a] - rx), abs(py[a] - ry)
            e = (dx * dx + dy * dy) * g
            k = c_prox * _exp32(max(e, lim)) if e > lim else zero
            k += (c_in if (dx <= hjx and dy <= hjy) else zero) + (c_con if (dx <= hix and dy <= hiy) else zero)
            acc[a] += k * wq


@njit(cache=True, fastmath=True)
def _normalise(logw, out):  # noqa: ANN001, ANN202
    """The weights of Algorithm 2, step 6: ``out[i] = e^(logw[i] - max) / sum`` (exponents floored at
    -80; the exponentials by :func:`_exp_neg`, so the loop runs in SIMD lanes)."""
    n, m = logw.shape
    for i in range(n):
        top = logw[i].max()
        tot = 0.0
        for a in range(m):
            v = _exp_neg(max(np.float64(logw[i, a] - top), -80.0))
            out[i, a] = v
            tot += v
        for a in range(m):
            out[i, a] = out[i, a] / tot


@njit(cache=True)
def _context_change(parts, on, held, reps, rep_w, ctx_reps, ctx_rep_w, ei, ej, table, logw):  # noqa: ANN001, ANN202
    """logw += log phi_c(o_i | now) - log phi_c(o_i | last context) of eq. 5.3 over the edges (i, j)
    whose neighbour lends context now (``on``) / lent it last (``held``): one log per particle and edge;
    none where o_j's representatives are those last applied (the change is log 1 = 0 exactly)."""
    n, m, _ = parts.shape
    mp = (m + 15) // 16 * 16  # whole SIMD blocks: the padding particles lie far off (every term 0)
    px, py = np.full(mp, np.float32(1e6)), np.full(mp, np.float32(1e6))
    now, last = np.ones(mp, dtype=np.float32), np.ones(mp, dtype=np.float32)
    ratio = np.empty(m)
    same = np.zeros(n, dtype=np.bool_)  # o_j's representatives as last applied (a pinned o_j): no change
    for j in range(n):
        same[j] = on[j] and held[j] and np.array_equal(reps[j], ctx_reps[j]) and np.array_equal(rep_w[j], ctx_rep_w[j])
    for e in range(ei.shape[0]):
        i, j = ei[e], ej[e]
        if not (on[j] or held[j]) or same[j]:
            continue
        for a in range(m):
            px[a], py[a] = parts[i, a, 0], parts[i, a, 1]
        c_dis = np.float64(table[e, 8])
        if on[j]:
            _phi_sum(px, py, reps[j], rep_w[j], table[e], now)
        if held[j]:
            _phi_sum(px, py, ctx_reps[j], ctx_rep_w[j], table[e], last)
        for a in range(m):
            top = max(np.float64(now[a]) + c_dis, 1e-9) if on[j] else 1.0
            bot = max(np.float64(last[a]) + c_dis, 1e-9) if held[j] else 1.0
            ratio[a] = top / bot
        lg = _log_unit(ratio)
        for a in range(m):
            logw[i, a] += lg[a]
