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

The joint distribution is one Pyro program, :func:`models.gop_model.gop_model` (a
``pyro.sample`` per pair relation, ``pyro.factor`` for CS, LT, ST and each LC triplet).
Marginals ``B(R_ij)`` come from blocked Gibbs sampling over the factors traced from it for graphs
of up to ``GopConfig.gibbs_objects`` objects (:mod:`models.gop_gibbs`; 12 by default, see there), else from vectorised loopy
belief propagation over the same factors (:mod:`models.gop_bp`; fractional BP with ``GopConfig.rho < 1``, conditioned on
``GopConfig.clamp`` pair variables by :mod:`models.gop_clamp`); :func:`exact_marginals` computes them exactly by Pyro's parallel
enumeration of the same model, for small graphs and for the tests.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime

import torch

from models.gop_bp import BpRun, run_bp
from models.gop_bp import exact_marginals as enum_marginals
from models.gop_gibbs import GibbsConfig, gibbs_marginals
from models.gop_model import GopData, trace_factors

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
    tol: float = 1e-5  # max change of any BP message (probabilities) that stops the iterations
    # The default is loopy BP (rho 1, no clamped pair). Fractional BP (rho 0.75) conditioned on up to 3
    # pair variables within a budget of 10^4 factor copies (``GopConfig(rho=0.75, clamp=3)``) is the more
    # accurate: on the small graphs of ``srp bench gop`` (3-5 objects, four input families) its worst
    # marginal error against exact is 0.045 (loopy BP: 0.27). It was the default for one merge and the
    # README's lounge find fell from 19/20 to 17/20 seeds (seed 0: 37 views instead of 9) on the same code,
    # so the search's production path keeps loopy BP until the search is retuned on it (docs/benchmarks.md).
    rho: float = 1.0  # counting number of every LC triplet in fractional BP (1: loopy BP, the Bethe free energy)
    clamp: int = 0  # pair variables BP is conditioned on (models.gop_clamp; 6^clamp BP runs in one): 0 = plain BP
    # with clamp_budget > 0, ``clamp`` is a ceiling: BP is conditioned on the most pair variables k <= clamp
    # whose 6^k conditioned copies keep 6^k * (factors of the graph) <= clamp_budget (small graphs get the
    # conditioning, large ones plain BP at the same cost as before; models.gop_clamp.budget_clamp)
    clamp_budget: int = 10_000
    # graphs of at most ``gibbs_objects`` objects (the search graphs: the lounge's has 9) are solved by blocked
    # Gibbs sampling over the same traced factors (models.gop_gibbs), larger ones by the BP above: BP is off by
    # up to 0.11 on the lounge's graph (In(coke, box) 0.17 against 0.28) and by 0.27 on small uniform-random
    # graphs; the sampler costs ~4 CPU-s at 10 objects, ~23 at 20 (BP: 0.07 / 0.16), hence the bound;
    # 0 turns the sampler off (BP everywhere). 12 is the default since round 11 (15g2): with SlimConfig's
    # unlocated_boxes and chain_supports (a box and its supporter one chain in eq. 5.3's product) the empty-KB
    # lounge find is 19/20 on seeds 0-19 and the familiar lounge is faster informed for all five targets
    # (docs/benchmarks.md, GOP chapter, "Round 11 (15g2)"); before, the search lost with the sampler's prior
    # (round 10: 18/20 with the sampler, 20/20 with BP; round 11 (15g): the familiar coke lost seed 3)
    gibbs_objects: int = 12
    gibbs: GibbsConfig = GibbsConfig()
    #: F_LT counts the Disjoint observations the memory implies (:func:`implied_disjoint`); False: only the
    #: relations the KB recorded (every remembered supporter then has F_LT(On) = 1, however rarely seen)
    implied_disjoint: bool = True


@dataclass(frozen=True)
class PairMemory:
    """What the KB remembers of an ordered pair (subject, object): LT counts and ST times."""

    counts: Mapping[str, int] = field(default_factory=dict)
    last_seen: Mapping[str, datetime] = field(default_factory=dict)


@dataclass(frozen=True)
class GopObject:
    """A node of the GOP graph: an object id and its ontology class; ``container``: an open container (a box),
    whose contents a map may not see (no Disjoint is implied for its pairs, :func:`implied_disjoint`);
    ``mapped``: an object the KB's map holds."""

    id: str
    cls: str
    container: bool = False
    #: the map that wrote the memory saw this object (the KB holds it): its pairs the memory lacks are
    #: implied Disjoint like those of an object with records (:func:`implied_disjoint`)
    mapped: bool = False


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
    """One GOP graph: its objects, pair variables, triplets and the tables of :func:`gop_model`.

    :param pairs: ``[(i, j)]`` with i < j, one per variable, V of them
    :param triplets: shape ``[T, 3]``, the variable indices of (R_ij, R_jk, R_ik)
    :param data: the model's tables (:class:`models.gop_model.GopData`)
    """

    objects: list[GopObject]
    pairs: list[tuple[int, int]]
    triplets: torch.Tensor
    data: GopData

    def index(self, i: int, j: int) -> tuple[int, bool]:
        """Variable index of the pair (i, j) and whether it is stored inverted (i > j)."""
        a, b = (i, j) if i < j else (j, i)
        return _pair_index(a, b, len(self.objects)), i > j


def _pair_index(a: torch.Tensor | int, b: torch.Tensor | int, n: int) -> torch.Tensor | int:
    """Index of the pair (a, b), a < b, in ``itertools.combinations(range(n), 2)`` order."""
    return a * n - a * (a + 1) // 2 + (b - a - 1)


def source_tables(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory],
    now: datetime,
    config: GopConfig,
) -> tuple[torch.Tensor, torch.Tensor]:
    """F_CS, F_LT, F_ST of every pair as the source mixture of :mod:`models.gop_model`.

    Returns (source_logits ``[V, 4]``, source_log ``[V, 3, 6]``). ``commonsense(ci, rel, cj)``
    is F_CS (``Catalog.commonsense``), asked once per class pair; ``memory`` maps an ordered id
    pair to its :class:`PairMemory` (a pair remembered the other way round is read through the
    inverse relations); F_ST = exp(-dt / mu) (eq. 5.4), the latest sighting of each relation.
    """
    n = len(objects)
    pairs = torch.combinations(torch.arange(n), 2).reshape(-1, 2)
    v = pairs.shape[0]
    f64 = torch.float64
    # F_CS per class pair, then gathered for every object pair
    names = sorted({o.cls for o in objects})
    code = torch.tensor([names.index(o.cls) for o in objects], dtype=torch.long)
    key = code[pairs[:, 0]] * len(names) + code[pairs[:, 1]]
    uniq, inv = torch.unique(key, return_inverse=True)
    cs_u = torch.tensor([[float(commonsense(names[int(k) // len(names)], r, names[int(k) % len(names)]))
                          for r in RELATIONS] for k in uniq.tolist()], dtype=f64).reshape(-1, 6)
    cs = cs_u[inv] if v else torch.zeros(0, 6, dtype=f64)
    counts = torch.zeros(v, 6, dtype=f64)
    recent = torch.zeros(v, 6, dtype=f64)
    where = {o.id: k for k, o in enumerate(objects)}
    inverse = list(INVERSE_INDEX)
    for (a, b), mem in memory.items():  # the KB's sparse memories, not the pairs
        if a not in where or b not in where or a == b:
            continue
        i, j = where[a], where[b]
        flip = i > j
        var = _pair_index(min(i, j), max(i, j), n)
        for rel, c in mem.counts.items():
            r = RELATIONS.index(rel)
            counts[var, inverse[r] if flip else r] += c
        for rel, when in mem.last_seen.items():
            r = RELATIONS.index(rel)
            r = inverse[r] if flip else r
            dt_min = max((now - when).total_seconds(), 0.0) / 60.0
            recent[var, r] = max(float(recent[var, r]), math.exp(-dt_min / config.mu))  # eq. 5.4
    if config.implied_disjoint and v:
        hidden = torch.tensor([o.container for o in objects], dtype=torch.bool)
        mapped = torch.tensor([o.mapped for o in objects], dtype=torch.bool)
        counts[:, R_DISJOINT] += implied_disjoint(pairs, counts, n, hidden, mapped)
    weights = torch.stack([torch.full((v,), 6.0 * config.eps, dtype=f64),
                           config.w_cs * (cs.sum(-1) > 0).to(f64),
                           config.w_lt * (counts.sum(-1) > 0).to(f64),
                           config.w_st * recent.sum(-1)], dim=-1)
    tiny = 1e-300
    dists = torch.stack([src / src.sum(-1, keepdim=True).clamp_min(tiny) for src in (cs, counts, recent)], dim=1)
    return weights.clamp_min(tiny).log(), (6.0 * dists).clamp_min(tiny).log()


def implied_disjoint(pairs: torch.Tensor, counts: torch.Tensor, n: int, hidden: torch.Tensor | None = None,
                     mapped: torch.Tensor | None = None) -> torch.Tensor:
    """The Disjoint observations ``[V]`` the memory implies but a map does not write (F_LT's frequency
    among all past observations of the pair, seed 5.4.2): S_a, the times object a was seen lying in or
    on a graph object (its In / On counts, read through each pair's orientation), less the pair's own
    recorded relations; the larger of the two objects' remainders, for pairs of objects the memory holds
    both of (a never-seen object implies nothing; ``mapped`` ``[n]``: objects the map saw though no pair of this
    graph recorded them, a conference room's counter the coke was never on) and neither ``hidden`` ``[n]`` (an open container: a coke in
    the box on the lounge's counter, there 3 visits in 10, was never mapped there). A target seen on the table 5 of its
    10 sightings then has F_LT(On(target, table)) = 0.5, not 1, and one seen once on a far counter 0.1.
    ``pairs`` ``[V, 2]`` (i < j), ``counts`` ``[V, 6]`` oriented "o_i r o_j"."""
    down_i = counts[:, R_IN] + counts[:, R_ON]  # o_i lies in / on o_j
    down_j = counts[:, R_CONTAIN] + counts[:, R_SUPPORT]  # o_j lies in / on o_i
    seen = torch.zeros(n, dtype=counts.dtype).index_add_(0, pairs[:, 0], down_i).index_add_(0, pairs[:, 1], down_j)
    total = counts.sum(-1)
    known = torch.zeros(n, dtype=counts.dtype).index_add_(0, pairs[:, 0], total).index_add_(0, pairs[:, 1], total) > 0
    if mapped is not None:
        known |= mapped
    both = known[pairs[:, 0]] & known[pairs[:, 1]]  # a pair is observed only when both objects were ever seen
    if hidden is not None:  # what lies in an open container a map may not have seen: nothing implied
        both &= ~(hidden[pairs[:, 0]] | hidden[pairs[:, 1]])
    return torch.where(both, (torch.maximum(seen[pairs[:, 0]], seen[pairs[:, 1]]) - total).clamp_min(0.0), 0.0)


def build_graph(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory] | None = None,
    now: datetime | None = None,
    config: GopConfig | None = None,
    triplets: Sequence[tuple[int, int, int]] | None = None,
) -> GopGraph:
    """The GOP graph of ``objects``; ``triplets`` (object index triples) default to all."""
    config = config or GopConfig()
    n = len(objects)
    logits, source_log = source_tables(objects, commonsense, memory or {}, now or datetime.now(), config)
    if triplets is None:
        trip = torch.combinations(torch.arange(n), 3).reshape(-1, 3)
    else:
        trip = torch.tensor([sorted(t) for t in triplets], dtype=torch.long).reshape(-1, 3)
    i, j, k = trip.unbind(-1)
    rows = torch.stack([_pair_index(i, j, n), _pair_index(j, k, n), _pair_index(i, k, n)], dim=-1)
    pairs = torch.combinations(torch.arange(n), 2).reshape(-1, 2)
    log_lc = _LC.to(torch.float64).clamp_min(config.lc_floor).log()
    data = GopData(pairs, rows, logits, source_log, log_lc)
    return GopGraph(list(objects), [tuple(p) for p in pairs.tolist()], rows, data)


def loopy_bp(graph: GopGraph, config: GopConfig | None = None) -> torch.Tensor:
    """Marginals ``B(R_ij)`` ``[V, 6]`` by damped loopy BP over the factors traced from the model."""
    return bp_run(graph, config).marginals["R"]


def bp_run(graph: GopGraph, config: GopConfig | None = None) -> BpRun:
    """The BP run of :func:`loopy_bp` (marginals of every variable kind, iterations, last change)."""
    config = config or GopConfig()
    if graph.data.num_pairs == 0:
        return BpRun({"R": torch.zeros(0, 6, dtype=torch.float64)}, 0, 0.0, True)
    traced = trace_factors(graph.data)
    clamp = config.clamp
    if clamp > 0 and config.clamp_budget > 0:
        from models.gop_clamp import budget_clamp

        clamp = budget_clamp(traced, clamp, config.clamp_budget)
    if clamp > 0:
        from models.gop_clamp import clamped_bp

        return clamped_bp(traced, clamp, "R", config.iterations, config.damping, config.tol, rho=config.rho)
    return run_bp(traced, config.iterations, config.damping, config.tol, rho=config.rho)


def production_marginals(graph: GopGraph, config: GopConfig | None = None) -> torch.Tensor:
    """``B(R_ij)`` ``[V, 6]`` as ``srp where`` / ``srp find`` compute them: blocked Gibbs sampling over
    the traced factors for graphs of at most ``config.gibbs_objects`` objects, :func:`loopy_bp` beyond."""
    config = config or GopConfig()
    if graph.data.num_pairs and len(graph.objects) <= config.gibbs_objects:
        return gibbs_marginals(trace_factors(graph.data), config.gibbs)
    return loopy_bp(graph, config)


def exact_marginals(graph: GopGraph) -> torch.Tensor:
    """Exact ``B(R_ij)`` ``[V, 6]`` from Pyro's parallel enumeration of the model (small graphs)."""
    return enum_marginals(graph.data)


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
        if self.pairs:
            i, j = torch.tensor(self.pairs, dtype=torch.long).unbind(-1)
            out[i, j] = self.beliefs
            out[j, i] = self.beliefs[:, list(INVERSE_INDEX)]
        return out


def gop_marginals(
    objects: Sequence[GopObject],
    commonsense: callable,
    memory: Mapping[tuple[str, str], PairMemory] | None = None,
    now: datetime | None = None,
    config: GopConfig | None = None,
    exact: bool = False,
) -> GopBeliefs:
    """Marginal beliefs B(R_ij) of all object pairs (seed 5.4.2): :func:`production_marginals` (or exact)."""
    config = config or GopConfig()
    graph = build_graph(objects, commonsense, memory, now, config)
    beliefs = exact_marginals(graph) if exact else production_marginals(graph, config)
    return GopBeliefs(tuple(o.id for o in objects), tuple(graph.pairs), beliefs.to(torch.float32))
