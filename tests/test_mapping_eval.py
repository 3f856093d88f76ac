"""The mapping benchmark's scoring (srp_kb.bench.mapping_eval), against generated frames."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.bench.mapping_eval import APAccumulator, error_kinds

CLASSES = ("Coke", "Sprite", "Fork", "Knife", "Table")


@st.composite
def frame(draw: st.DrawFn) -> list[tuple[str, tuple]]:
    """Up to 5 ground-truth boxes of random classes, pairwise disjoint (side by side)."""
    n = draw(st.integers(1, 5))
    out = []
    for k in range(n):
        w = draw(st.floats(5.0, 40.0))
        h = draw(st.floats(5.0, 40.0))
        v0 = draw(st.floats(0.0, 100.0))
        u0 = 50.0 * k + draw(st.floats(0.0, 5.0))
        out.append((draw(st.sampled_from(CLASSES)), (u0, v0, u0 + w, v0 + h)))
    return out


@settings(max_examples=40, deadline=None)
@given(st.lists(frame(), min_size=1, max_size=4), st.floats(0.05, 1.0))
def test_perfect_predictions_score_one_and_are_all_right(frames: list, score: float) -> None:
    acc = APAccumulator()
    for truth in frames:
        preds = [(c, score, b) for c, b in truth]
        acc.add_frame(preds, truth)
        kinds = error_kinds(preds, truth)
        assert kinds["right"] == len(truth) and sum(kinds.values()) == len(truth)
    assert all(abs(ap - 1.0) < 1e-9 for ap in acc.per_class().values())
    assert abs(acc.mean_ap() - 1.0) < 1e-9


@settings(max_examples=40, deadline=None)
@given(st.lists(frame(), min_size=1, max_size=4))
def test_wrong_labels_and_phantoms_are_told_apart(frames: list) -> None:
    """Every box relabelled (its class changed) is a wrong class, never right; a box far
    from everything is a phantom; the truth kinds always add up to the truth boxes."""
    acc = APAccumulator()
    for truth in frames:
        wrong = [(CLASSES[(CLASSES.index(c) + 1) % len(CLASSES)], 0.9, b) for c, b in truth]
        phantom = [("Coke", 0.5, (1000.0, 1000.0, 1010.0, 1010.0))]
        kinds = error_kinds(wrong + phantom, truth)
        assert kinds["wrong class"] == len(truth) and kinds["right"] == 0
        assert kinds["FP wrong class"] == len(truth) and kinds["FP phantom"] == 1
        acc.add_frame(wrong, truth)
    assert acc.mean_ap() == 0.0


@pytest.mark.slow
def test_bench_tasks_give_the_same_maps_in_workers_and_in_process() -> None:
    """A sequence's method boxes do not depend on where it runs (spawned worker or here):
    every filter is seeded by the sequence alone. (ICP/FPFH are not compared: open3d's
    multi-threaded RANSAC is not reproducible.)"""
    from srp_kb.bench import mapping as bm
    from srp_kb.bench.sequences import benchmark_sequences

    seqs = benchmark_sequences(2, 0, 3)
    tasks = [(bm.sequence_task, (n, s, 0, "kinect", True)) for n, s in enumerate(seqs)]
    pooled = bm._in_workers(bm._call, tasks, lambda k: None)
    here = bm.sequence_task(1, seqs[1], 0, "kinect", True)
    assert pooled[1]["preds"] == here["preds"] and pooled[1]["truth"] == here["truth"]
    assert pooled[1]["pose"]["CT-Map"] == here["pose"]["CT-Map"]
