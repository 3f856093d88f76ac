"""Conditioned (clamped) fractional BP on the factors traced from the GOP model (issue 15).

The partition function splits over the joint values ``c`` of k chosen variables,
``Z = sum_c Z(x_K = c)``. Each conditioned ``Z(c)`` is approximated by the fractional Bethe free
energy of BP run with ``x_K = c`` (:mod:`models.gop_bp`), and the marginals are the conditioned BP
marginals mixed by those weights (Eaton & Ghahramani 2009, "Choosing a variable to clamp";
Weller & Jebara 2014, "Clamping variables and approximate inference"):

    B(x) ≈ sum_c w_c B_c(x),    w_c ∝ Z_rho(c),
    log Z_rho = sum_f (<log F_f>_{b_f} + rho H(b_f)) + sum_i (<log prior_i>_{b_i} + (1 - rho d_i) H(b_i)),

with ``b_f ∝ F_f^{1/rho} prod_{i in f} B(i) / m_{f->i}`` and ``d_i`` the number of factor slots on
variable i (``d_i`` = sum of the rho_f of the factors on i). A loop through a clamped variable is cut, so conditioning removes the loops BP
miscounts most. The clamped variables are those of highest entropy under unconditioned BP. All
``card^k`` conditioned graphs run as one BP over their disjoint union (vectorised), so the cost is
``card^k`` times one BP: meant for small graphs (a 9-object room, not 100 objects).
"""

from __future__ import annotations

import itertools

import torch

from models.gop_bp import BpRun, BpState, run_bp
from models.gop_model import FactorSpec, TracedFactors


def _xlogy(p: torch.Tensor, log_q: torch.Tensor) -> torch.Tensor:
    return torch.where(p > 0, p * log_q, torch.zeros_like(p))


def bethe_log_z(state: BpState, copies: int = 1) -> torch.Tensor:
    """``log Z_rho`` ``[copies]`` of a BP run's end state (each copy a contiguous block of every
    variable kind and factor kind, as :func:`_union` lays them out)."""
    log_b = {name: lp.clone() for name, lp in state.prior.items()}
    degree = {name: torch.zeros(lp.shape[0], dtype=lp.dtype) for name, lp in state.prior.items()}  # sum_f rho_f
    for f, gs, idx, ms, rho in zip(state.loops, state.groups, state.index, state.msgs, state.rhos, strict=True):
        for g, ix, m in zip(gs, idx, ms, strict=True):
            name = f.scope[g[0]][0]
            log_b[name].index_add_(0, ix.reshape(-1), rho * m.log().reshape(-1, m.shape[-1]))
            degree[name].index_add_(0, ix.reshape(-1), torch.full((ix.numel(),), rho, dtype=degree[name].dtype))
    log_b = {name: torch.log_softmax(lb, -1) for name, lb in log_b.items()}
    total = torch.zeros(copies, dtype=torch.float64)
    for name, lb in log_b.items():
        b = lb.exp()
        term = _xlogy(b, state.prior[name]).sum(-1) - (1.0 - degree[name]) * _xlogy(b, lb).sum(-1)
        total += term.double().reshape(copies, -1).sum(-1)
    dtype = next(iter(state.prior.values())).dtype
    for f, gs, idx, ms, rho in zip(state.loops, state.groups, state.index, state.msgs, state.rhos, strict=True):
        arity = len(f.scope)
        log_f = f.table.to(dtype)
        log_f = log_f.expand(f.count, *log_f.shape) if f.shared else log_f
        joint = log_f / rho
        for g, ix, m in zip(gs, idx, ms, strict=True):
            log_n = log_b[f.scope[g[0]][0]][ix] - m.log()  # [F, slots, card]: B / m
            for pos, slot in enumerate(g):
                shape = [f.count] + [1] * arity
                shape[slot + 1] = log_n.shape[-1]
                joint = joint + log_n[:, pos].reshape(shape)
        flat = joint.reshape(f.count, -1)
        lbf = torch.log_softmax(flat, -1)
        bf = lbf.exp()
        term = _xlogy(bf, log_f.reshape(f.count, -1)).sum(-1) - rho * _xlogy(bf, lbf).sum(-1)
        total += term.double().reshape(copies, -1).sum(-1)
    return total


def _union(traced: TracedFactors, kind: str, chosen: torch.Tensor) -> tuple[TracedFactors, int]:
    """``card^k`` copies of the traced model, copy c with the ``chosen`` variables of ``kind``
    conditioned on the c-th joint value (log prior -inf elsewhere)."""
    card = traced.variables[kind].shape[1]
    values = torch.tensor(list(itertools.product(range(card), repeat=int(chosen.numel()))),
                          dtype=torch.long).reshape(-1, int(chosen.numel()))
    copies = int(values.shape[0])
    variables = {}
    for name, lp in traced.variables.items():
        rep = lp.unsqueeze(0).repeat(copies, 1, 1)  # [C, n, card]
        if name == kind:
            mask = torch.full((copies, int(chosen.numel()), card), float("-inf"), dtype=lp.dtype)
            mask.scatter_(2, values.unsqueeze(-1), 0.0)
            rep[:, chosen] = rep[:, chosen] + mask
        variables[name] = rep.reshape(-1, lp.shape[1])
    size = {name: lp.shape[0] for name, lp in traced.variables.items()}
    factors = []
    for f in traced.factors:
        scope = tuple((name, (idx.unsqueeze(0) + size[name] * torch.arange(copies).unsqueeze(1)).reshape(-1))
                      for name, idx in f.scope)
        table = f.table if f.shared else f.table.repeat(copies, *([1] * (f.table.dim() - 1)))
        factors.append(FactorSpec(f.name, table, scope))
    return TracedFactors(variables, tuple(factors)), copies


def budget_clamp(traced: TracedFactors, ceiling: int, budget: int, kind: str = "R") -> int:
    """The most variables ``k <= ceiling`` of ``kind`` to condition on with ``card^k * F <= budget``
    (``F`` the factors of the graph, each copy of the conditioned union costs one BP): 0 when
    even one clamped variable would exceed the budget."""
    card = int(traced.variables[kind].shape[1])
    factors = sum(f.count for f in traced.factors)
    k = 0
    while k < min(ceiling, int(traced.variables[kind].shape[0])) and card ** (k + 1) * factors <= budget:
        k += 1
    return k


def clamped_bp(traced: TracedFactors, clamp: int, kind: str = "R", iterations: int = 50, damping: float = 0.5,
               tol: float = 1e-3, dtype: torch.dtype = torch.float32, rho: float = 1.0,
               chosen: torch.Tensor | None = None) -> BpRun:
    """Marginals of every variable kind by BP conditioned on ``clamp`` variables of ``kind`` (those
    of highest entropy under plain BP, or the indices ``chosen``)."""
    first = run_bp(traced, iterations, damping, tol, dtype, rho)
    n = traced.variables[kind].shape[0]
    clamp = min(clamp, n)
    if clamp <= 0:
        return first
    if chosen is None:
        b = first.marginals[kind]
        entropy = -_xlogy(b, b.clamp_min(1e-30).log()).sum(-1)
        chosen = entropy.argsort(descending=True)[:clamp]
    union, copies = _union(traced, kind, chosen)
    run = run_bp(union, iterations, damping, tol, dtype, rho)
    w = torch.softmax(bethe_log_z(run.state, copies), 0).to(dtype)  # [C]
    marginals = {name: torch.einsum("c,cnk->nk", w, m.reshape(copies, -1, m.shape[-1]))
                 for name, m in run.marginals.items()}
    return BpRun(marginals, first.iterations + run.iterations, run.delta, first.converged and run.converged)
