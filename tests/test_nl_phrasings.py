"""The phrasing table: at least 60 requests with their expected intent and arguments,
through `srp ask TEXT --dry-run --json` (CONTRACT section 4, `ask`)."""

from __future__ import annotations

import pytest

PHRASINGS: list[tuple[str, str, dict]] = [
    # find
    ("find the coke", "find", {"object": "Coke"}),
    ("Find the Coke.", "find", {"object": "Coke"}),
    ("look for the coke can", "find", {"object": "Coke"}),
    ("search for a coca-cola", "find", {"object": "Coke"}),
    ("could you please find the remote?", "find", {"object": "TVRemote"}),
    ("can you look for the tv remote please", "find", {"object": "TVRemote"}),
    ("please locate the laptop", "find", {"object": "Laptop"}),
    ("find the remote control", "find", {"object": "TVRemote"}),
    ("hey robot, find a coffee machine for me", "find", {"object": "CoffeeMachine"}),
    ("find cups", "find", {"object": "Cup"}),
    ("search for the pringles", "find", {"object": "Pringles"}),
    ("find the popcorn", "find", {"object": "Popcorn"}),
    ("find the dvd", "find", {"object": "DVD"}),
    ("find my mug", "find", {"object": "Mug"}),
    ("is there a laptop around", "find", {"object": "Laptop"}),
    ("I'd like you to find the sprite", "find", {"object": "Sprite"}),
    # where
    ("where is the remote?", "where", {"object": "TVRemote"}),
    ("where's the coke", "where", {"object": "Coke"}),
    ("Where are the cups?", "where", {"object": "Cup"}),
    ("where is my laptop", "where", {"object": "Laptop"}),
    ("where can I find the popcorn", "where", {"object": "Popcorn"}),
    ("where did you see the dvd", "where", {"object": "DVD"}),
    ("where do you think the coffee machine is", "where", {"object": "CoffeeMachine"}),
    ("tell me where the tv remote is", "where", {"object": "TVRemote"}),
    ("where is the milk", "where", {"object": "Milk"}),
    # what
    ("what is on the table", "what", {"relation": "on", "target": "Table"}),
    ("what's on the tray?", "what", {"relation": "on", "target": "Tray"}),
    ("what is in the box", "what", {"relation": "in", "target": "Box"}),
    ("what's inside the cabinet", "what", {"relation": "in", "target": "Cabinet"}),
    ("what is on the counter", "what", {"relation": "on", "target": "Counter"}),
    ("what is in the bowl", "what", {"relation": "in", "target": "Bowl"}),
    ("show me what is on the desk", "what", {"relation": "on", "target": "Desk"}),
    # put
    ("put the cup on the tray", "put", {"object": "Cup", "relation": "on", "target": "Tray"}),
    ("place the coke in the box", "put", {"object": "Coke", "relation": "in", "target": "Box"}),
    ("put the coke can into the box", "put", {"object": "Coke", "relation": "in", "target": "Box"}),
    ("put the fork next to the plate", "put", {"object": "Fork", "relation": "near", "target": "Plate"}),
    ("set the mug beside the bowl", "put", {"object": "Mug", "relation": "near", "target": "Bowl"}),
    ("could you put the spoon in the mug please", "put", {"object": "Spoon", "relation": "in", "target": "Mug"}),
    ("put the cup on top of the plate", "put", {"object": "Cup", "relation": "on", "target": "Plate"}),
    ("move the knife near the plate", "put", {"object": "Knife", "relation": "near", "target": "Plate"}),
    ("put the bowl onto the tray", "put", {"object": "Bowl", "relation": "on", "target": "Tray"}),
    ("place the sprite inside the basket", "put", {"object": "Sprite", "relation": "in", "target": "Basket"}),
    # bring
    ("bring me the coke", "bring", {"object": "Coke"}),
    ("bring me a coke please", "bring", {"object": "Coke"}),
    ("fetch the remote", "bring", {"object": "TVRemote"}),
    ("get me the laptop", "bring", {"object": "Laptop"}),
    ("bring the coke to the sofa", "bring", {"object": "Coke", "target": "Sofa"}),
    ("bring the cup to the table", "bring", {"object": "Cup", "target": "Table"}),
    ("could you bring me the popcorn", "bring", {"object": "Popcorn"}),
    ("I want a coke", "bring", {"object": "Coke"}),
    ("grab me the pringles", "bring", {"object": "Pringles"}),
    # teach / do
    ("remember this as breakfast", "teach", {"task": "breakfast"}),
    ("teach breakfast", "teach", {"task": "breakfast"}),
    ("remember this as tea_time", "teach", {"task": "tea_time"}),
    ("learn the task lunch", "teach", {"task": "lunch"}),
    ("set up breakfast", "do", {"task": "breakfast"}),
    ("do breakfast", "do", {"task": "breakfast"}),
    ("please set up the breakfast tray", "do", {"task": "breakfast_tray"}),
    ("prepare lunch", "do", {"task": "lunch"}),
    # explore
    ("explore the kitchen", "explore", {"room": "Kitchen"}),
    ("explore the living room", "explore", {"room": "LivingRoom"}),
    ("explore the lounge", "explore", {"room": "Lounge"}),
    ("please explore the conference room", "explore", {"room": "ConferenceRoom"}),
    ("explore the bedroom", "explore", {"room": "Bedroom"}),
    # help
    ("help", "help", {}),
    ("what can you do?", "help", {}),
    ("Help!", "help", {}),
]


def test_table_is_large_enough() -> None:
    assert len(PHRASINGS) >= 60


@pytest.mark.parametrize(("text", "intent", "args"), PHRASINGS, ids=[p[0] for p in PHRASINGS])
def test_phrasing(cli, text: str, intent: str, args: dict) -> None:
    res = cli("ask", text, "--dry-run", "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["intent"] == intent
    got = {k: v for k, v in out["args"].items() if v is not None}
    assert got == args
    assert isinstance(out["reply"], str) and out["reply"]
