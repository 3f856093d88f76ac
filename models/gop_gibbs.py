"""GOP marginals by blocked Gibbs sampling over the factors traced from the model (seed 5.4.2).

The GOP joint (:func:`models.gop_model.gop_model`, Figure 5.4) is

    p(R) ∝ prod_ij phi(R_ij) * prod_ijk F_LC(R_ij, R_jk, R_ik),

with phi the source mixture of the pair (its source variable S summed out: ``phi(r) =
sum_s p(S = s) exp(CS + LT + ST)(s, r)``). Loopy and fractional BP over these factors are off
by up to 0.11 on the lounge's 9-object search graph (the box pairs: BP's In(coke, box) 0.17
against 0.28; docs/benchmarks.md, "Round 6 (15)"), so small and medium graphs are solved by
Markov chain Monte Carlo on the same traced tables instead:

- each sweep first updates LC triplets' three variables jointly (6^3 states) given the rest, a
  class of triplets at a time (``block_classes`` classes per sweep, in rotation) (:func:`block_classes`: no factor touches two triplets of
  a class); single-variable moves alone cannot leave a mode the near-hard F_LC walls in (a
  contradicting memory at 3 objects: one-site Gibbs off by 0.056 after 120 sweeps);
- then one variable at a time, a colour class at once (no two variables of one LC triplet share
  a colour), from the exact full conditional ``p(R_v | rest) ∝ phi_v(r) prod_{t ∋ v} F_LC(t)``;
- ``chains`` independent chains run as one batch, started at "every pair Disjoint" (a
  consistent state);
- the marginals are the Rao-Blackwellised average of the full conditionals over the sweeps
  after ``burn`` (lower variance than counting samples).

Deterministic for a given ``seed`` (a private numpy PCG64 generator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from models.gop_model import TracedFactors


@dataclass(frozen=True)
class GibbsConfig:
    """Chains, sweeps and burn-in of :func:`gibbs_marginals`."""

    chains: int = 256
    sweeps: int = 100
    burn: int = 20
    seed: int = 0
    init: int = 5  # the relation every chain starts from (Disjoint: consistent with every triplet)
    #: block (triplet) classes updated per sweep, in rotation (all of them on graphs of <= 4 objects;
    #: the lounge's 9 objects have 28 classes: the cost of a sweep is mostly these joint updates)
    block_classes: int = 6


def unary_log(traced: TracedFactors, kind: str = "R") -> torch.Tensor:
    """``[V, card]`` log phi of every ``kind`` variable: its own prior plus the pairwise
    (S, R) factors with the source variable S summed out (the mixture of the sources)."""
    prior_r = traced.variables[kind].to(torch.float64)
    prior_s = traced.variables.get("S")
    if prior_s is None:
        return prior_r
    joint = prior_s.to(torch.float64).unsqueeze(-1).expand(-1, -1, prior_r.shape[-1]).clone()  # [V, S, R]
    for f in traced.factors:
        if [name for name, _ in f.scope] == ["S", kind]:
            idx = f.scope[0][1]
            joint[idx] += f.table.to(torch.float64) if not f.shared else f.table.to(torch.float64).expand(len(idx), -1, -1)
    return prior_r + torch.logsumexp(joint, dim=1)


def _triplet_factor(traced: TracedFactors, kind: str) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(shared log table ``[c, c, c]``, scope ``[T, 3]``) of the factor over three ``kind`` variables."""
    for f in traced.factors:
        if [name for name, _ in f.scope] == [kind] * 3 and f.shared:
            return f.table.to(torch.float64), torch.stack([idx for _, idx in f.scope], dim=-1)
    return None


def colour_classes(scope: torch.Tensor, n_vars: int) -> list[torch.Tensor]:
    """Greedy colouring: variable index sets ``[P_c]`` such that no triplet holds two of one set."""
    neigh: list[set[int]] = [set() for _ in range(n_vars)]
    for a, b, c in scope.tolist():
        neigh[a].update((b, c))
        neigh[b].update((a, c))
        neigh[c].update((a, b))
    colour = [-1] * n_vars
    for v in range(n_vars):  # pure bookkeeping over the graph's structure, once per graph
        used = {colour[u] for u in neigh[v]}
        k = 0
        while k in used:
            k += 1
        colour[v] = k
    col = torch.tensor(colour, dtype=torch.long)
    return [torch.nonzero(col == k).reshape(-1) for k in range(int(col.max()) + 1)] if n_vars else []


def _class_entries(scope: torch.Tensor, members: torch.Tensor, n_vars: int):
    """For one colour class: (local row, position, other1, other2) of every (member, triplet) incidence."""
    local = torch.full((n_vars,), -1, dtype=torch.long)
    local[members] = torch.arange(len(members))
    rows, pos, o1, o2 = [], [], [], []
    others = ((1, 2), (0, 2), (0, 1))
    for p in range(3):
        hit = local[scope[:, p]] >= 0
        rows.append(local[scope[hit, p]])
        pos.append(torch.full((int(hit.sum()),), p, dtype=torch.long))
        o1.append(scope[hit, others[p][0]])
        o2.append(scope[hit, others[p][1]])
    return torch.cat(rows), torch.cat(pos), torch.cat(o1), torch.cat(o2)


def block_classes(scope: torch.Tensor, n_vars: int) -> list[torch.Tensor]:
    """Greedy colouring of the triplets: triplet index sets ``[Q_c]`` such that no variable of one
    triplet of a set is (or shares a triplet with) a variable of another: the triplets of a set
    are updated jointly and at once, each given everything outside it (exact block Gibbs)."""
    closed: list[set[int]] = [{v} for v in range(n_vars)]
    for a, b, c in scope.tolist():
        for v in (a, b, c):
            closed[v].update((a, b, c))
    blocked: list[set[int]] = []  # per class: every variable a member reaches
    members: list[list[int]] = []
    for t, row in enumerate(scope.tolist()):
        k = next((k for k, bl in enumerate(blocked) if not bl.intersection(row)), len(blocked))
        if k == len(blocked):
            blocked.append(set())
            members.append([])
        members[k].append(t)
        for v in row:
            blocked[k].update(closed[v])
    return [torch.tensor(m, dtype=torch.long) for m in members]


def _block_entries(scope: torch.Tensor, block: torch.Tensor, n_vars: int):
    """For one block class: the incidences (local row in ``[3 Q]``, position, other1, other2) of its
    variables (the blocks' R_ij, then R_jk, then R_ik) in every triplet but their own block's."""
    own = torch.full((n_vars,), -1, dtype=torch.long)
    members = scope[block].T.reshape(-1)  # [3 Q]
    own[members] = block.repeat(3)
    local = torch.full((n_vars,), -1, dtype=torch.long)
    local[members] = torch.arange(len(members))
    rows, pos, o1, o2 = [], [], [], []
    others = ((1, 2), (0, 2), (0, 1))
    tid = torch.arange(scope.shape[0])
    for p in range(3):
        hit = (local[scope[:, p]] >= 0) & (own[scope[:, p]] != tid)
        rows.append(local[scope[hit, p]])
        pos.append(torch.full((int(hit.sum()),), p, dtype=torch.long))
        o1.append(scope[hit, others[p][0]])
        o2.append(scope[hit, others[p][1]])
    return members, torch.cat(rows), torch.cat(pos), torch.cat(o1), torch.cat(o2)


def gibbs_marginals(traced: TracedFactors, config: GibbsConfig | None = None, kind: str = "R") -> torch.Tensor:
    """Marginals ``[V, card]`` of the ``kind`` variables by blocked Gibbs sampling (module docstring)."""
    cfg = config or GibbsConfig()
    unary = unary_log(traced, kind)  # [V, c]
    n_vars, card = unary.shape
    if n_vars == 0:
        return unary.exp()
    trip = _triplet_factor(traced, kind)
    if trip is None:
        return torch.softmax(unary, dim=-1)
    table, scope = trip
    # numpy, single-threaded: many tiny array operations per sweep, where torch's per-op and
    # intra-op threading overhead dominate on a loaded machine
    # the table read with the updated variable last, for each of its three positions: [3, c, c, c]
    by_pos = torch.stack([table.permute(1, 2, 0), table.permute(0, 2, 1), table]).numpy()
    flat = by_pos.reshape(-1, card)  # row (pos * c + x_other1) * c + x_other2
    classes = []
    for m in colour_classes(scope, n_vars):
        rows, pos, o1, o2 = (t.numpy() for t in _class_entries(scope, m, n_vars))
        incidence = np.zeros((len(m), len(rows)))  # [P, E]: which member each incidence belongs to
        incidence[rows, np.arange(len(rows))] = 1.0
        classes.append((m.numpy(), incidence, pos * card * card, o1, o2))
    blocks = []
    for blk in block_classes(scope, n_vars):
        members, rows, pos, o1, o2 = (t.numpy() for t in _block_entries(scope, blk, n_vars))
        incidence = np.zeros((len(members), len(rows)))
        incidence[rows, np.arange(len(rows))] = 1.0
        blocks.append((members, len(blk), incidence, pos * card * card, o1, o2))
    lc = table.numpy()
    un = unary.numpy()
    rng = np.random.Generator(np.random.PCG64(cfg.seed))
    x = np.full((cfg.chains, n_vars), cfg.init, dtype=np.int64)
    acc = np.zeros((n_vars, card))
    kept = np.zeros((n_vars, 1))
    stride = max(1, -(-len(blocks) // cfg.block_classes))  # ceil: each sweep a 1/stride share of the block classes
    for sweep in range(cfg.sweeps):
        keep = sweep >= cfg.burn
        for members, q, incidence, pos, o1, o2 in blocks[sweep % stride::stride]:
            # each block's three variables jointly, given everything outside it: [C, Q, c^3]
            side = un[members] + incidence @ flat[pos + x[:, o1] * card + x[:, o2]]  # [C, 3 Q, c]
            a, b, c = side[:, :q], side[:, q:2 * q], side[:, 2 * q:]
            lp = (a[..., :, None, None] + b[..., None, :, None] + c[..., None, None, :] + lc).reshape(cfg.chains, q, -1)
            e = np.exp(lp - lp.max(-1, keepdims=True))
            z = e.sum(-1, keepdims=True)
            u = rng.random((cfg.chains, q, 1)) * z
            k = np.minimum((np.cumsum(e, -1) < u).sum(-1), card**3 - 1)  # [C, Q]
            x[:, members] = np.concatenate([k // (card * card), (k // card) % card, k % card], axis=1)
            if keep:
                p = (e / z).reshape(cfg.chains, q, card, card, card).sum(0)  # [Q, c, c, c]
                acc[members] += np.concatenate([p.sum((2, 3)), p.sum((1, 3)), p.sum((1, 2))])
                kept[members] += cfg.chains
        for members, incidence, pos, o1, o2 in classes:
            # log p(R_v | rest) of every member: phi_v plus every incident triplet's F_LC   [C, P, c]
            lp = un[members] + incidence @ flat[pos + x[:, o1] * card + x[:, o2]]
            e = np.exp(lp - lp.max(-1, keepdims=True))
            z = e.sum(-1, keepdims=True)
            u = rng.random((cfg.chains, len(members), 1)) * z
            x[:, members] = np.minimum((np.cumsum(e, -1) < u).sum(-1), card - 1)
            if keep:
                acc[members] += (e / z).sum(0)
                kept[members] += cfg.chains
    return torch.from_numpy(acc / kept)
