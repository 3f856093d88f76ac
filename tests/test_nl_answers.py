"""Answers are sentences with the belief behind them (language issue, section 3)."""

from __future__ import annotations

import re
from pathlib import Path

from srp_kb.kb import KnowledgeBase
from srp_kb.paths import scenes_dir
from srp_kb.tasks.demo import WORLD, remember_visits


def test_where_answers_with_probabilities(cli, tmp_path: Path) -> None:
    kb_path = tmp_path / "kb"
    kb = KnowledgeBase.embedded(kb_path)
    try:
        remember_visits(kb, scenes_dir() / WORLD, seed=1)
    finally:
        kb.close()
    res = cli("--kb", kb_path, "ask", "where's the coke?", "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["intent"] == "where" and out["args"] == {"object": "Coke"}
    assert re.match(r"The coke is most likely (in|on|next to) the .+ \(p = 0\.\d\d\)", out["reply"])
    ps = [p for *_, p in out["result"]["places"]]
    assert ps == sorted(ps, reverse=True) and 0 < sum(ps) <= 1.0 + 1e-6


def test_what_is_on_with_an_empty_kb_says_it_has_not_looked(cli, tmp_path: Path) -> None:
    res = cli("--kb", tmp_path / "kb", "ask", "what is on the table")
    assert res.code == 0 and res.out.startswith("I have not looked at the table yet"), res.err
    res = cli("--kb", tmp_path / "kb", "ask", "what is on the bed")  # the lounge has no bed
    assert res.code == 2 and "unknown object 'bed'" in res.err


def test_put_needs_a_scene(cli) -> None:
    res = cli("ask", "put the cup on the tray")
    assert res.code == 2 and "--scene" in res.err


# -- srp_kb.tasks.answers (issue 12 item 4) ---------------------------------------------------

from datetime import UTC, datetime, timedelta  # noqa: E402

import pytest  # noqa: E402

from cli.nl.replies import describe_what, describe_where, landmark_phrases, robot_time  # noqa: E402
from srp_kb.kb import RelationObservation  # noqa: E402
from srp_kb.scene import load_scene  # noqa: E402
from srp_kb.tasks.answers import room_names, what_is, where  # noqa: E402

T0 = datetime(2026, 1, 5, 9, 0, tzinfo=UTC)


def _obs(subject: str, rel: str, obj: str, hours: float, visit: str) -> list[RelationObservation]:
    inverse = {"On": "Support", "In": "Contain", "Proximity": "Proximity"}[rel]
    t = T0 + timedelta(hours=hours)
    return [RelationObservation(subject, obj, rel, t, visit), RelationObservation(obj, subject, inverse, t, visit)]


@pytest.fixture()
def apartment():
    return load_scene(scenes_dir() / "building" / "apartment.yaml")


def test_room_names_are_what_people_say() -> None:
    lounge = load_scene(scenes_dir() / "building" / "lounge.yaml")
    assert room_names(lounge) == {"lr": "lounge", "corridor": "corridor", "cr1": "conference room 1",
                                  "cr2": "conference room 2"}
    phrases = landmark_phrases(lounge)
    assert phrases["counter_cr1"] == "counter in conference room 1"
    assert all(" lr" not in p and "cr1" not in p for p in phrases.values())


def test_where_says_common_sense_when_it_has_no_memories(tmp_path: Path, apartment) -> None:
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        answer = where(kb, apartment, "Cup")
    assert answer.basis == "common sense" and answer.places
    reply = describe_where(answer, landmark_phrases(apartment))
    assert reply.startswith("I have no memories of the cup yet, so this is common sense alone")
    assert "living_room" not in reply and "the Cup" not in reply


def test_where_ranks_places_from_memories(tmp_path: Path, apartment) -> None:
    """Three old sightings on the coffee table, one recent on the counter: frequency and
    recency (mu = 3600 s for a cup) both count, and the latest wins once the old ones are stale."""
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        obs = [o for h in (0, 0.2, 0.4) for o in _obs("cup", "On", "coffee_table", h, f"v{h}")]
        kb.add_observations(obs + _obs("cup", "On", "counter", 0.5, "v9"))
        answer = where(kb, apartment, "Cup")
        assert answer.basis == "memories" and answer.observations == 4
        assert [(p.relation, p.landmark) for p in answer.places] == [("on", "coffee_table"), ("on", "counter")]
        assert abs(sum(p.p for p in answer.places) - 1.0) < 1e-6
        assert answer.places[0].seen == 3
        kb.add_observations(_obs("cup", "On", "counter", 30, "v10") + _obs("cup", "On", "counter", 31, "v11"))
        answer = where(kb, apartment, "Cup")
        assert answer.places[0].landmark == "counter"
        reply = describe_where(answer, landmark_phrases(apartment))
        assert "from 6 observations in my memory" in reply and "the counter" in reply
        kitchen_only = where(kb, apartment, "Cup", room="LivingRoom")
        assert {p.landmark for p in kitchen_only.places} == {"coffee_table"}


def test_what_is_on_uses_the_latest_visit_never_a_mix(tmp_path: Path, apartment) -> None:
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        kb.add_observations(_obs("cup", "On", "table", 0, "visit_a") + _obs("laptop", "On", "table", 0, "visit_a")
                            + _obs("coffee_machine", "On", "table", 5, "visit_b"))
        answer = what_is(kb, "on", "Table", world=apartment)
        assert answer.objects == [("coffee_machine", "CoffeeMachine")] and answer.source == "visit visit_b"
        reply = describe_what(answer, landmark_phrases(apartment))
        assert reply == "On the table, when I last looked (visit b): the coffee machine."
        yes = describe_what(answer, {}, "CoffeeMachine")
        no = describe_what(answer, {}, "Cup")
        assert yes.startswith("Yes") and no.startswith("No, I know of no cup on the table")


def test_what_is_on_answers_from_the_scene_given(tmp_path: Path) -> None:
    scene = load_scene(scenes_dir() / "tabletop" / "goal_breakfast.yaml")
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        answer = what_is(kb, "on", "Tray", scene=scene)
    assert answer.source == f"scene {scene.name}"
    assert {c for _, c in answer.objects} <= {o.cls for o in scene.objects}
    assert answer.objects


def test_what_with_scene_through_ask(cli, tmp_path: Path) -> None:
    res = cli("--kb", tmp_path / "kb", "ask", "what's on the tray", "--scene",
              scenes_dir() / "tabletop" / "goal_breakfast.yaml", "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["result"]["source"].startswith("scene ") and out["reply"].startswith("On the tray, in scene")


def test_replies_say_robot_time_and_the_reading(monkeypatch, tmp_path: Path) -> None:
    from cli.nl.session import Session
    from cli.state import AppState
    from srp_kb.tasks.search import FindResult

    fake = FindResult("Popcorn", True, "popcorn", 3, 42.4, 5.12, "ihs", "unknown", 0, 0.8)
    monkeypatch.setattr(Session, "_search", lambda self, cls, room: fake)
    st = AppState(kb_path=tmp_path / "kb")
    session = Session(st)
    try:
        answer = session.handle("could you find the popcorn please")
    finally:
        session.close()
    assert answer.reply == ("Finding the popcorn: found the popcorn (popcorn) after 3 views, "
                            "42 s of robot time and 5.1 m.")
    assert robot_time(85.4) == "85 s of robot time"


def test_where_counts_a_support_chain_once(tmp_path: Path) -> None:
    """In the box on the table is also on the table: those sightings are one place, not two."""
    lounge = load_scene(scenes_dir() / "building" / "lounge.yaml")
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        obs = [o for h in (0, 1, 2) for o in _obs("coke", "In", "box_table", h, f"v{h}")
               + _obs("coke", "On", "table", h, f"v{h}")]
        kb.add_observations(obs + _obs("coke", "On", "counter", -5, "v3"))
        answer = where(kb, lounge, "Coke")
    assert [(p.relation, p.landmark) for p in answer.places] == [("in", "box_table"), ("on", "counter")]
    assert answer.observations == 4


def test_where_and_what_read_the_map_with_tolerance(tmp_path: Path, apartment) -> None:
    """After `srp map` (estimated poses, landmarks tilted a few degrees, no relation observed),
    the cup on the coffee table is still found there (issue 12 item 4)."""
    from srp_kb.kb import ObjectRecord

    records = [ObjectRecord("coffee_table", "CoffeeTable", (7.66, 4.15, 0.01, -0.02, -0.07, 0.85), (1.0, 0.6, 0.45)),
               ObjectRecord("counter", "Counter", (1.2, 1.3, 0.0, 0.0, 0.0, 0.0), (1.8, 0.6, 0.9)),
               ObjectRecord("cup", "Cup", (7.63, 4.33, 0.46, 0.07, 0.01, 2.46), (0.08, 0.08, 0.1),
                            class_belief={"Cup": 0.9})]
    with KnowledgeBase.embedded(tmp_path / "kb") as kb:
        kb.put_objects(records)
        answer = where(kb, apartment, "Cup")
        what = what_is(kb, "on", "CoffeeTable", world=apartment)
    assert answer.basis == "map" and (answer.places[0].relation, answer.places[0].landmark) == ("on", "coffee_table")
    assert describe_where(answer, landmark_phrases(apartment)).startswith(
        "The cup is most likely on the coffee table in the living room (p = 1.00); from my map")
    assert what.objects == [("cup", "Cup")] and what.source == "map"
