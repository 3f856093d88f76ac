"""GOP as one Pyro program (seed 5.4.2, Figure 5.4): the model and the factors traced from it.

:func:`gop_model` is the single definition of the GOP joint distribution over the pair
relations R_ij::

    p(R) ∝ prod_ij [ F_CS, F_LT, F_ST mixed on R_ij ] * prod_ijk F_LC(R_ij, R_jk, R_ik)

- one ``pyro.sample("R")`` per pair relation (a Categorical over :data:`models.gop.RELATIONS`,
  ``infer={"enumerate": "parallel"}``);
- the unary sources combine as a weighted sum (the weights w_CS, w_LT, w_ST of 5.6.3 are pseudo
  counts of trust in each source): ``phi(r) = eps + w_CS F_CS(r)/sum F_CS + w_LT F_LT(r) +
  w_ST F_ST(r)``. A sum of sources is a mixture, so each pair also has an enumerated source
  variable ``S`` in {floor, CS, LT, ST} with prior ∝ each source's mass, and ``pyro.factor``
  sites ``CS``, ``LT``, ``ST`` (each ``log(6 F(r) / mass)`` when ``S`` selects it, 0 otherwise);
  summing ``S`` out gives exactly ``phi(R_ij)``;
- ``pyro.factor("LC")`` per object triplet: the {0, 1} logical consistency F_LC (floored at
  ``lc_floor``) of (R_ij, R_jk, R_ik).

The model runs with vectorised plates (one site per variable kind, one per factor kind: the
form loopy BP traces, thousands of pairs at once) or with sequential plates (one site per pair
and per factor: the form Pyro's enumeration contracts exactly, for small graphs). Both run the
same statements over the same tables (:func:`factor_specs`). Pyro's enumeration cannot
contract factors that couple elements of one plate, and gives every enumerated site its own
tensor dimension, so exact inference needs the sequential form; BP reads each factor's table
and the variables it touches from the ``gop`` entry a factor site carries in its ``infer``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

SOURCES: tuple[str, ...] = ("floor", "CS", "LT", "ST")
ENUM = {"enumerate": "parallel"}


@dataclass(frozen=True)
class GopData:
    """The tables of one GOP graph.

    :param pairs: ``[V, 2]`` object indices (i < j) of the pair variables
    :param triplets: ``[T, 3]`` variable indices of (R_ij, R_jk, R_ik)
    :param source_logits: ``[V, 4]`` log prior of the source variable (floor, CS, LT, ST)
    :param source_log: ``[V, 3, 6]`` ``log(6 F(r) / mass)`` of CS, LT, ST
    :param log_lc: ``[6, 6, 6]`` log F_LC (floored)
    """

    pairs: torch.Tensor
    triplets: torch.Tensor
    source_logits: torch.Tensor
    source_log: torch.Tensor
    log_lc: torch.Tensor

    @property
    def num_pairs(self) -> int:
        return int(self.pairs.shape[0])


@dataclass(frozen=True)
class VariableSpec:
    """A discrete variable kind: ``logits`` ``[n, card]`` of its ``pyro.sample`` prior."""

    name: str
    logits: torch.Tensor


@dataclass(frozen=True)
class FactorSpec:
    """A factor kind: ``table`` ``[F, *cards]`` (or ``[*cards]`` shared by all F) of log potentials,
    read at the variables ``scope`` = ((variable kind, index ``[F]``), ...)."""

    name: str
    table: torch.Tensor
    scope: tuple[tuple[str, torch.Tensor], ...]

    @property
    def shared(self) -> bool:
        return self.table.dim() == len(self.scope)

    @property
    def count(self) -> int:
        return int(self.scope[0][1].shape[0])


def variable_specs(data: GopData) -> tuple[VariableSpec, ...]:
    """R (uniform prior: all its preference comes from the factors) and the source S."""
    v = data.num_pairs
    return (VariableSpec("S", data.source_logits),
            VariableSpec("R", torch.zeros(v, 6, dtype=data.source_log.dtype)))


def factor_specs(data: GopData) -> tuple[FactorSpec, ...]:
    """CS, LT, ST on (S_ij, R_ij) and LC on (R_ij, R_jk, R_ik)."""
    v = data.num_pairs
    every = torch.arange(v)
    out = []
    for k, name in enumerate(SOURCES[1:]):
        table = torch.zeros(v, len(SOURCES), 6, dtype=data.source_log.dtype)
        table[:, k + 1] = data.source_log[:, k]
        out.append(FactorSpec(name, table, (("S", every), ("R", every))))
    t = data.triplets
    out.append(FactorSpec("LC", data.log_lc, (("R", t[:, 0]), ("R", t[:, 1]), ("R", t[:, 2]))))
    return tuple(f for f in out if f.count > 0)  # a plate cannot be empty


def _lookup(spec: FactorSpec, values: tuple[torch.Tensor, ...], rows: torch.Tensor | slice) -> torch.Tensor:
    """The log potential of ``spec`` at the given values of its scope (broadcasting)."""
    if spec.shared:
        return spec.table[values]
    return spec.table[(rows, *values)]


def gop_model(data: GopData, vectorised: bool = True) -> None:
    """The GOP joint over all pair relations (seed 5.4.2): one definition, two plate forms."""
    import pyro
    import pyro.distributions as dist
    from pyro import poutine

    if vectorised:
        values: dict[str, torch.Tensor] = {}
        for var in variable_specs(data):
            with pyro.plate(f"{var.name}_plate", var.logits.shape[0], dim=-1):
                values[var.name] = pyro.sample(var.name, dist.Categorical(logits=var.logits), infer=ENUM)
        for spec in factor_specs(data):
            vals = tuple(_gather(values[name], idx) for name, idx in spec.scope)
            with pyro.plate(f"{spec.name}_plate", spec.count, dim=-1), \
                    poutine.infer_config(config_fn=lambda _msg, s=spec: {"gop": s}):
                pyro.factor(spec.name, _lookup(spec, vals, torch.arange(spec.count)))
        return
    seq: dict[str, list[torch.Tensor]] = {}
    for var in variable_specs(data):
        seq[var.name] = [pyro.sample(f"{var.name}_{v}", dist.Categorical(logits=var.logits[v]), infer=ENUM)
                         for v in pyro.plate(f"{var.name}_plate", var.logits.shape[0])]
    for spec in factor_specs(data):
        scope = [(name, idx.tolist()) for name, idx in spec.scope]
        for f in pyro.plate(f"{spec.name}_plate", spec.count):
            vals = tuple(seq[name][idx[f]] for name, idx in scope)
            pyro.factor(f"{spec.name}_{f}", _lookup(spec, vals, f))


def _gather(value: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """The values of the variables ``idx`` of a vectorised site (a concrete ``[n]`` value)."""
    if value.dim() != 1:
        raise ValueError("the vectorised GOP model is traced with concrete values; "
                         "enumerate it with vectorised=False")
    return value[idx]


@dataclass(frozen=True)
class TracedFactors:
    """What a trace of :func:`gop_model` holds: variable priors and factor tables with scopes."""

    variables: dict[str, torch.Tensor]  # name -> log prior [n, card]
    factors: tuple[FactorSpec, ...]


def trace_factors(data: GopData) -> TracedFactors:
    """Trace the vectorised model once; read every sample site's prior and factor site's table.

    The sample sites are conditioned on relation 0 (their values do not matter: the prior is
    read from the site's distribution, each factor's table from its ``infer["gop"]``).
    """
    from pyro import poutine

    v = data.num_pairs
    zero = torch.zeros(v, dtype=torch.long)
    model = poutine.condition(gop_model, data={"S": zero, "R": zero})
    trace = poutine.trace(model).get_trace(data, True)
    variables: dict[str, torch.Tensor] = {}
    factors = []
    for name, site in trace.nodes.items():
        if site["type"] != "sample":
            continue
        spec = site["infer"].get("gop")
        if spec is not None:
            factors.append(spec)
        elif site["infer"].get("enumerate") == "parallel":  # a discrete variable (not a plate)
            fn = site["fn"]
            support = fn.enumerate_support(expand=False)  # [card, 1]
            variables[name] = fn.log_prob(support).transpose(0, 1)  # [n, card]
    return TracedFactors(variables, tuple(factors))
