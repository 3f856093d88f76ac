"""Naming merged DIGEST estimates after the scene's objects by class belief, fit and distance.

The plan and the KB need scene ids, so each merged estimate (one object seen from several
views, :func:`srp_kb.tasks.perception_digest._merge`) is named after one scene object -- a
one-to-one assignment.  The label of one view, or the majority of views, is not the
evidence: the ``kinect`` detector's look-alike confusions persist per viewpoint, so most
views of a cup may call it a mug (seed 3.4.1: the class belief is the detector's score
vector, eq. 3.1).  The cost of naming estimate i after object j of class c_j is

    -log max(b_i(c_j), floor) - e_i(c_j) + 0.5 (d_ij / sigma)^2,

with b_i the merged views' averaged class belief, e_i the accumulated depth evidence of
class c_j's model (``EstimatedObject.class_loglik``: per view the log-likelihood of eq. 3.5
of each look-alike model fitted at the estimate, relative to the view's best class; the
sizes and shapes of a mug and a cup differ, so the depth tells them apart where the
labels do not) and d_ij the distance of the estimate's centre from the object's
(gated at ``gate``).  A named estimate of another class than its label is relabelled: the
most likely view estimated with the object's class model, else the estimate's pose with
that model's size.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from models.digest import EstimatedObject

#: belief below this gives a class no name (as relabel's floor); cost of a forbidden pair
MIN_BELIEF = 0.02
_FORBIDDEN = 1e6


def class_evidence(views: Sequence[EstimatedObject], cap: float = 3.0) -> dict[str, float]:
    """Summed per-view depth evidence for each class scored in some view: per view the
    class's log-likelihood minus the view's best (clipped at ``-cap``; a class the view did
    not score counts ``-cap`` only where another view scored it, i.e. not at all when no
    view compared models)."""
    classes = sorted({c for v in views for c in v.class_loglik})
    out = {c: 0.0 for c in classes}
    for v in views:
        if not v.class_loglik:
            continue
        best = max(v.class_loglik.values())
        for c in classes:
            out[c] += max(v.class_loglik.get(c, best - cap) - best, -cap)
    return out


def name_cost(belief: dict[str, float], evidence: dict[str, float], cls: str, label: str, distance: float,
              sigma: float, gate: float) -> float:
    """The cost of the module docstring for one (estimate, object) pair."""
    if distance > gate:
        return _FORBIDDEN
    b = belief.get(cls, 0.0)
    if cls != label and b < MIN_BELIEF:
        return _FORBIDDEN
    return -math.log(max(b, 1e-3)) - evidence.get(cls, 0.0) + 0.5 * (distance / sigma) ** 2


def name_estimates(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                   objects: Sequence[Any], gate: float, sigma: float = 0.05) -> dict[int, str]:
    """Merged estimate index -> scene object id (``objects``: id, cls, pose), the assignment
    of least total cost (module docstring); ``groups[i]`` are merged estimate i's views."""
    if not merged or not objects:
        return {}
    evidence = [class_evidence(g) for g in groups]
    centres = np.array([e.pose[:3] for e in merged], dtype=float)
    targets = np.array([o.pose[:3] for o in objects], dtype=float)
    dist = np.linalg.norm(centres[:, None, :] - targets[None, :, :], axis=-1)
    cost = np.array([[name_cost(e.class_belief, evidence[i], o.cls, e.cls, float(dist[i, j]), sigma, gate)
                      for j, o in enumerate(objects)] for i, e in enumerate(merged)])
    rows, cols = linear_sum_assignment(cost)
    return {int(r): objects[c].id for r, c in zip(rows, cols, strict=True) if cost[r, c] < _FORBIDDEN}


def as_class(est: EstimatedObject, views: Sequence[EstimatedObject], cls: str,
             size_of: Any) -> EstimatedObject:
    """``est`` as class ``cls``: the most likely of ``views`` estimated with that model, else
    ``est`` with the model's size (``size_of(cls, default)``), the class belief kept; a copy
    (the views are not changed)."""
    if est.cls == cls:
        out = copy.copy(est)
        out.class_belief, out.class_loglik = dict(est.class_belief), dict(est.class_loglik)
        return out
    same = [v for v in views if v.cls == cls]
    out = copy.copy(max(same, key=lambda v: v.likelihood) if same else est)
    if not same:
        out.cls, out.size = cls, size_of(cls, est.size)
    out.class_belief = dict(est.class_belief)
    out.class_loglik = dict(est.class_loglik)
    return out
