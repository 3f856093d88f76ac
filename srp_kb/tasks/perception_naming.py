"""Naming merged DIGEST estimates after the task's manifest, without the objects' poses.

The plan and the KB need ids, so each merged estimate (one object seen from several views,
:func:`srp_kb.tasks.perception_digest.merge_groups`) is named after one object of the
manifest: the ids and classes of the scene's objects (seed 3.4.1: N_c, the number of objects
of each class, is known), never their poses.  The label of one view, or the majority of
views, is not the evidence: the ``kinect`` detector's look-alike confusions persist per
viewpoint, so most views of a cup may call it a mug (the class belief is the detector's
score vector, eq. 3.1).  First each estimate gets a class slot -- a one-to-one assignment of
estimates to the manifest's slots (one per object) or to a "none" slot of its own (a false
positive) of least total cost, the cost of putting estimate i in a slot of class c being

    -log max(b_i(c), 1e-3) - e_i(c) - clip(l_i - l_0, -3, 3)
                                         (forbidden when c is not i's label and b_i(c) < 0.02),

with b_i the merged views' averaged class belief, l_i the estimate's own fit (eq. 3.5's log
weight of its most likely view, relative to a typical ``l_0`` = -2: of two estimates competing
for one slot, the one the depth explains better is the object, the other a duplicate or a
false positive) and e_i the accumulated depth evidence of
class c's model (``EstimatedObject.class_loglik``: per view the log-likelihood of eq. 3.5 of
each look-alike model fitted at the estimate, relative to the view's best class; a mug's and
a cup's sizes and shapes differ, so the depth tells them apart where the labels do not); the
"none" slot costs ``-log p_false`` per view the estimate was seen in (the detector's false
positives are independent per frame, a real object is seen from most views).

Then the estimates of class c take the manifest's ids of class c: same-class objects are
interchangeable to the robot, so the names are a convention, kept deterministic and stable
over a run -- an estimate within ``memory_gate`` of what this run's earlier perception
called ``cup_2`` is ``cup_2`` again (the assignment of least summed distance), the others
take the remaining ids in a fixed geometric order (by x, then y), ids the robot has never
seen first (a remembered object not seen now is more likely hidden than moved).  A named
estimate of another class than its label is relabelled (:func:`as_class`).
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from models.digest import EstimatedObject

#: belief below this gives a class no slot (as relabel's floor); cost of a forbidden pair
MIN_BELIEF = 0.02
_FORBIDDEN = 1e6
#: two estimates of look-alike classes whose swapped naming costs less than this more (a
#: factor 2 in the product of their beliefs) are a guess: perception looks from another stand
SWAP_MARGIN = math.log(2.0)
#: the estimate's fit (eq. 3.5 log weight) counts relative to this, clipped at +-FIT_CAP
FIT_REF, FIT_CAP = -2.0, 3.0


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


def name_cost(belief: dict[str, float], evidence: dict[str, float], cls: str, label: str) -> float:
    """The slot cost of the module docstring for one (estimate, class) pair."""
    b = belief.get(cls, 0.0)
    if cls != label and b < MIN_BELIEF:
        return _FORBIDDEN
    return -math.log(max(b, 1e-3)) - evidence.get(cls, 0.0)


def _natural(obj_id: str) -> tuple[Any, ...]:
    """Sort key of ids with numbers in numeric order (cup_2 before cup_10)."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", obj_id))


def assign_classes(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                   manifest: Sequence[tuple[str, str]], p_false: float = 0.015) -> dict[int, str]:
    """Merged estimate index -> manifest class (estimates in "none" left out): the slot
    assignment of the module docstring; ``manifest`` = (id, class) of each object."""
    if not merged or not manifest:
        return {}
    classes = sorted({c for _, c in manifest})
    slots = [c for _, c in sorted(manifest, key=lambda m: (m[1], _natural(m[0])))]
    col = np.array([classes.index(c) for c in slots])
    per_class = np.array([[name_cost(e.class_belief, class_evidence(groups[i]), c, e.cls) for c in classes]
                          for i, e in enumerate(merged)])
    lik = np.array([float(e.likelihood) for e in merged])
    fit = -np.clip(np.where(np.isfinite(lik), lik - FIT_REF, 0.0), -FIT_CAP, FIT_CAP)
    per_class = np.where(per_class < _FORBIDDEN, per_class + fit[:, None], per_class)
    n = len(merged)
    none = np.full((n, n), _FORBIDDEN)
    np.fill_diagonal(none, [max(len(groups[i]), 1) * -math.log(p_false) for i in range(n)])
    cost = np.concatenate([per_class[:, col], none], axis=1)
    rows, cols = linear_sum_assignment(cost)
    return {int(r): slots[c] for r, c in zip(rows, cols, strict=True) if c < len(slots) and cost[r, c] < _FORBIDDEN}


def unconfirmed(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                manifest: Sequence[tuple[str, str]], p_false: float = 0.015) -> list[str]:
    """Manifest classes whose slot :func:`assign_classes` gave to an estimate that no view
    labelled with that class while some view labelled it with another class of the manifest
    (a coke and a sprite every view calls sprites), and the classes of two estimates whose
    swapped naming would cost less than ``SWAP_MARGIN`` more (a coke and a sprite each
    labelled both from as many stands): look-alikes that the labels of these viewpoints
    cannot tell apart, so that the naming guesses.  The ``kinect`` detector's confusions
    persist per viewpoint, not across viewpoints, so another stand's views decide
    (``perceive_digest`` looks on while this is not empty)."""
    manifest_classes = {c for _, c in manifest}
    out = set()
    assigned = assign_classes(groups, merged, manifest, p_false)
    for i, cls in assigned.items():
        labels = {v.cls for v in groups[i]} or {merged[i].cls}
        if cls not in labels and labels & (manifest_classes - {cls}):
            out.add(cls)
    # two look-alikes whose swapped classes cost hardly more than the assignment's: a guess too
    evidence = {i: class_evidence(groups[i]) for i in assigned}

    def cost(i: int, cls: str) -> float:
        return name_cost(merged[i].class_belief, evidence[i], cls, merged[i].cls)

    for i, j in ((i, j) for i in assigned for j in assigned if i < j and assigned[i] != assigned[j]):
        ci, cj = assigned[i], assigned[j]
        swapped = cost(i, cj) + cost(j, ci)
        if swapped < _FORBIDDEN and swapped - (cost(i, ci) + cost(j, cj)) < SWAP_MARGIN:
            out.update((ci, cj))
    return sorted(out)


def name_estimates(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                   manifest: Sequence[tuple[str, str]], memory: Mapping[str, Any] | None = None,
                   memory_gate: float = 0.25, p_false: float = 0.015) -> dict[int, str]:
    """Merged estimate index -> manifest id (module docstring): class slots by
    :func:`assign_classes`, then same-class ids by ``memory`` (id -> an earlier perceived
    ObjectState of this run) and a fixed geometric order; nothing here knows a true pose."""
    classes = assign_classes(groups, merged, manifest, p_false)
    memory = memory or {}
    out: dict[int, str] = {}
    for cls in sorted(set(classes.values())):
        mine = sorted((i for i, c in classes.items() if c == cls),
                      key=lambda i: (round(float(merged[i].pose[0]), 3), round(float(merged[i].pose[1]), 3), i))
        ids = sorted((k for k, c in manifest if c == cls), key=_natural)
        known = [k for k in ids if k in memory and memory[k].cls == cls]
        if mine and known:
            centres = np.array([merged[i].pose[:3] for i in mine], dtype=float)
            were = np.array([memory[k].pose[:3] for k in known], dtype=float)
            dist = np.linalg.norm(centres[:, None] - were[None], axis=-1)
            rows, cols = linear_sum_assignment(np.where(dist <= memory_gate, dist, 1e6))
            for r, c in zip(rows, cols, strict=True):
                if dist[r, c] <= memory_gate:
                    out[mine[r]] = known[c]
        free = sorted((k for k in ids if k not in out.values()), key=lambda k: (k in memory, _natural(k)))
        rest = [i for i in mine if i not in out]
        out.update(dict(zip(rest, free, strict=False)))
    return out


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
