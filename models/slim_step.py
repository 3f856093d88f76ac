"""The glue of the compiled SLiM step (:mod:`models.slim_fused`): the filter's tables as arrays, once
per filter, and one step (Algorithm 2, seed 5.4) as one kernel call.

Per step: one ``torch.rand`` (the step's randomness, :class:`models.slim_sampling.Draws`' layout)
and one kernel call (:func:`models.slim_fused.full_step`: the localisation test, the pose's depth
profile (E of eq. 5.2), the fused update, the view raster).
The filter's state stays torch tensors (views of the kernels' numpy arrays, no copies).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from models.slim_fused import full_step
from models.slim_fused_buffers import StepBuffers
from models.slim_fused_views import view_add, view_profile
from models.slim_types import SlimObservation


@dataclass(frozen=True)
class Tables:
    """The filter's constant arrays (numpy views or copies of its tensors, built once)."""

    pinned: np.ndarray
    move: np.ndarray
    room_pad: np.ndarray
    grid: np.ndarray
    cell_cdf: np.ndarray
    cooccur: np.ndarray
    rel_norm: np.ndarray
    box_half: np.ndarray
    gauss: np.ndarray
    ei: np.ndarray
    ej: np.ndarray
    table: np.ndarray
    obj_range: np.ndarray
    cls_index: np.ndarray
    range_row: np.ndarray
    par: np.ndarray
    wall_a: np.ndarray
    eperp: np.ndarray
    reach: np.ndarray
    floor: np.ndarray
    spread2: float
    cut: np.ndarray
    rmax: float
    no_angles: np.ndarray
    no_cls: np.ndarray
    no_det: np.ndarray
    angles: dict
    draws: dict  # the step's draw buffers per size (:func:`_draw`)
    edges: np.ndarray
    no_prof: np.ndarray  # the profile of a step without a view (never read: E is empty)
    n_ctx: int
    sizes: tuple  # N, M, k (reinvigorated), n_rel (of those, around related objects), k_det, C
    n_uniform0: int  # the step's uniforms without detections
    n_normal: int
    n_normal2: int  # the uniforms the normals take (Box-Muller: an even count)
    hides: np.ndarray  # [N] objects that may lie inside an open container


def params(cfg: Any, box_row: int = 0) -> np.ndarray:
    """The config's numbers in the kernel's order (log potentials of eq. 5.2, then the rest; last
    the container depth and its view-raster row)."""
    lg = [math.log(cfg.p_tp), math.log(cfg.p_fp), math.log(cfg.p_fn), math.log(cfg.p_tn)]
    gain = lg[0] - lg[1]
    return np.array(lg + [gain, cfg.evidence_cap, cfg.bearing_margin, cfg.range_tolerance, cfg.detection_proposals,
                          math.log(cfg.p_fn / cfg.p_tn), math.log(cfg.anchored_fresh_weight),
                          float(cfg.view_memory), float(cfg.anchored_fresh_weight < 1.0), cfg.association_gate,
                          cfg.container_depth, float(box_row)],
                    dtype=np.float64)


def tables(f: Any) -> Tables:
    """The arrays and sizes of filter ``f`` that no step changes (the layout of :class:`Draws` included)."""
    cfg = f.config
    n, m = f.weights.shape
    h, w = f.map.shape
    bank = f._views
    k = int(round(cfg.reinvigorate * m))
    n_rel = int(round(cfg.reinvigorate_related * k))
    k_det = max(1, int(round(cfg.detection_proposals * m)))
    n_normal = n * m * 2 + n * n_rel * 2
    return Tables(
        pinned=f.pinned.numpy(), move=f._move.reshape(n).numpy(), room_pad=f._room_pad.numpy(),
        grid=np.array([f.map.origin[0], f.map.origin[1], f.map.resolution, w, h], dtype=np.float64),
        cell_cdf=f._cell_cdf.contiguous().numpy(), cooccur=f.cooccur.numpy(), rel_norm=f._rel_norm.contiguous().numpy(),
        box_half=f._box_half.contiguous().numpy(), gauss=f._gauss.reshape(-1).contiguous().numpy(),
        ei=f._consts.ei.numpy(), ej=f._consts.ej.numpy(), table=f._consts.table.contiguous().numpy(),
        obj_range=f.range.to(torch.float32).numpy(), cls_index=f.cls_index.numpy(), range_row=f._range_row.numpy(),
        par=params(f.config, f._box_row), wall_a=np.ascontiguousarray(bank._a_np), eperp=np.ascontiguousarray(bank._eperp_np),
        reach=np.ascontiguousarray(bank._reach_np), floor=np.ascontiguousarray(bank._floor_np),
        spread2=float(f.config.localised_spread) ** 2, cut=bank._cut.reshape(-1).astype(np.float32),
        rmax=float(bank._reach * f.map.resolution), no_angles=np.zeros(bank.bins), no_cls=np.zeros(0, dtype=np.int64),
        no_det=np.zeros((0, 3)), angles={}, draws={}, edges=f.edges.numpy().copy(),
        no_prof=np.full(bank.bins + 2, -1.0, dtype=np.float32), n_ctx=cfg.context_points,
        sizes=(n, m, k, n_rel, k_det, min(cfg.context_points, m)), n_uniform0=n + n * k * 3 + n * n_rel * 4 + m,
        n_normal=n_normal, n_normal2=2 * ((n_normal + 1) // 2), hides=f._hides.numpy())


def step(f: Any, obs: SlimObservation) -> None:
    """One belief update of filter ``f`` (:class:`models.slim.SlimFilter`) given z_t at x_t.

    The arrays of the last step are kept with the tensors made from them (``f._fused_out``): while
    the filter still holds those tensors, the next step reads the arrays without converting."""
    if getattr(f, "_tables", None) is None:
        f._tables = tables(f)
        f._fused_out = None
        sz = f._tables.sizes
        f._fused_bufs = StepBuffers(sz[0], sz[1], sz[5])
    tb: Tables = f._tables
    if not f._prior_done:
        f.apply_prior()
    n, m, k, n_rel, k_det, c = tb.sizes
    dets = obs.detections
    n_det = len(dets)
    n_uniform = tb.n_uniform0 + n_det * (m + 2 * k_det)
    buf = _draw(f, n_uniform + tb.n_normal2)
    frame = obs.hfov > 0
    bank = f._views
    ang, scale = _angles(f, obs.hfov) if frame else (tb.no_angles, 1.0)
    if n_det:
        cls = np.array([f.classes.index(d.cls) if d.cls in f.classes else -1 for d in dets], dtype=np.int64)
        det = np.array([[d.bearing_lo, d.bearing_hi, -1.0 if d.range_m is None else d.range_m] for d in dets],
                       dtype=np.float64)
    else:
        cls, det = tb.no_cls, tb.no_det
    last = f._fused_out
    if last is not None and f.particles is last[0] and f.weights is last[1] and f._ctx_reps is last[2] \
            and f._ctx_on is last[3]:
        prev, prev_w, reps, rep_w, held = last[4]
    else:
        reps_t, rep_w_t = f._ctx_reps
        prev, prev_w = f.particles.contiguous().numpy(), f.weights.contiguous().numpy()
        reps, rep_w, held = reps_t.contiguous().numpy(), rep_w_t.contiguous().numpy(), f._ctx_on.numpy()
    f._inbox = f.container_cells(f.particles, f.weights)  # before the step's anchors change
    parts, weights, new_reps, new_w, in_view, on, anchored, evidence = f._fused_bufs.take(f.anchored, f.evidence, frame)
    cx, cy = float(np.float32(obs.cam_xy[0])), float(np.float32(obs.cam_xy[1]))
    cam = np.array([cx, cy, obs.cam_yaw, obs.hfov, scale])
    prof = view_profile(cx, cy, obs.cam_yaw, ang, tb.wall_a, tb.eperp, tb.reach, tb.floor) if frame else tb.no_prof
    full_step(
        prev, prev_w, buf, n_uniform, tb.n_normal, k, n_rel, k_det, held, tb.pinned, anchored, evidence, tb.spread2,
        tb.move, tb.room_pad, tb.grid, tb.cell_cdf, tb.cooccur, tb.edges, tb.rel_norm, tb.box_half, tb.gauss, tb.ei,
        tb.ej, tb.table, reps, rep_w, tb.n_ctx, tb.obj_range, tb.cls_index, cam, frame, prof, cls, det,
        bank._raster_np, tb.range_row, bank.count, tb.par, f._inbox, tb.hides, parts, weights, new_reps, new_w,
        in_view, on)
    if frame and tb.cut.shape[0]:
        view_add(bank._raster_np, tb.cut, cx, cy, obs.cam_yaw, obs.hfov, tb.rmax, tb.grid, prof, scale)
    f._fused_bufs.publish(f, frame)  # the tensors over the arrays just written (models.slim_fused_buffers)
    if frame:
        bank.count += 1


def _angles(f: Any, hfov: float) -> tuple[np.ndarray, float]:
    """The profile bins' bearings off the optical axis (float64) and the column scale, per hfov."""
    cache = f._tables.angles
    if hfov not in cache:
        ang_t, tan_h = f._views._angles(hfov)
        cache[hfov] = (ang_t.double().numpy(), f._views.bins / (2 * tan_h))
    return cache[hfov]


def _draw(f: Any, size: int) -> np.ndarray:
    """The step's one draw: ``size`` uniforms from the filter's generator, as ``torch.rand(size)`` gives
    them (the same values: ``rand`` is ``empty().uniform_()``), into a tensor kept per size (the
    sizes differ by the detection count only), half the CPU time of a new ``torch.rand``."""
    cache = f._tables.draws
    got = cache.get(size)
    if got is None:
        t = torch.empty(size)
        got = cache[size] = (t, t.numpy())
    got[0].uniform_(generator=f.gen)
    return got[1]
