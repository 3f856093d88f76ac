"""The output arrays of the compiled SLiM step (:func:`models.slim_fused.full_step`, Algorithm 2 of
seed 5.4), double-buffered: two sets of arrays and the torch tensors over them, made once per
filter, used in turn. A step reads the last step's set (the belief ``[N, M, 2]`` / ``[N, M]``, the
context's representatives and localisation) and writes the other, so no step allocates arrays or
wraps them as tensors (some 15 % of a step's CPU time on a 5 x 100 belief).

The tensors a step leaves stay valid through the next step and are overwritten by the one after:
a caller that keeps a belief longer clones it (as a caller of the torch step always could).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


class StepBuffers:
    """Two sets of (particles, weights, representatives, their weights, share in E, localised,
    anchored, evidence) arrays for ``n`` objects x ``m`` particles, ``c`` representatives each."""

    def __init__(self, n: int, m: int, c: int) -> None:
        self._sets = [self._make(n, m, c) for _ in range(2)]
        self._at = 0
        self._scratch = np.empty(n, dtype=np.float32)  # the share in E of a step without a view: never read

    @staticmethod
    def _make(n: int, m: int, c: int) -> tuple[tuple, tuple, tuple]:
        arrays = (np.empty((n, m, 2), dtype=np.float32), np.empty((n, m), dtype=np.float32),
                  np.empty((n, c, 2), dtype=np.float32), np.empty((n, c), dtype=np.float32),
                  np.empty(n, dtype=np.float32), np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_),
                  np.empty(n, dtype=np.float32))
        tensors = tuple(torch.from_numpy(a) for a in arrays)
        return arrays, tensors, (tensors[2], tensors[3])

    def take(self, anchored: torch.Tensor, evidence: torch.Tensor, frame: bool) -> tuple[np.ndarray, ...]:
        """The next set's arrays (parts, weights, reps, rep_w, in_view, on, anchored, evidence), the
        anchors and evidence copied in (the kernel updates them in place)."""
        self._at ^= 1
        parts, weights, reps, rep_w, in_view, on, anch, evid = self._sets[self._at][0]
        np.copyto(anch, anchored.numpy())
        np.copyto(evid, evidence.numpy())
        return parts, weights, reps, rep_w, in_view if frame else self._scratch, on, anch, evid

    def publish(self, f: Any, frame: bool) -> None:
        """Hand the set just written to filter ``f`` (its belief, anchors, context memory and, after a
        view, the share of each belief in E); ``f._fused_out`` lets the next step read it as arrays."""
        arrays, t, reps = self._sets[self._at]
        f.particles, f.weights, f.anchored, f.evidence = t[0], t[1], t[6], t[7]
        f._ctx_reps, f._ctx_on = reps, t[5]
        f._fused_out = (t[0], t[1], reps, t[5], (arrays[0], arrays[1], arrays[2], arrays[3], arrays[5]))
        if frame:
            f._in_view = t[4]
