"""The second pass, confidences and the decision (issue 17; issue 12 item 9)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli.nl.dialog import offer, pick
from cli.nl.ground import ground_span, suggestions
from cli.nl.lexicon import get_lexicon
from cli.nl.readings import ACT_THRESHOLD
from cli.nl.understand import NotSure, decide, understand
from srp_kb.errors import InputError, SrpError, UnknownNameError
from srp_kb.scene.catalog import get_catalog


def act(text: str, tasks=None) -> tuple[str, dict]:
    r = decide(understand(text, tasks))
    return r.intent, {k: v for k, v in r.args.items() if v is not None}


@pytest.mark.parametrize(("text", "intent", "args"), [
    # the misses of the issue
    ("search the living room for the remote", "find", {"object": "TVRemote", "room": "LivingRoom"}),
    ("search the kitchen for the cup", "find", {"object": "Cup", "room": "Kitchen"}),
    ("what's sitting on the counter", "what", {"relation": "on", "target": "Counter"}),
    ("which things are on the desk", "what", {"relation": "on", "target": "Desk"}),
    ("go get the laptop", "bring", {"object": "Laptop"}),
    ("learn this as tea time", "teach", {"task": "tea_time"}),
    ("remember this as breakfast", "teach", {"task": "breakfast"}),
    ("do the breakfast task", "do", {"task": "breakfast"}),
    ("do the lunch one", "do", {"task": "lunch"}),
    # issue 12 item 9
    ("find the cup in the apartment", "find", {"object": "Cup", "world": "apartment"}),
    ("find the cup in the kitchen", "find", {"object": "Cup", "room": "Kitchen"}),
    ("is there a coke on the table?", "what", {"relation": "on", "target": "Table", "object": "Coke"}),
    ('find the "coke"', "find", {"object": "Coke"}),
    ("find the 'coke' please", "find", {"object": "Coke"}),
    ("put the 'cup' on the \u201ctray\u201d", "put", {"object": "Cup", "relation": "on", "target": "Tray"}),
    # prepositions give the relation
    ("stick the coke into the box", "put", {"object": "Coke", "relation": "in", "target": "Box"}),
    ("pop the spoon inside the mug", "put", {"object": "Spoon", "relation": "in", "target": "Mug"}),
    ("leave the fork beside the plate", "put", {"object": "Fork", "relation": "near", "target": "Plate"}),
    ("move the cup by the bowl", "put", {"object": "Cup", "relation": "near", "target": "Bowl"}),
    ("put the bowl onto the tray", "put", {"object": "Bowl", "relation": "on", "target": "Tray"}),
    # plurals and "box of"
    ("where are my spoons", "where", {"object": "Spoon"}),
    ("bring me the box of popcorn", "bring", {"object": "Popcorn"}),
    ("bring me the coke from the kitchen", "bring", {"object": "Coke", "room": "Kitchen"}),
    ("take the coke to the coffee table", "bring", {"object": "Coke", "target": "CoffeeTable"}),
])
def test_second_pass_reads(text: str, intent: str, args: dict) -> None:
    assert act(text) == (intent, args)


def test_every_reading_has_a_confidence_and_best_comes_first() -> None:
    for text in ("find the coke", "remote?", "put the fork left of the plate", "where is the cokee"):
        u = understand(text)
        assert u.readings
        confs = [r.confidence for r in u.readings]
        assert all(0.0 <= c <= 1.0 for c in confs) and confs == sorted(confs, reverse=True)


@pytest.mark.parametrize(("text", "offered"), [
    ("find the cokee", "find the coke"),
    ("look for the remoet", "find the tv remote"),
    ("remote?", "where is the tv remote"),
    ("put the fork left of the plate", "put the fork next to the plate"),
    ("what's on the tabel", "what is on the table"),
])
def test_a_guess_is_asked_back_never_acted_on(text: str, offered: str) -> None:
    u = understand(text)
    assert u.best.confidence < ACT_THRESHOLD
    with pytest.raises(NotSure) as exc:
        decide(u)
    assert exc.value.exit_code == 2
    assert offered in [r.canonical() for r in exc.value.readings]
    assert offered in exc.value.lines[-1]


def test_typo_says_did_you_mean_like_find() -> None:
    with pytest.raises(NotSure) as exc:
        decide(understand("find the cokee"))
    assert exc.value.lines[0] == "unknown object 'cokee'; did you mean 'coke'?"


def test_keys_are_not_offered_cornflakes() -> None:
    assert "cornflakes" not in suggestions("keys")
    assert suggestions("keys") == []
    with pytest.raises(UnknownNameError) as exc:
        decide(understand("find my keys"))
    assert "cornflakes" not in str(exc.value) and "unknown object 'keys'" in str(exc.value)


def test_known_task_names_ground_do() -> None:
    assert act("do breakfast again", ["breakfast"]) == ("do", {"task": "breakfast"})
    with pytest.raises(NotSure) as exc:
        decide(understand("set up breakfst", ["breakfast", "lunch"]))
    assert exc.value.readings[0].args == {"task": "breakfast"}


def test_shell_pick() -> None:
    with pytest.raises(NotSure) as exc:
        decide(understand("find the cokee"))
    readings = exc.value.readings
    assert "find the coke" in offer(readings)
    chosen = pick(readings, "yes")
    assert chosen.args == {"object": "Coke"} and chosen.confidence == 1.0
    with pytest.raises(InputError):
        pick(readings, "no")
    with pytest.raises(InputError):
        pick(readings, "7")


def test_reply_reading_words() -> None:
    r = decide(understand("could you find the popcorn"))
    assert r.gerund() == "finding the popcorn"
    r = decide(understand("find the cup in the kitchen"))
    assert r.gerund() == "finding the cup in the kitchen"


_CAT = get_catalog()
_SMALL = [c for c in _CAT.object_classes if _CAT.get(c).graspable and not _CAT.get(c).is_landmark]
_SURF = [c for c in _CAT.object_classes if _CAT.is_surface(c) and c != "Floor"]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj=st.sampled_from(_SMALL), surf=st.sampled_from(_SURF), data=st.data(),
       verb=st.sampled_from(["put", "place", "set", "move", "stick", "leave"]),
       prep=st.sampled_from(["on", "onto", "on top of"]),
       lead=st.sampled_from(["", "please ", "could you ", "hey robot, ", "ok "]),
       tail=st.sampled_from(["", " please", " thanks", "?", "."]))
def test_any_labels_put(obj, surf, data, verb, prep, lead, tail) -> None:
    """Every SKOS label of every class, in a put with politeness: the exact classes come back."""
    o = data.draw(st.sampled_from(_CAT.get(obj).labels))
    s = data.draw(st.sampled_from(_CAT.get(surf).labels))
    got = act(f"{lead}{verb} the {o} {prep} the {s}{tail}")
    assert got == ("put", {"object": obj, "relation": "on", "target": surf})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj=st.sampled_from(_SMALL), data=st.data(),
       verb=st.sampled_from(sorted(" ".join(p) for p, i in get_lexicon().intents.items() if i == "find")))
def test_any_find_verb_and_label(obj, data, verb) -> None:
    o = data.draw(st.sampled_from(_CAT.get(obj).labels))
    assert act(f"{verb} the {o}") == ("find", {"object": obj})


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=300))
def test_any_text_reads_or_is_a_clear_error(text: str) -> None:
    try:
        r = decide(understand(text))
    except SrpError as exc:
        assert exc.exit_code == 2 and exc.lines and all(isinstance(x, str) for x in exc.lines)
        return
    assert 0.0 <= r.confidence <= 1.0 and r.intent in {
        "find", "where", "what", "put", "bring", "teach", "do", "explore", "help"}


def test_span_scores() -> None:
    assert ground_span("the coke").score == 1.0
    assert ground_span("cokes").score == 0.98
    assert ground_span("the cold coke").score < 1.0
    assert ground_span("the tray and the fork").score < ACT_THRESHOLD
    assert ground_span("the cokee").score < ACT_THRESHOLD
    assert ground_span("the keys") is None


def test_parser_import_does_not_load_torch() -> None:
    code = ("import sys; from cli.nl.understand import decide, understand; "
            "decide(understand('put the cup on the tray')); "
            "print(sorted(m for m in ('torch', 'pybullet', 'open3d', 'unified_planning', 'pyro') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_ask_typo_exits_2_like_find(cli) -> None:
    ask = cli("ask", "find the cokee")
    assert ask.code == 2 and "did you mean 'coke'" in ask.err and ask.out == ""
    find = cli("find", "cokee", "--world", "lounge")
    assert find.code == 2 and "did you mean 'coke'" in find.err


@pytest.mark.parametrize(("text", "intent", "args"), [
    ("search everywhere for the crackers", "find", {"object": "CrackerBox"}),
    ("look in the kitchen for the milk", "find", {"object": "Milk", "room": "Kitchen"}),
    ("where on earth is the laptop", "where", {"object": "Laptop"}),
    ("i'm thirsty, bring me a coke", "bring", {"object": "Coke"}),
    ("remember how this looks as lunch", "teach", {"task": "lunch"}),
    ("is the laptop in the office", "where", {"object": "Laptop", "room": "Office"}),
])
def test_second_round(text: str, intent: str, args: dict) -> None:
    assert act(text) == (intent, args)


def test_a_room_is_not_a_what_target() -> None:
    with pytest.raises(SrpError):
        decide(understand("what's in the kitchen"))


def test_world_named_in_a_request(monkeypatch, tmp_path) -> None:
    """"find the cup in the apartment" searches the apartment world; with --world lounge given,
    it is a clear error naming the option."""
    from cli.nl.session import Session
    from cli.state import AppState
    from srp_kb.paths import scenes_dir
    from srp_kb.tasks.search import FindResult

    worlds = []

    def fake(self, cls, room):
        worlds.append(self.world_path.name)
        return FindResult(cls, False, None, 2, 300.0, 9.0, "ihs", "unknown", 0, 0.0)

    monkeypatch.setattr(Session, "_search", fake)
    st = AppState(kb_path=tmp_path / "kb")
    session = Session(st)
    try:
        answer = session.handle("find the cup in the apartment")
    finally:
        session.close()
    assert worlds == ["apartment.yaml"] and answer.exit_code == 1
    assert answer.reply.startswith("Finding the cup in the apartment: I could not find the cup")
    given = Session(st, world=scenes_dir() / "building" / "lounge.yaml")
    with pytest.raises(InputError, match="--world apartment"):
        given.handle("find the cup in the apartment")


def test_do_is_grounded_in_the_kb_tasks(cli, tmp_path) -> None:
    """With no task of that name in the KB, `do` asks back the nearest task or names none."""
    from datetime import UTC, datetime

    from srp_kb.kb import KnowledgeBase, TaskRecord

    kb_path = tmp_path / "kb"
    with KnowledgeBase.embedded(kb_path) as kb:
        kb.save_task(TaskRecord("breakfast", [("on", "Cup", "Tray")], [], datetime.now(UTC), "oracle", "s"))
    res = cli("--kb", kb_path, "ask", "set up breakfst")
    assert res.code == 2 and "'set up breakfast'" in res.err and "nothing was done" in res.err
    res = cli("--kb", kb_path, "ask", "set up the zebra dance")
    assert res.code == 2 and "unknown task 'zebra_dance'; the tasks I know: breakfast" in res.err
