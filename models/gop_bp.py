"""Inference on the GOP model (:mod:`models.gop_model`): loopy BP on its traced factors, and exact
marginals by Pyro's enumeration of the same model.

Loopy belief propagation (sum-product, seed 5.4.2 "inference on the factor graph"): for a factor
f and a variable x in its scope,

    m_{f->x}(x) ∝ sum_{x_f \\ x} F(x_f) prod_{y in f, y != x} n_{y->f}(y),
    n_{y->f}(y) ∝ prior(y) prod_{g ∋ y, g != f} m_{g->y}(y),     B(x) ∝ prior(x) prod_f m_{f->x}(x),

vectorised over all factors of a kind (one batched contraction per kind and scope slot), all
messages updated at once (flooding), damped. Exact on tree-shaped graphs.

Fractional BP (Wiegerinck & Heskes 2003): every factor f of two or more variables gets a
counting number ``rho`` in the free energy, ``F = sum_f rho (<E_f> - H_f) + sum_i (1 - rho d_i) H_i``
(``rho = 1``: the Bethe free energy above). Its fixed points are those of

    m_{f->x}(x) ∝ sum_{x_f \\ x} F(x_f)^{1/rho} prod_{y in f, y != x} B(y) / m_{f->y}(y),
    B(x) ∝ prior(x) prod_f m_{f->x}(x)^rho.

On GOP's complete triplet graphs the Bethe entropy counts each pair variable's evidence too often
(each pair sits in n - 2 short loops of LC triplets) and BP is overconfident; ``rho < 1`` weighs
each triplet's entropy less (measured in ``srp bench gop``).
"""

from __future__ import annotations

import string
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import torch

from models.gop_model import FactorSpec, GopData, TracedFactors, gop_model


def _normalise(log_m: torch.Tensor) -> torch.Tensor:
    return log_m - torch.logsumexp(log_m, dim=-1, keepdim=True)


def _message(table: torch.Tensor, shared: bool, slot: int, incoming: list[torch.Tensor]) -> torch.Tensor:
    """sum over the other slots of ``exp(table) * prod incoming``: ``[F, card_slot]`` (probabilities).

    ``table`` holds potentials (not logs); ``incoming`` the normalised messages ``[F, card]`` of
    the other slots, in slot order.
    """
    arity = len(incoming) + 1
    letters = string.ascii_lowercase[:arity]
    others = [c for k, c in enumerate(letters) if k != slot]
    if shared and arity <= 3:
        # the shared table against the other slots' messages, one matrix product at a time
        others_k = [k for k in range(arity) if k != slot]
        if arity == 2:
            return incoming[0] @ table.permute(others_k[0], slot)
        o1, o2 = others_k
        mat = table.permute(o2, slot, o1).reshape(table.shape[o2], -1)  # [c_o2, c_slot * c_o1]
        part = (incoming[1] @ mat).view(-1, table.shape[slot], table.shape[o1])
        return torch.bmm(part, incoming[0].unsqueeze(-1)).squeeze(-1)
    if shared:
        table = table.expand(incoming[0].shape[0], *table.shape)
    spec = "z" + letters + "," + ",".join("z" + c for c in others) + "->z" + letters[slot]
    return torch.einsum(spec, table, *incoming)


def _same_scope(a: FactorSpec, b: FactorSpec) -> bool:
    return len(a.scope) == len(b.scope) and all(
        na == nb and ia.shape == ib.shape and bool(torch.equal(ia, ib))
        for (na, ia), (nb, ib) in zip(a.scope, b.scope, strict=True))


def _merge_same_scope(factors: tuple[FactorSpec, ...]) -> list[FactorSpec]:
    """Factor kinds over the very same variables, multiplied into one (exact): CS, LT and ST all
    sit on (S_ij, R_ij), and three parallel factors between two variables would be a loop."""
    out: list[FactorSpec] = []
    for f in factors:
        for k, g in enumerate(out):
            if _same_scope(f, g):
                shape = (f.count, *f.table.shape[-len(f.scope):])
                table = g.table.expand(shape) + f.table.expand(shape)
                out[k] = FactorSpec(f"{g.name}*{f.name}", table, g.scope)
                break
        else:
            out.append(f)
    return out


@contextmanager
def _one_thread() -> Iterator[None]:
    """Small batched ops: intra-op threads only add overhead (and contend on a shared machine)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


@dataclass(frozen=True)
class BpRun:
    """What a BP run gives: ``marginals`` ``{variable kind: [n, card]}``, the ``iterations`` run,
    the last max message change ``delta`` and whether it fell below ``tol`` (``converged``)."""

    marginals: dict[str, torch.Tensor]
    iterations: int
    delta: float
    converged: bool
    state: BpState | None = None


@dataclass(frozen=True)
class BpState:
    """The messages at the end of a BP run, for its (fractional) Bethe free energy
    (:func:`models.gop_clamp.bethe_log_z`): the log ``prior`` of each variable kind, the factors of
    two or more variables (``loops``), their slot ``groups``, the variables each group reads
    (``index`` ``[F, slots]``), the messages ``msgs`` ``[F, slots, card]`` and each factor's ``rhos``."""

    prior: dict[str, torch.Tensor]
    loops: list[FactorSpec]
    groups: list[list[list[int]]]
    index: list[list[torch.Tensor]]
    msgs: list[list[torch.Tensor]]
    rhos: list[float]


def loopy_bp(traced: TracedFactors, iterations: int = 50, damping: float = 0.5,
             tol: float = 1e-3, dtype: torch.dtype = torch.float32, rho: float = 1.0) -> dict[str, torch.Tensor]:
    """Marginals ``{variable kind: [n, card]}`` of the traced model by damped (fractional) loopy BP."""
    return run_bp(traced, iterations, damping, tol, dtype, rho).marginals


def run_bp(traced: TracedFactors, iterations: int = 50, damping: float = 0.5, tol: float = 1e-3,
           dtype: torch.dtype = torch.float32, rho: float = 1.0) -> BpRun:
    """Damped (fractional, counting number ``rho``) loopy BP on the traced factors.

    Beliefs are kept in the log domain (a variable may sit in hundreds of factors); the
    messages themselves are normalised probabilities, damped as ``(1 - d) new + d old``.
    """
    if not rho > 0.0:
        raise ValueError(f"the counting number rho must be positive, not {rho}")
    with _one_thread():
        return _loopy_bp(traced, iterations, damping, tol, dtype, rho)


def _loopy_bp(traced: TracedFactors, iterations: int, damping: float, tol: float,
              dtype: torch.dtype, rho: float) -> BpRun:
    tiny = torch.finfo(dtype).tiny
    floor = torch.finfo(dtype).eps ** 2  # no message is exactly 0 (each belief / message ratio stays finite)
    prior = {name: lp.to(dtype, copy=True) for name, lp in traced.variables.items()}
    loops: list[FactorSpec] = []
    for f in _merge_same_scope(traced.factors):
        if len(f.scope) == 1:  # a unary factor is its own message, fixed
            name, idx = f.scope[0]
            tab = f.table.expand(f.count, -1) if f.shared else f.table
            prior[name].index_add_(0, idx, tab.to(dtype))
        else:
            loops.append(f)
    rhos = _counting_numbers(loops, {name: lp.shape[0] for name, lp in prior.items()}, rho)
    tables = [f.table.to(dtype).exp() if r == 1.0 else (f.table.to(torch.float64) / r).exp().to(dtype)
              for f, r in zip(loops, rhos, strict=True)]  # F^(1/rho)
    # the slots of a factor over one variable kind (LC: three R) are stacked, [F, slots, card]:
    # one gather, one division, one normalisation for all of them
    groups = [_slot_groups(f) for f in loops]
    msgs = [[torch.full((f.count, len(g), prior[f.scope[g[0]][0]].shape[1]), 1.0 / prior[f.scope[g[0]][0]].shape[1],
                        dtype=dtype) for g in gs] for f, gs in zip(loops, groups, strict=True)]
    index = [[torch.stack([f.scope[s][1] for s in g], dim=-1) for g in gs] for f, gs in zip(loops, groups, strict=True)]
    log_msgs = [[r * m.log() for m in ms] for ms, r in zip(msgs, rhos, strict=True)]  # rho log m: a belief's share

    def beliefs() -> dict[str, torch.Tensor]:
        log_b = {name: lp.clone() for name, lp in prior.items()}
        for f, gs, idx, lms in zip(loops, groups, index, log_msgs, strict=True):
            for g, ix, lm in zip(gs, idx, lms, strict=True):
                log_b[f.scope[g[0]][0]].index_add_(0, ix.reshape(-1), lm.reshape(-1, lm.shape[-1]))
        return log_b

    done, delta = 0, float("inf")
    for _ in range(iterations):
        b = {name: torch.softmax(lb, dim=-1).clamp_min(tiny) for name, lb in beliefs().items()}
        delta = 0.0
        for k, (f, tab, gs) in enumerate(zip(loops, tables, groups, strict=True)):
            # variable -> factor: the belief without this factor's own message
            n: list[torch.Tensor] = [torch.empty(0)] * len(f.scope)
            for g, ix, m in zip(gs, index[k], msgs[k], strict=True):
                q = b[f.scope[g[0]][0]][ix] / m  # n = B / m (fractional BP too: not B / m^rho)
                q = q / q.sum(-1, keepdim=True)
                for pos, slot in enumerate(g):
                    n[slot] = q[:, pos]
            for gi, g in enumerate(gs):
                new = torch.stack([_message(tab, f.shared, s, n[:s] + n[s + 1:]) for s in g], dim=1)
                new = new / new.sum(-1, keepdim=True).clamp_min(tiny)
                new = ((1.0 - damping) * new + damping * msgs[k][gi]).clamp_min(floor)
                delta = max(delta, float((new - msgs[k][gi]).abs().max()))
                msgs[k][gi] = new
                log_msgs[k][gi] = rhos[k] * new.log()
        done += 1
        if delta < tol:
            break
    state = BpState(prior, loops, groups, index, msgs, rhos)
    return BpRun({name: torch.softmax(lb, dim=-1) for name, lb in beliefs().items()}, done, delta, delta < tol, state)


def _counting_numbers(loops: list[FactorSpec], sizes: dict[str, int], rho: float) -> list[float]:
    """Each factor kind's counting number: ``rho``, except 1 (exact) on a tree-shaped factor graph
    and for a pendant kind (every factor with at most one variable that any other factor reads:
    the CS, LT, ST factors on a source variable S_ij, which nothing else touches)."""
    if rho == 1.0 or _is_forest(loops, sizes):
        return [1.0] * len(loops)
    uses = {name: torch.zeros(n, dtype=torch.long) for name, n in sizes.items()}
    for f in loops:
        for name, idx in f.scope:
            uses[name].index_add_(0, idx, torch.ones_like(idx))
    out = []
    for f in loops:
        shared = sum((uses[name][idx] > 1).long() for name, idx in f.scope)
        out.append(1.0 if bool((shared <= 1).all()) else rho)
    return out


def _is_forest(factors: list[FactorSpec], sizes: dict[str, int]) -> bool:
    """Whether the factor graph (variables and the factors of two or more of them) has no cycle:
    a graph is a forest iff edges = nodes - connected components."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    offset, start = {}, 0
    for name, n in sizes.items():
        offset[name], start = start, start + n
    rows, cols = [], []
    for f in factors:
        node = torch.arange(f.count) + start
        start += f.count
        for name, idx in f.scope:
            rows.append(node)
            cols.append(idx + offset[name])
    if not rows:
        return True
    r, c = torch.cat(rows).numpy(), torch.cat(cols).numpy()
    graph = coo_matrix((torch.ones(r.shape[0]).numpy(), (r, c)), shape=(start, start)).tocsr()
    if graph.nnz != r.shape[0]:  # a factor over one variable twice: two parallel edges, a cycle
        return False
    comps, _ = connected_components(graph, directed=False)
    return r.shape[0] == start - comps


def _slot_groups(f: FactorSpec) -> list[list[int]]:
    """The factor's slots, those over the same variable kind together (in slot order)."""
    out: dict[str, list[int]] = {}
    for s, (name, _idx) in enumerate(f.scope):
        out.setdefault(name, []).append(s)
    return list(out.values())


def contract_marginals(traced: TracedFactors) -> dict[str, torch.Tensor]:
    """Exact marginals of the traced model by variable elimination: one ``torch.einsum`` (path
    from opt_einsum) per variable over every traced table. Small graphs only (one einsum
    symbol per variable, 52 at most)."""
    symbols: dict[tuple[str, int], str] = {}
    letters = iter(string.ascii_letters)

    def sym(name: str, k: int) -> str:
        if (name, k) not in symbols:
            try:
                symbols[(name, k)] = next(letters)
            except StopIteration:
                raise ValueError("too many variables for exact contraction") from None
        return symbols[(name, k)]

    terms, operands = [], []
    for name, lp in traced.variables.items():
        for k in range(lp.shape[0]):
            terms.append(sym(name, k))
            operands.append(torch.softmax(lp[k], -1))  # a constant factor: does not change marginals
    for f in traced.factors:
        idx = torch.stack([i for _, i in f.scope], dim=-1).tolist()
        pot = f.table.exp()
        for e, row in enumerate(idx):
            terms.append("".join(sym(name, k) for (name, _), k in zip(f.scope, row, strict=True)))
            operands.append(pot if f.shared else pot[e])
    result: dict[str, list[torch.Tensor]] = {}
    with _one_thread():
        for (name, _k), out in symbols.items():
            m = torch.einsum(",".join(terms) + "->" + out, *operands)
            result.setdefault(name, []).append(m / m.sum())
    return {name: torch.stack(v) for name, v in result.items()}


def exact_marginals(data: GopData, max_pairs: int = 10) -> torch.Tensor:
    """Exact ``B(R_ij)`` ``[V, 6]``: Pyro's parallel enumeration of the sequential model
    (``TraceEnum_ELBO.compute_marginals``; small graphs only, one tensor dimension per site)."""
    from pyro.infer import TraceEnum_ELBO

    v = data.num_pairs
    if v > max_pairs:
        raise ValueError(f"exact enumeration over {v} pair variables is too large (at most {max_pairs})")

    def model() -> None:
        gop_model(data, vectorised=False)

    def guide() -> None:
        return None

    marg = TraceEnum_ELBO(max_plate_nesting=0).compute_marginals(model, guide)
    out = torch.stack([marg[f"R_{k}"].probs.reshape(6) for k in range(v)])
    return out / out.sum(-1, keepdim=True)
