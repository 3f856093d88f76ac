"""DIGEST's resampling always returns valid particle indices (models.digest_filter.systematic_resample).

gen_45's DIGEST teach raised ``IndexError: index 200 is out of bounds`` out of Pyro's SMCFilter: in
float32 the cumulative weight ended a few ulp below 1, and with a small uniform draw pyro's count
``floor(P C_j + u)`` never reached P, so the last index was P.
"""

from __future__ import annotations

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from models.digest_filter import PoseSMC
from models.resample import systematic_resample


def _probs(logits: list[float]) -> torch.Tensor:
    logp = torch.tensor(logits, dtype=torch.float32)
    return (logp - logp.logsumexp(-1)).exp()


@given(st.lists(st.floats(-60.0, 0.0), min_size=1, max_size=300), st.integers(0, 2**31 - 1))
def test_indices_are_valid_sorted_and_proportional(logits: list[float], seed: int) -> None:
    probs = _probs(logits)
    torch.manual_seed(seed)
    index = systematic_resample(probs)
    size = probs.numel()
    assert index.shape == (size,)
    assert int(index.min()) >= 0 and int(index.max()) <= size - 1
    assert bool((index[1:] >= index[:-1]).all())
    # systematic resampling: each particle is copied floor or ceil of P w_k times (up to float slack)
    counts = torch.bincount(index, minlength=size).double()
    expected = probs.double() / probs.double().sum() * size
    assert bool(((counts - expected).abs() <= 1.0 + 1e-3).all())


def _overflowing_probs() -> torch.Tensor:
    """Weights whose float32 cumulative sum ends below 1: pyro's counting form overflows there."""
    gen = torch.Generator().manual_seed(0)
    for _ in range(200):
        probs = _probs(torch.randn(200, generator=gen).mul(3.0).tolist())
        if float(probs.cumsum(-1)[-1]) < 1.0:
            return probs
    raise AssertionError("no float32 weight vector summing below 1 was drawn")


def test_a_float32_sum_below_one_with_a_small_draw_stays_in_range(monkeypatch: pytest.MonkeyPatch) -> None:
    from pyro.infer.smcfilter import _systematic_sample

    probs = _overflowing_probs()
    monkeypatch.setattr(torch, "rand", lambda shape: torch.full(shape, 1e-7))   # pyro's u, drawn small
    assert int(_systematic_sample(probs).max()) == 200   # the case pyro's own sampler mishandles
    assert int(systematic_resample(probs).max()) <= 199


def test_every_valid_draw_is_pyros() -> None:
    from pyro.infer.smcfilter import _systematic_sample

    probs = _probs(torch.randn(200, generator=torch.Generator().manual_seed(1)).tolist())
    torch.manual_seed(3)
    theirs = _systematic_sample(probs)
    torch.manual_seed(3)
    assert torch.equal(systematic_resample(probs), theirs)


def test_the_filter_uses_the_safe_resampler(monkeypatch: pytest.MonkeyPatch) -> None:
    class _State(dict):
        def _resample(self, index: torch.Tensor) -> None:
            self["index"] = index

    smc = PoseSMC.__new__(PoseSMC)
    smc.state = _State()
    monkeypatch.setattr(torch, "rand", lambda shape: torch.full(shape, 1e-7))
    smc._importance_resample(_overflowing_probs())
    assert int(smc.state["index"].max()) <= 199
