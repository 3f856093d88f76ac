"""Where ``srp bench search`` runs a trial: the product path on the pybullet Fetch, or the
geometric stand-in with furniture occlusion (seed 5.6).

``env="sim"`` calls :func:`srp_kb.tasks.search.find` exactly as ``srp find`` does.
``env="geometric"`` runs the same loop (:func:`srp_kb.tasks.search.find_in`) in
:class:`OccludingGeometricEnv`: :class:`srp_kb.tasks.search_env.GeometricSearchEnv` (the
detector's noise model over scene geometry; navigation fails, clock unchanged, for a goal that
is not free on the navigator's own grid or not connected to the robot's free region) whose
sight lines are also cut by the furniture, not only by the walls: the segment from the camera
to an object's centre is tested against every furniture box (slab test, all pairs at once).
The stand-in's error is then measured by running both and reporting their ratio.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import numpy as np

from srp_kb.tasks.search_env import GeometricSearchEnv


def segment_hits_boxes(start: np.ndarray, ends: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Slab test: does the segment ``start`` ``[3]`` -> ``ends[p]`` ``[P, 3]`` cross the inside of
    the axis-aligned box ``f`` (``lo``, ``hi`` ``[F, 3]``)? -> bool ``[P, F]``."""
    d = (ends - start)[:, None, :]  # [P, 1, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (lo[None] - start) * inv  # [P, F, 3]
        t1 = (hi[None] - start) * inv
    # a ray parallel to a slab: inside the slab -> [-inf, inf], outside -> empty
    par = d == 0.0
    inside = (start >= lo) & (start <= hi)  # [F, 3]
    t_lo = np.where(par, np.where(inside[None], -np.inf, np.inf), np.minimum(t0, t1))
    t_hi = np.where(par, np.where(inside[None], np.inf, -np.inf), np.maximum(t0, t1))
    enter = np.maximum(t_lo.max(-1), 0.0)
    leave = np.minimum(t_hi.min(-1), 1.0)
    return enter < leave - 1e-9


class OccludingGeometricEnv(GeometricSearchEnv):
    """:class:`GeometricSearchEnv` whose sight lines the furniture also blocks.

    Occluders: every object the search map holds as furniture (the landmarks on the floor,
    boxes on them), as its axis-aligned bounding box (the box of its rotated footprint),
    shrunk by 2 cm so that a sight line grazing a top is not cut. An object is never occluded
    by itself nor by the container it lies in (its rim is :meth:`_visible_share`'s job).
    """

    def __init__(self, scene: Any, catalog: Any, smap: Any, seed: int = 0, **kw: Any) -> None:
        super().__init__(scene, catalog, smap, seed, **kw)
        movers = set(scene.placements)
        occ = [k for k, o in enumerate(scene.objects) if o.id not in movers and o.size[2] > 0.1
               and (catalog.get(o.cls).is_landmark or o.size[2] > 0.3)]
        self._occ = np.array(occ, dtype=int)
        c, s = np.abs(np.cos(self.yaw[occ])), np.abs(np.sin(self.yaw[occ]))
        hx = 0.5 * (c * self.sizes[occ, 0] + s * self.sizes[occ, 1])
        hy = 0.5 * (s * self.sizes[occ, 0] + c * self.sizes[occ, 1])
        half = np.stack([hx, hy, 0.5 * self.sizes[occ, 2]], axis=1) - 0.02
        self._lo = self.centre[occ] - half
        self._hi = self.centre[occ] + half
        ids = {o.id: k for k, o in enumerate(scene.objects)}
        # [N, F]: occluder f may block object i (not itself, not its container)
        self._may = np.ones((len(scene.objects), len(occ)), dtype=bool)
        for k, o in enumerate(scene.objects):
            for f, j in enumerate(occ):
                if j == k or (o.in_ is not None and ids.get(o.in_) == j):
                    self._may[k, f] = False

    def _blocked(self, cam: np.ndarray, idx: np.ndarray) -> np.ndarray:
        walls = super()._blocked(cam, idx)
        if self._occ.size == 0 or idx.shape[0] == 0:
            return walls
        hit = segment_hits_boxes(np.asarray(cam, dtype=float), self.centre[idx], self._lo, self._hi) & self._may[idx]
        return walls | hit.any(1)


def run_find(kb: Any, scene: Any, target: str, strategy: str, prior: str, seed: int, env: str,
             now: datetime, gop: Any, resolve: bool = True) -> Any:
    """One search as ``srp find`` runs it (``env="sim"``), or the same loop in the stand-in."""
    from srp_kb.tasks.search import find

    if env == "sim":
        return find(kb, scene, target, strategy, prior, seed, env="sim", now=now, gop=gop, resolve=resolve)
    import torch

    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import resolve_placements
    from srp_kb.tasks.search import _kb_poses, find_in, ground_target, score
    from srp_kb.tasks.search_setup import attach_free_space, prepare

    catalog = get_catalog()
    target_cls = ground_target(catalog, target)
    world = resolve_placements(scene, np.random.default_rng(seed)) if resolve and scene.placements else scene
    setup = prepare(world, catalog, target_cls, strategy, kb, now, gop)
    kb_poses = _kb_poses(kb, setup)
    torch.manual_seed(seed)
    environment = OccludingGeometricEnv(world, catalog, setup.map, seed)
    setup = attach_free_space(setup, environment.grid)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        result = find_in(setup, environment, strategy, prior, seed, kb_poses=kb_poses)
    finally:
        torch.set_num_threads(threads)
        environment.close()
    result.env = "geometric"
    return score(result, setup)  # scoring (ground truth) after the loop, as `find` does
