"""``phi_cat``'s category affinity learnt from co-occurrence in past visits (seed 4.3.3).

Seed 4.3.3 encodes category-level context by hand and notes that it "can be learned from
public scene dataset". Here it is learnt from the robot's own past visits: every pair of
objects the KB saw together (On / In / Support / Contain / Proximity between them in a
visit) counts as one co-occurrence of their classes. The affinity of classes a and b is
the smoothed conditional co-occurrence

    A_ab = (n_ab + k * A0_ab) / sqrt((n_a + k) (n_b + k))

(``n_ab`` the visits in which a and b co-occurred, ``n_a`` the visits in which a occurred
with anything, ``A0`` the ontology's affinity, ``k`` the pseudo-count of the ontology prior),
clipped to [0, 1]. With no memories it is the ontology's; for classes seen equally often it
is ``(n_ab + k A0) / (n + k)``. A class the visits never showed (``n_a = 0``) keeps only
``k A0 / sqrt(k (n_b + k))`` of its prior with a class seen ``n_b`` times: the memories are
evidence that it is rare there. (With ``sqrt(n_a n_b) + k`` in the denominator an unseen
class kept its full prior and out-scored the classes the visits did show, e.g. the Spoon,
never seen, beat the Fork beside a Knife.) No row is all zero: every class
keeps ``floor`` with itself and ``floor / 2`` with every other class (the DVD, alone in
its category, has some affinity with everything).

Self-pairs (the diagonal ``A_aa``) are not learnt from counts: seed 4.3.3 designs phi_cat so
that "object pairs that belong to the same category co-occur more often than objects from
different categories", and two instances of one class share every category, so ``A_aa`` keeps
the ontology's value (1 for a class with categories). Counting them (``n_aa``: visits in which
two distinct instances of ``a`` were related) gave the rarely duplicated classes a low
self-affinity (Coke-Coke 0.25 from 20 generated visits, Table-Table 0.13) that the filter
then read as evidence against a second track of a class beside the first, i.e. against the
very hypothesis a duplicate or a look-alike's neighbour makes (measured in ``srp bench
mapping``, docs/benchmarks.md, issue 15 round 5).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import torch
from torch import Tensor

CO_OCCURRENCE = ("On", "In", "Support", "Contain", "Proximity")


def ensure_rows(affinity: Tensor, floor: float = 0.1) -> Tensor:
    """``affinity`` [C, C] with ``floor`` on the diagonal and ``floor / 2`` off it, at least."""
    C = affinity.shape[0]
    base = torch.full((C, C), 0.5 * floor) + torch.eye(C) * 0.5 * floor
    return torch.maximum(affinity, base)


def learnt_affinity(names: Sequence[str], prior: Tensor, pairs: Iterable[tuple[str, str, str]],
                    k: float = 3.0, floor: float = 0.1) -> Tensor:
    """Affinity [C, C] from co-occurrences ``pairs`` of (class a, class b, visit) (module
    docstring); ``prior`` [C, C] the ontology's affinity."""
    index = {n: i for i, n in enumerate(names)}
    C = len(names)
    seen_pairs: set[tuple[int, int, str]] = set()
    seen_cls: set[tuple[int, str]] = set()
    for a, b, visit in pairs:
        if a not in index or b not in index:
            continue
        i, j = index[a], index[b]
        seen_pairs.add((min(i, j), max(i, j), visit))
        seen_cls.add((i, visit))
        seen_cls.add((j, visit))
    n_ab = torch.zeros(C, C)
    for i, j, _ in seen_pairs:
        n_ab[i, j] += 1
        if i != j:
            n_ab[j, i] += 1
    n_a = torch.zeros(C)
    for i, _ in seen_cls:
        n_a[i] += 1
    norm = ((n_a[:, None] + k) * (n_a[None, :] + k)).sqrt()
    A = ((n_ab + k * prior) / norm).clamp(0.0, 1.0)
    eye = torch.eye(C, dtype=torch.bool)
    A = torch.where(eye, prior.clamp(0.0, 1.0), A)  # self-pairs: the seed's same-category rule
    return ensure_rows(A, floor)


def kb_co_occurrences(kb: object) -> list[tuple[str, str, str]]:
    """(class a, class b, visit) of the pairs of objects the KB saw related in a visit."""
    try:
        objects = {o.id: o.cls for o in kb.objects()}  # type: ignore[attr-defined]
    except Exception:
        return []
    ids = sorted(objects)
    pairs = [(a, b) for a in ids for b in ids if a < b]
    if not pairs:
        return []
    memory = kb.pair_memory(pairs)  # type: ignore[attr-defined]
    out = []
    for (a, b), mem in memory.items():
        rels = [r for r in CO_OCCURRENCE if mem.counts.get(r, 0)]
        if not rels:
            continue
        # one co-occurrence per visit it was seen in: the LT counts say how many
        n = max(int(mem.counts.get(r, 0)) for r in rels)
        out += [(objects[a], objects[b], f"{a}|{b}|{k}") for k in range(n)]
    return out
