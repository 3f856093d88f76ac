"""Sentences: answers carry the belief behind them, in the words people use ("the coke",
"the living room", "85 s of robot time"), never class names or room ids."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

from cli.nl.readings import label_of, rel_words
from srp_kb.paths import scenes_dir

__all__ = ["HELP_TEXT", "describe_places", "describe_what", "describe_where", "join_names", "label_of",
           "landmark_phrases", "robot_time"]

HELP_TEXT = (
    "You can ask me: 'find the coke', 'find the cup in the kitchen', 'where is the remote?', "
    "'what is on the table?', 'is there a coke on the table?', 'put the cup on the tray', "
    "'bring me the coke', 'remember this as breakfast', 'set up breakfast', 'explore the kitchen'. "
    "Put names in quotes if you like ('find the \"coke\"'). A request is at most "
    "300 characters."
)


def robot_time(seconds: float) -> str:
    """Simulated seconds, said as such ("85 s of robot time")."""
    return f"{seconds:.0f} s of robot time"


def join_names(names: Sequence[str]) -> str:
    names = [n.replace("_", " ") for n in names]
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " and " + names[-1]


def landmark_phrases(scene: Any, rooms: dict[str, str] | None = None) -> dict[str, str]:
    """How to say each object of a world: "box on the table in the lounge", "counter in
    conference room 1" (room names, not ids; a room only where the world has several)."""
    from srp_kb.scene.graph import scene_graph
    from srp_kb.tasks.answers import room_names

    graph = scene_graph(scene)
    names = rooms if rooms is not None else room_names(scene)
    cls = {o.id: o.cls for o in scene.objects}
    same = Counter(cls.values())
    out: dict[str, str] = {}
    for oid, c in cls.items():
        phrase = label_of(c)
        sup = graph.supporter.get(oid)
        if sup and sup in cls and sup != "floor":
            phrase += f" {'in' if graph.holds('in', oid, sup) else 'on'} the {label_of(cls[sup])}"
        room = graph.rooms.get(oid)
        if room and len(scene.rooms) > 1 and (same[c] > 1 or sup in (None, "floor")):
            name = names.get(room, room.replace("_", " "))
            phrase += f" in {'the ' if not name[-1].isdigit() else ''}{name}"
        out[oid] = phrase
    return out


def _place(rel: str, landmark: str, phrases: dict[str, str]) -> str:
    word = {"In": "in", "On": "on", "Proximity": "next to", "in": "in", "on": "on", "near": "next to"}
    return f"{word.get(rel, rel.lower())} the {phrases.get(landmark, landmark.replace('_', ' '))}"


def describe_places(cls: str, places: Sequence[tuple[str, str, float]], phrases: dict[str, str] | None = None) -> str:
    """"The coke is most likely in the box on the table (p = 0.62), otherwise ..."."""
    name = label_of(cls)
    phrases = phrases or {}
    if not places:
        return f"I have no idea where the {name} is yet; ask me to find it."
    (rel, landmark, p), rest = places[0], places[1:3]
    text = f"The {name} is most likely {_place(rel, landmark, phrases)} (p = {p:.2f})"
    if rest:
        text += ", otherwise " + ", or ".join(f"{_place(r, lm, phrases)} ({q:.2f})" for r, lm, q in rest)
    return text + "."


def describe_where(answer: Any, phrases: dict[str, str], room: str | None = None) -> str:
    """A :class:`srp_kb.tasks.answers.WhereAnswer` in words, saying what it rests on."""
    name = label_of(answer.target)
    places = [(p.relation, p.landmark, p.p) for p in answer.places]
    inside = f" in the {label_of(room)}" if room else ""
    if answer.basis == "nothing" or not places:
        return f"I have no idea where the {name} is{inside}; ask me to find it."
    text = describe_places(answer.target, places, phrases)
    if answer.basis == "map":
        return text[:-1] + "; from my map (srp map), not from past sightings."
    if answer.basis == "memories":
        top = answer.places[0]
        n, k = answer.observations, top.seen
        return (text[:-1] + f"; from {n} observation{'s' * (n != 1)} in my memory (the {name} was seen "
                f"{_place(top.relation, top.landmark, phrases)} {k} time{'s' * (k != 1)}).")
    return ("I have no memories of the " + name + inside + " yet, so this is common sense alone: "
            + text[0].lower() + text[1:])


def describe_what(answer: Any, phrases: dict[str, str], object_cls: str | None = None) -> str:
    """A :class:`srp_kb.tasks.answers.WhatAnswer` in words, naming the episode it comes from."""
    where = f"{rel_words(answer.relation)} the {label_of(answer.target)}"
    if answer.source == "nothing":
        return (f"I have not looked at the {label_of(answer.target)} yet, so I know of nothing "
                f"{rel_words(answer.relation)} it; ask me to explore the room it is in (or give --scene).")
    source = {"map": "in my map"}.get(answer.source, "")
    if answer.source.startswith("scene "):
        source = f"in scene {answer.source[6:]}"
    elif answer.source.startswith("visit "):
        source = f"when I last looked ({answer.source[6:].replace('_', ' ')})"
    said = [phrases.get(i, label_of(c)).split(" on the ")[0].split(" in the ")[0] for i, c in answer.objects]
    if object_cls is not None:
        hits = [i for i, c in answer.objects if c == object_cls]
        what = label_of(object_cls)
        if hits:
            return f"Yes: there is a {what} {where}, {source}."
        also = f"; I saw {join_names(['the ' + s for s in said])} there" if said else ""
        return f"No, I know of no {what} {where}, {source}{also}."
    if not said:
        return f"I know of nothing {where}, {source}."
    return f"{where[0].upper() + where[1:]}, {source}: {join_names(['the ' + s for s in said])}."


def world_name(path: Any) -> str:
    """The shipped world a path is, or its file stem."""
    from pathlib import Path

    p = Path(path)
    try:
        return p.resolve().relative_to((scenes_dir() / "building").resolve()).stem
    except ValueError:
        return p.stem
