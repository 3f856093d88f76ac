"""`srp bench language`: the sets it scores and how it scores them."""

from __future__ import annotations

from srp_kb.bench.language import (
    HANDWRITTEN,
    HELDOUT,
    Case,
    generate,
    load_handwritten,
    parse_expectation,
    score,
)


def test_generated_set_is_seeded_and_varied() -> None:
    a, b = generate(600, seed=3), generate(600, seed=3)
    assert a == b and len(a) == 600
    assert generate(600, seed=4) != a
    assert len({c.text for c in a}) >= 500
    assert {c.intent for c in a} == {"find", "where", "what", "put", "bring", "teach", "do", "explore", "help"}


def test_hand_written_sets() -> None:
    cases = load_handwritten(HANDWRITTEN)
    assert len(cases) >= 100
    assert {c.outcome for c in cases} == {"act", "ask", "reject"}
    assert len(load_handwritten(HELDOUT)) >= 40


def test_expectations_and_scoring() -> None:
    assert parse_expectation("x", "find object=Coke room=Kitchen") == Case(
        "x", "act", "find", (("object", "Coke"), ("room", "Kitchen")))
    assert parse_expectation("x", "reject").outcome == "reject"
    cases = [parse_expectation("find the coke", "find object=Coke"),
             parse_expectation("find the coke", "find object=Sprite"),  # a wrong reading acted on
             parse_expectation("find the cokee", "ask find object=Coke"),
             parse_expectation("hello there", "reject")]
    rows, misses = score(cases)
    total = rows[-1]
    assert total["n"] == 4 and total["acted_wrong"] == 1 and total["accuracy_%"] == 75.0
    assert len(misses) == 1 and "Sprite" in misses[0]
    assert total["median_ms"] > 0


def test_bench_command_is_listed(cli) -> None:
    res = cli("bench", "--help")
    assert res.code == 0 and "language" in res.out
