"""Generalized Object Permanence: a factor graph over inter-object relations (seed 5.4.2).

One variable R_ij per unordered object pair (i < j in the given order) over the six
relations of :data:`RELATIONS`, read as "o_i R_ij o_j"; R_ji is the inverse relation
(:data:`INVERSE_INDEX`), so consistency between the two orientations holds by construction.

Factors (seed 5.4.2, Figure 5.4):

- ``F_CS(R_ij) = Frequency(R_ij)``: the ontology's common-sense frequencies, normalised over
  the six relations of the pair;
- ``F_LT(R_ij)``: the frequency of each relation among the past observations of the pair;
- ``F_ST(R_ij) = exp(-dt / mu)`` (eq. 5.4), dt the minutes since R_ij was last observed;
- ``F_LC(R_ij, R_jk, R_ik) in {0, 1}``: logical consistency of every triplet.

The seed gives the weights (w_CS = 50, w_LT = 50, w_ST = 150, 5.6.3) but not how the three
unary factors combine; here they combine as a weighted sum, i.e. the weights are pseudo-counts
of trust in each source: ``phi(R_ij = r) = eps + w_CS F_CS(r) + w_LT F_LT(r) + w_ST F_ST(r)``.

Marginals ``B(R_ij)`` come from vectorised loopy belief propagation in torch (all messages of
a kind updated at once, damped, in the log domain); :func:`exact_marginals` computes the same
marginals exactly with Pyro's parallel enumeration, for small graphs and for the tests.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime

import torch

RELATIONS: tuple[str, ...] = ("In", "On", "Contain", "Support", "Proximity", "Disjoint")
R_IN, R_ON, R_CONTAIN, R_SUPPORT, R_PROX, R_DISJOINT = range(6)
INVERSE_INDEX: tuple[int, ...] = (R_CONTAIN, R_SUPPORT, R_IN, R_ON, R_PROX, R_DISJOINT)
_DOWN = (R_IN, R_ON)  # o_i lies (transitively) in / on o_j: o_j is an ancestor in the support forest
_UP = (R_CONTAIN, R_SUPPORT)  # o_j lies in / on o_i
_FLAT = (R_PROX, R_DISJOINT)  # neither is an ancestor of the other


@dataclass(frozen=True)
class GopConfig:
    """Weights of seed 5.6.3 (mu in minutes) and the BP schedule."""

    mu: float = 12.0
    w_lt: float = 50.0
    w_cs: float = 50.0
    w_st: float = 150.0
    eps: float = 1e-3  # floor of every unary potential, so no relation is impossible a priori
    lc_floor: float = 1e-6  # the LC factor's value for an inconsistent triplet (0 in the seed)
    iterations: int = 50
    damping: float = 0.5
    tol: float = 1e-5


@dataclass(frozen=True)
class PairMemory:
    """What the KB remembers of an ordered pair (subject, object): LT counts and ST times."""

    counts: Mapping[str, int] = field(default_factory=dict)
    last_seen: Mapping[str, datetime] = field(default_factory=dict)


@dataclass(frozen=True)
class GopObject:
    """A node of the GOP graph: an object id and its ontology class."""

    id: str
    cls: str


def _compose(a: int, b: int) -> set[int]:
    """Allowed R_ik given R_ij = a and R_jk = b, read on a support forest (+ near / far)."""
    every = set(range(6))
    if a in _DOWN and b in _DOWN:  # k is an ancestor of j, j of i: i lies in / on k like j does
        return {b}
    if a in _UP and b in _UP:
        return {a}
    if a in _DOWN and b in _UP:  # j is an ancestor of both: siblings or a chain
        return every
    if a in _UP and b in _DOWN:  # i and k are both ancestors of j: a chain
        return set(_DOWN) | set(_UP)
    if a in _FLAT and b in _DOWN:  # k holds j; i is not related to j: k may hold i, i cannot hold k
        return set(_DOWN) | set(_FLAT)
    if a in _FLAT and b in _UP:  # j holds k, i unrelated to j: i cannot hold k nor lie on it
        return set(_FLAT)
    if a in _DOWN and b in _FLAT:  # j holds i, k unrelated to j
        return set(_FLAT)
    if a in _UP and b in _FLAT:  # i holds j, k unrelated to j: i may hold k
        return set(_UP) | set(_FLAT)
    return every  # flat and flat


def consistency_table() -> torch.Tensor:
    """F_LC as a {0, 1} table ``[6, 6, 6]`` indexed (R_ij, R_jk, R_ik), symmetric under relabelling.

    A triplet is consistent when the composition rule holds read from every one of the six
    orderings of the three objects (so the table does not depend on which object is "i").
    E.g. In(coke, box), On(box, counter) allows only On(coke, counter) (seed 5.6.3.3).
    """
    table = torch.zeros(6, 6, 6)
    inv = INVERSE_INDEX
    for a, b, c in itertools.product(range(6), repeat=3):
        # relations of the ordered pairs of objects (0, 1, 2) = (i, j, k)
        rel = {(0, 1): a, (1, 2): b, (0, 2): c}
        rel.update({(y, x): inv[r] for (x, y), r in list(rel.items())})
        ok = all(
            rel[(p, r)] in _compose(rel[(p, q)], rel[(q, r)]) for p, q, r in itertools.permutations(range(3))
        )
        table[a, b, c] = float(ok)
    return table


_LC = consistency_table()


@dataclass
class GopGraph:
    """The factor graph: variables = pairs, unary log potentials, triplets of variables.

    :param pairs: ``[(i, j)]`` with i < j, one per variable, V of them
    :param log_unary: shape ``[V, 6]``
    :param triplets: shape ``[T, 3]``, the variable indices of (R_ij, R_jk, R_ik)
    """

    objects: list[GopObject]
    pairs: list[tuple[int, int]]
    log_unary: torch.Tensor
    triplets: torch.Tensor
    log_lc: torch.Tensor

    def index(self, i: int, j: int) -> tuple[int, bool]:
        """Variable index of the pair (i, j) and whether it is stored inverted (i > j)."""
        a, b = (i, j) if i < j else (j, i)
        n = len(self.objects)
        v = a * n - a * (a + 1) // 2 + (b - a - 1)
        return v, i > j


def unary_potentials(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory],
    now: datetime,
    config: GopConfig,
) -> tuple[list[tuple[int, int]], torch.Tensor]:
    """CS + LT + ST unary potentials for every pair; returns (pairs, phi ``[V, 6]``).

    ``commonsense(ci, rel, cj) -> float`` is F_CS (``Catalog.commonsense``); ``memory`` maps an
    ordered id pair to its :class:`PairMemory`; a pair remembered the other way round is read
    through the inverse relations.
    """
    pairs = list(itertools.combinations(range(len(objects)), 2))
    phi = torch.full((len(pairs), 6), config.eps, dtype=torch.float64)
    for v, (i, j) in enumerate(pairs):
        oi, oj = objects[i], objects[j]
        cs = torch.tensor([float(commonsense(oi.cls, r, oj.cls)) for r in RELATIONS], dtype=torch.float64)
        if cs.sum() > 0:
            phi[v] += config.w_cs * cs / cs.sum()
        counts = torch.zeros(6, dtype=torch.float64)
        recent = torch.zeros(6, dtype=torch.float64)
        for key, flip in (((oi.id, oj.id), False), ((oj.id, oi.id), True)):
            mem = memory.get(key)
            if mem is None:
                continue
            for rel, n in mem.counts.items():
                r = RELATIONS.index(rel)
                counts[INVERSE_INDEX[r] if flip else r] += n
            for rel, when in mem.last_seen.items():
                r = RELATIONS.index(rel)
                r = INVERSE_INDEX[r] if flip else r
                dt_min = max((now - when).total_seconds(), 0.0) / 60.0
                recent[r] = max(recent[r].item(), math.exp(-dt_min / config.mu))  # eq. 5.4
        if counts.sum() > 0:
            phi[v] += config.w_lt * counts / counts.sum()
        phi[v] += config.w_st * recent
    return pairs, phi


def build_graph(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory] | None = None,
    now: datetime | None = None,
    config: GopConfig | None = None,
    triplets: Sequence[tuple[int, int, int]] | None = None,
) -> GopGraph:
    """The GOP factor graph of ``objects``; ``triplets`` (object index triples) default to all."""
    config = config or GopConfig()
    pairs, phi = unary_potentials(objects, commonsense, memory or {}, now or datetime.now(), config)
    graph = GopGraph(list(objects), pairs, phi.log(), torch.zeros(0, 3, dtype=torch.long), torch.empty(0))
    trip = triplets if triplets is not None else list(itertools.combinations(range(len(objects)), 3))
    rows = []
    for i, j, k in trip:
        i, j, k = sorted((i, j, k))
        rows.append([graph.index(i, j)[0], graph.index(j, k)[0], graph.index(i, k)[0]])
    graph.triplets = torch.tensor(rows, dtype=torch.long).reshape(-1, 3)
    graph.log_lc = _LC.to(torch.float64).clamp_min(config.lc_floor).log()
    return graph


def _normalise(log_m: torch.Tensor) -> torch.Tensor:
    return log_m - torch.logsumexp(log_m, dim=-1, keepdim=True)


def loopy_bp(graph: GopGraph, config: GopConfig | None = None) -> torch.Tensor:
    """Marginals ``B(R_ij)`` ``[V, 6]`` by damped loopy sum-product BP, vectorised over all factors.

    Messages factor -> variable ``[T, 3, 6]``; variable -> factor messages are the variable's
    belief divided by the incoming message (log domain). Exact on tree-shaped graphs.
    """
    config = config or GopConfig()
    v_count = graph.log_unary.shape[0]
    t = graph.triplets
    if t.shape[0] == 0:
        return _normalise(graph.log_unary).exp()
    lc = graph.log_lc.exp()  # [6, 6, 6]
    log_m = torch.zeros(t.shape[0], 3, 6, dtype=torch.float64)  # factor -> var
    flat = t.reshape(-1)
    for _ in range(config.iterations):
        log_b = graph.log_unary.clone().index_add_(0, flat, log_m.reshape(-1, 6))
        log_n = _normalise(log_b[t] - log_m)  # var -> factor, [T, 3, 6]
        n = log_n.exp()
        new = torch.stack(
            [
                torch.einsum("abc,tb,tc->ta", lc, n[:, 1], n[:, 2]),
                torch.einsum("abc,ta,tc->tb", lc, n[:, 0], n[:, 2]),
                torch.einsum("abc,ta,tb->tc", lc, n[:, 0], n[:, 1]),
            ],
            dim=1,
        )
        new = _normalise(new.clamp_min(1e-300).log())
        upd = _normalise(torch.logaddexp(new + math.log(1 - config.damping), log_m + math.log(config.damping)))
        delta = (upd.exp() - log_m.exp()).abs().max().item()
        log_m = upd
        if delta < config.tol:
            break
    log_b = graph.log_unary.clone().index_add_(0, flat, log_m.reshape(-1, 6))
    assert log_b.shape == (v_count, 6)
    return _normalise(log_b).exp()


def exact_marginals(graph: GopGraph) -> torch.Tensor:
    """Exact ``B(R_ij)`` ``[V, 6]`` from Pyro's parallel enumeration (small graphs only)."""
    import pyro
    import pyro.distributions as dist
    from pyro.infer import TraceEnum_ELBO, config_enumerate

    v_count = graph.log_unary.shape[0]
    if v_count > 20:
        raise ValueError(f"exact enumeration over {v_count} pair variables is too large")
    log_unary = graph.log_unary.to(torch.float64)
    log_lc = graph.log_lc.to(torch.float64)

    @config_enumerate
    def model() -> None:
        r = [pyro.sample(f"R_{v}", dist.Categorical(logits=log_unary[v])) for v in range(v_count)]
        for n, (a, b, c) in enumerate(graph.triplets.tolist()):
            pyro.factor(f"LC_{n}", log_lc[r[a], r[b], r[c]])

    def guide() -> None:
        return None

    elbo = TraceEnum_ELBO(max_plate_nesting=0)
    marg = elbo.compute_marginals(model, guide)
    out = torch.stack([marg[f"R_{v}"].probs.reshape(6) for v in range(v_count)])
    return out / out.sum(-1, keepdim=True)


@dataclass(frozen=True)
class GopBeliefs:
    """``B(R_ij)`` for every pair of ``ids``: ``beliefs`` ``[V, 6]`` over :data:`RELATIONS`."""

    ids: tuple[str, ...]
    pairs: tuple[tuple[int, int], ...]
    beliefs: torch.Tensor

    def of(self, a: str, b: str) -> torch.Tensor:
        """B(R_ab) ``[6]`` oriented "a R b" (inverted from the stored pair where needed)."""
        i, j = self.ids.index(a), self.ids.index(b)
        lo, hi = min(i, j), max(i, j)
        n = len(self.ids)
        v = lo * n - lo * (lo + 1) // 2 + (hi - lo - 1)
        b_v = self.beliefs[v]
        return b_v[list(INVERSE_INDEX)] if i > j else b_v

    def matrix(self) -> torch.Tensor:
        """All oriented beliefs as ``[N, N, 6]`` (the diagonal is Disjoint = 1, unused)."""
        n = len(self.ids)
        out = torch.zeros(n, n, 6, dtype=self.beliefs.dtype)
        out[..., R_DISJOINT] = 1.0
        for v, (i, j) in enumerate(self.pairs):
            out[i, j] = self.beliefs[v]
            out[j, i] = self.beliefs[v][list(INVERSE_INDEX)]
        return out


def gop_marginals(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory] | None = None,
    now: datetime | None = None,
    config: GopConfig | None = None,
    exact: bool = False,
) -> GopBeliefs:
    """Marginal beliefs B(R_ij) of all object pairs (seed 5.4.2) by loopy BP (or exactly)."""
    config = config or GopConfig()
    graph = build_graph(objects, commonsense, memory, now, config)
    beliefs = exact_marginals(graph) if exact else loopy_bp(graph, config)
    return GopBeliefs(tuple(o.id for o in objects), tuple(graph.pairs), beliefs.to(torch.float32))
