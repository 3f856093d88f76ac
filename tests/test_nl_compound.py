"""Two steps in one request (cli/nl/compound.py): "go to the kitchen and find the coke",
"find the coke and bring it to me", "pick up the cup and put it on the tray"; and the motion
verbs of explore ("go to the kitchen")."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli.nl.understand import NotSure, decide, understand
from srp_kb.errors import SrpError
from srp_kb.scene.catalog import get_catalog

_CAT = get_catalog()
_SMALL = [c for c in _CAT.object_classes if _CAT.get(c).graspable and not _CAT.get(c).is_landmark]
_SURF = [c for c in _CAT.object_classes if _CAT.is_surface(c) and c != "Floor"]
_ROOMS = [c for c, info in _CAT.classes.items() if info.is_room]
_SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def act(text: str) -> tuple[str, dict]:
    r = decide(understand(text))
    return r.intent, {k: v for k, v in r.args.items() if v is not None}


def _label(cls: str, data: st.DataObject) -> str:
    return data.draw(st.sampled_from(_CAT.get(cls).labels))


@_SETTINGS
@given(room=st.sampled_from(_ROOMS), data=st.data(),
       verb=st.sampled_from(["go to", "head to", "walk to", "go into", "drive to", "head over to", "visit"]),
       lead=st.sampled_from(["", "please ", "robot, ", "could you "]))
def test_motion_verbs_explore_the_room(room, data, verb, lead) -> None:
    assert act(f"{lead}{verb} the {_label(room, data)}") == ("explore", {"room": room})


@_SETTINGS
@given(room=st.sampled_from(_ROOMS), obj=st.sampled_from(_SMALL), data=st.data(),
       go=st.sampled_from(["go to", "head to", "explore", "go into"]),
       sep=st.sampled_from(["and", "and then", "then", ", then", "and after that"]),
       then=st.sampled_from([("find", "find"), ("look for", "find"), ("search for", "find"),
                             ("bring me", "bring"), ("get me", "bring"), ("fetch", "bring")]))
def test_a_room_then_a_search_searches_that_room(room, obj, data, go, sep, then) -> None:
    verb, intent = then
    text = f"{go} the {_label(room, data)} {sep} {verb} the {_label(obj, data)}"
    got_intent, args = act(text)
    assert got_intent == intent and args["object"] == obj and args["room"] == room, text


@_SETTINGS
@given(obj=st.sampled_from(_SMALL), surf=st.sampled_from(_SURF), data=st.data(),
       first=st.sampled_from(["find", "pick up", "grab", "get", "look for", "take"]),
       sep=st.sampled_from(["and", "and then", "then"]),
       pron=st.sampled_from(["it", "them", "that"]))
def test_a_pronoun_takes_the_first_clauses_object(obj, surf, data, first, sep, pron) -> None:
    o, s = _label(obj, data), _label(surf, data)
    assert act(f"{first} the {o} {sep} put {pron} on the {s}") == (
        "put", {"object": obj, "relation": "on", "target": surf})
    assert act(f"{first} the {o} {sep} bring {pron} to me") == ("bring", {"object": obj})


@pytest.mark.parametrize("text", [
    "find the coke and explore the kitchen",       # two unrelated requests: not merged
    "go to the kitchen and find the coke in the bedroom",   # the rooms contradict
    "explore the kitchen and explore the lounge",
])
def test_unrelated_or_contradicting_steps_are_not_merged(text: str) -> None:
    try:
        r = decide(understand(text))
    except (NotSure, SrpError):
        return
    assert "two clauses" not in r.doubt, (text, r)


@pytest.mark.parametrize(("text", "intent", "args"), [
    ("go to the kitchen, get the milk and bring it over here", "bring", {"object": "Milk", "room": "Kitchen"}),
    ("the plate, where is it?", "where", {"object": "Plate"}),
    ("open the fridge and put the milk in it", "put", {"object": "Milk", "relation": "in", "target": "Fridge"}),
    ("turn around and make your way to the bathroom", "explore", {"room": "Bathroom"}),
    ("would you mind putting the spoon in the bowl", "put", {"object": "Spoon", "relation": "in", "target": "Bowl"}),
    ("go to the kitchen and get lunch ready like I showed you", "do", {"task": "lunch"}),
    ("can you get the snack ready the way I taught you", "do", {"task": "snack"}),
    ("I'm going to teach you how to lay the table for dinner", "teach", {"task": "dinner"}),
    ("um, what can you actually do?", "help", {}),
])
def test_steps_commas_pronouns_and_inflections(text: str, intent: str, args: dict) -> None:
    assert act(text) == (intent, args)


@_SETTINGS
@given(obj=st.sampled_from(_SMALL), surf=st.sampled_from(_SURF), data=st.data(),
       verb=st.sampled_from(["putting", "placing", "setting", "moving", "leaving"]),
       lead=st.sampled_from(["would you mind ", "do you mind ", "would you mind just "]))
def test_ing_forms_after_would_you_mind(obj, surf, data, verb, lead) -> None:
    got = act(f"{lead}{verb} the {_label(obj, data)} on the {_label(surf, data)}")
    assert got == ("put", {"object": obj, "relation": "on", "target": surf})
