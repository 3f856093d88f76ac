"""Sentences: answers carry the belief behind them."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

HELP_TEXT = (
    "You can ask me: 'find the coke', 'where is the remote?', 'what is on the table?', "
    "'put the cup on the tray', 'bring me the coke', 'remember this as breakfast', "
    "'set up breakfast', 'explore the kitchen'."
)


def label_of(cls: str | None) -> str:
    """The preferred label of a class ("TVRemote" -> "tv remote")."""
    if not cls:
        return ""
    from srp_kb.scene.catalog import get_catalog

    info = get_catalog().classes.get(cls)
    return info.labels[0] if info and info.labels else cls.lower()


def join_names(names: Sequence[str]) -> str:
    names = [n.replace("_", " ") for n in names]
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " and " + names[-1]


def landmark_phrases(scene: Any) -> dict[str, str]:
    """How to say each object of a world: "box on the table", "counter in cr1"."""
    from srp_kb.scene.graph import scene_graph

    graph = scene_graph(scene)
    cls = {o.id: o.cls for o in scene.objects}
    same = Counter(cls.values())
    out: dict[str, str] = {}
    for oid, c in cls.items():
        phrase = label_of(c)
        sup = graph.supporter.get(oid)
        if sup and sup in cls and sup != "floor":
            phrase += f" {'in' if graph.holds('in', oid, sup) else 'on'} the {label_of(cls[sup])}"
        if same[c] > 1 and graph.rooms.get(oid):
            phrase += f" in {graph.rooms[oid]}"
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
