"""Sentences: answers carry the belief behind them."""

from __future__ import annotations

from collections.abc import Sequence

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


def _place(rel: str, landmark: str) -> str:
    word = {"In": "in", "On": "on", "Proximity": "next to", "in": "in", "on": "on", "near": "next to"}
    return f"{word.get(rel, rel.lower())} the {landmark.replace('_', ' ')}"


def describe_places(cls: str, places: Sequence[tuple[str, str, float]]) -> str:
    """"The coke is most likely in the box on the lounge table (p = 0.62), otherwise ..."."""
    name = label_of(cls)
    if not places:
        return f"I have no idea where the {name} is yet; ask me to find it."
    (rel, landmark, p), rest = places[0], places[1:3]
    text = f"The {name} is most likely {_place(rel, landmark)} (p = {p:.2f})"
    if rest:
        text += ", otherwise " + ", or ".join(f"{_place(r, lm)} ({q:.2f})" for r, lm, q in rest)
    return text + "."
