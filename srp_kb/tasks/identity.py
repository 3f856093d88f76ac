"""Identities up to same-class permutation: scoring only, never inference.

The robot names what it perceives after the manifest's ids (seed 3.4.1: the number N_c of
objects of each class is known, their poses are not), and objects of one class are
interchangeable to it: which of two cups it calls ``cup_1`` is a convention, not a fact it
could get wrong.  So a perceived scene graph, a taught goal graph or a goal checked on the
simulator's ground truth are compared with the true graph up to a class-preserving
bijection of ids (seed 3.4.2's scene graph is the same scene with two cups swapped).

``best_bijection`` is that bijection: the one mapping the most relations of ``a`` onto
relations of ``b``, found by brute force over the permutations within each class when their
product is small (``limit``), else by a one-to-one assignment of least pose distance per
class (Hungarian), or sorted ids where no poses are given.  Ties go to the least summed pose
distance, then to the identity.  ``compare_graphs`` and ``goal_check`` use it; the KB keeps
the robot's ids.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

Relation = tuple[str, str, str]
#: at most this many joint same-class permutations are tried exhaustively
PERMUTATION_LIMIT = 5040


def _norm(rel: Sequence[str]) -> Relation:
    r, a, b = (str(v) for v in rel)
    if r == "near" and b < a:
        a, b = b, a
    return (r, a, b)


def relabel(rels: Iterable[Sequence[str]], mapping: Mapping[str, str]) -> set[Relation]:
    """Relations with their ids mapped (ids outside ``mapping`` kept), a near pair whose ids
    changed re-sorted (listed once, smaller id first, as in a scene graph)."""
    out = set()
    for r, a, b in rels:
        ma, mb = mapping.get(a, a), mapping.get(b, b)
        out.add(_norm((r, ma, mb)) if (ma, mb) != (a, b) else (str(r), str(a), str(b)))
    return out


def _groups(a_cls: Mapping[str, str], b_cls: Mapping[str, str]) -> list[tuple[list[str], list[str]]]:
    classes = sorted(set(a_cls.values()) & set(b_cls.values()))
    return [(sorted(k for k, c in a_cls.items() if c == cls), sorted(k for k, c in b_cls.items() if c == cls))
            for cls in classes]


def _options(ia: list[str], ib: list[str]) -> list[list[tuple[str, str]]]:
    """Every injective pairing of the smaller list into the larger."""
    if len(ia) <= len(ib):
        return [list(zip(ia, perm, strict=True)) for perm in itertools.permutations(ib, len(ia))]
    return [list(zip(perm, ib, strict=True)) for perm in itertools.permutations(ia, len(ib))]


def _count(ia: list[str], ib: list[str]) -> int:
    n, k = max(len(ia), len(ib)), min(len(ia), len(ib))
    return math.perm(n, k)


def _by_distance(ia: list[str], ib: list[str], a_pose: Mapping[str, Sequence[float]] | None,
                 b_pose: Mapping[str, Sequence[float]] | None) -> list[tuple[str, str]]:
    """Least summed centre distance pairing (sorted order where a pose is lacking)."""
    if not a_pose or not b_pose or any(k not in a_pose for k in ia) or any(k not in b_pose for k in ib):
        return list(zip(ia, ib, strict=False))
    from scipy.optimize import linear_sum_assignment

    pa = np.array([a_pose[k][:3] for k in ia], dtype=float)
    pb = np.array([b_pose[k][:3] for k in ib], dtype=float)
    rows, cols = linear_sum_assignment(np.linalg.norm(pa[:, None] - pb[None], axis=-1))
    return [(ia[r], ib[c]) for r, c in zip(rows, cols, strict=True)]


def _distance(pairs: Iterable[tuple[str, str]], a_pose: Mapping[str, Sequence[float]] | None,
              b_pose: Mapping[str, Sequence[float]] | None) -> float:
    if not a_pose or not b_pose:
        return 0.0
    return float(sum(math.dist(a_pose[x][:3], b_pose[y][:3]) for x, y in pairs if x in a_pose and y in b_pose))


def best_bijection(a_cls: Mapping[str, str], b_cls: Mapping[str, str], a_rels: Iterable[Sequence[str]],
                   b_rels: Iterable[Sequence[str]], a_pose: Mapping[str, Sequence[float]] | None = None,
                   b_pose: Mapping[str, Sequence[float]] | None = None,
                   limit: int = PERMUTATION_LIMIT) -> dict[str, str]:
    """a id -> b id, class-preserving and one-to-one, mapping the most of ``a_rels`` onto
    ``b_rels`` (module docstring); ids of a without a partner of their class map to
    ``"<id>?"`` (matching nothing of b), ids absent from ``a_cls`` (the floor) to themselves."""
    a_list = [tuple(r) for r in a_rels]
    target = {_norm(r) for r in b_rels}
    groups = _groups(a_cls, b_cls)
    fixed: list[tuple[str, str]] = []
    free: list[tuple[list[str], list[str]]] = []
    total = 1
    for ia, ib in groups:
        n = _count(ia, ib)
        if n <= 1:
            fixed += list(zip(ia, ib, strict=False))
        else:
            free.append((ia, ib))
            total *= n
    base = {k: f"{k}?" for k in a_cls}
    base.update(dict(fixed))
    if total > limit:
        for ia, ib in free:
            base.update(dict(_by_distance(ia, ib, a_pose, b_pose)))
        return base
    best: tuple[int, float, int] | None = None
    best_map = dict(base)
    for combo in itertools.product(*(_options(ia, ib) for ia, ib in free)):
        m = dict(base)
        for pairs in combo:
            m.update(pairs)
        pairs_all = [p for pairs in combo for p in pairs]
        key = (-len(relabel(a_list, m) & target), _distance(pairs_all, a_pose, b_pose),
               -sum(x == y for x, y in pairs_all))
        if best is None or key < best:
            best, best_map = key, m
    return best_map


def _graph_facts(graph: Any) -> tuple[dict[str, str], dict[str, tuple[float, ...]]]:
    """Classes and poses of a SceneGraph's object nodes (the floor left out)."""
    cls, pose = {}, {}
    for node, data in graph.graph.nodes(data=True):
        if "pose" in data and data.get("cls"):
            cls[str(node)] = str(data["cls"])
            pose[str(node)] = tuple(float(v) for v in data["pose"])
    return cls, pose


def compare_graphs(perceived: Any, truth: Any) -> dict[str, Any]:
    """Relations in both graphs, only in the perceived one, only in the true one, up to the
    best class-preserving bijection of the perceived ids onto the true ones (``identity``:
    perceived id -> true id); the relations are given in the true graph's ids."""
    pc, pp = _graph_facts(perceived)
    tc, tp = _graph_facts(truth)
    t = {_norm(r) for r in truth.relations}
    mapping = best_bijection(pc, tc, perceived.relations, t, pp, tp)
    p = relabel(perceived.relations, mapping)
    return {"matched": sorted(p & t), "extra": sorted(p - t), "missing": sorted(t - p), "equal": p == t,
            "identity": {k: v for k, v in sorted(mapping.items()) if not v.endswith("?")}}


def goal_check(goal: Sequence[Sequence[str]], classes: Mapping[str, str], truth: Any,
               ) -> tuple[list[Relation], list[Relation], dict[str, str]]:
    """Which goal relations (over the robot's ids, of classes ``classes``) hold on the true
    scene graph ``truth`` under the class-preserving bijection that satisfies the most:
    (satisfied, violated, robot id -> true id); both lists in the robot's ids."""
    tc, _ = _graph_facts(truth)
    t = {_norm(r) for r in truth.relations}
    clear = set(truth.clear)
    goal_list = [tuple(g) for g in goal]
    on_rels = [g for g in goal_list if g[0] != "clear"]
    mapping = best_bijection(dict(classes), tc, on_rels, t)
    sat, vio = [], []
    for g in goal_list:
        if g[0] == "clear":
            ok = mapping.get(g[1], g[1]) in clear
        else:
            ok = _norm((g[0], mapping.get(g[1], g[1]), mapping.get(g[2], g[2]))) in t
        (sat if ok else vio).append(g)
    return sat, vio, mapping
