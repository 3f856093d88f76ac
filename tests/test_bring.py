""""Bring me X": search, pick, carry, hand over (building-scale SRP)."""

from __future__ import annotations

import pytest

from srp_kb.paths import scenes_dir

APARTMENT = scenes_dir() / "building" / "apartment.yaml"


def test_bring_to_an_unknown_place_is_exit_2(cli) -> None:
    res = cli("ask", "bring the cup to the fridge", "--world", APARTMENT)
    assert res.code == 2
    assert "unknown place 'Fridge'" in res.err


@pytest.mark.slow
def test_bring_me_the_cup(cli) -> None:
    """The whole chain once: search, approach, pick, carry back. Whether a seeded search finds
    the cup within 300 s is a rate (`srp bench search`, Table 5.1), not a test: seed 1 is one
    that does, in the pybullet apartment."""
    res = cli("--seed", "1", "ask", "bring me the cup", "--world", APARTMENT, "--json")
    out = res.json()
    assert out["intent"] == "bring"
    result = out["result"]
    assert result["steps"][0].startswith("find: found")
    assert res.code == (0 if result["success"] else 1)
    if result["success"]:
        assert result["object_id"] == "cup" and result["delivered_to"] == "you"
