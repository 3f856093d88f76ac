"""Grounding: the words of a parsed request to ontology classes (through the SKOS labels of
ontology/srp.ttl). Classes go to scene instances in the tasks (``srp_kb.tasks.arrange``,
whose ``AmbiguousObject`` names the candidates; the shell asks back).

Tolerates articles, plurals and typos (rapidfuzz); an unknown word is an error naming the
nearest valid names.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from rapidfuzz import fuzz, process

from cli.nl.parse import ParsedRequest
from srp_kb.errors import InputError, UnknownNameError

_STOP = {
    "the", "a", "an", "my", "your", "our", "his", "her", "their", "some", "any", "this", "that",
    "these", "those", "of", "one", "two", "all", "every", "each", "please", "can", "bottle",
    "bottles", "piece", "pieces", "box of", "there",
}
#: fuzzy matches below this rapidfuzz ratio are not accepted (they become suggestions)
FUZZY_ACCEPT = 84.0


@dataclass(frozen=True)
class GroundedRequest:
    """A request whose object, target and room args are ontology class names."""

    intent: str
    args: dict[str, str | None]


def _singular(word: str) -> list[str]:
    forms = [word]
    if word.endswith("ies") and len(word) > 4:
        forms.append(word[:-3] + "y")
    if word.endswith(("ses", "xes", "ches", "shes")):
        forms.append(word[:-2])
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        forms.append(word[:-1])
    return forms


@cache
def _label_index(rooms: bool) -> dict[str, str]:
    """label -> class, over object classes (rooms=False) or room classes (rooms=True)."""
    from srp_kb.scene.catalog import get_catalog

    catalog = get_catalog()
    index: dict[str, str] = {}
    for name, info in catalog.classes.items():
        if info.is_room != rooms:
            continue
        for label in (*info.labels, name.lower()):
            index.setdefault(label.lower(), name)
    return index


def _variants(words: list[str]) -> list[str]:
    """The phrase, its singular forms, and without spaces ("tv remote" -> "tvremote")."""
    out: list[str] = []
    for last in _singular(words[-1]):
        phrase = " ".join([*words[:-1], last])
        out += [phrase, phrase.replace(" ", ""), phrase.replace(" ", "-")]
    return out


def ground_class(phrase: str, *, room: bool = False) -> str:
    """The ontology class a noun phrase names ("the coke can" -> "Coke", "cokee" -> "Coke")."""
    index = _label_index(room)
    kind = "room" if room else "object"
    words = [w for w in phrase.lower().replace("-", " ").split() if w not in _STOP]
    if not words:
        raise InputError(f"no {kind} named in '{phrase}'")
    # longest sub-phrase first, so "the coke can on the left" still finds "coke can"
    for n in range(len(words), 0, -1):
        for start in range(0, len(words) - n + 1):
            for variant in _variants(words[start : start + n]):
                if variant in index:
                    return index[variant]
    said = " ".join(words)
    match = process.extractOne(said, list(index), scorer=fuzz.ratio)
    if match is not None and match[1] >= FUZZY_ACCEPT:
        return index[match[0]]
    raise UnknownNameError(kind, said, index)


def ground_request(parsed: ParsedRequest) -> GroundedRequest:
    """Slots to class names (object, target, room) and task names as said (CONTRACT `ask`)."""
    s = parsed.slots
    args: dict[str, str | None] = {}
    if parsed.intent in ("find", "where"):
        args["object"] = ground_class(s["object"])
    elif parsed.intent == "what":
        args["relation"] = s["relation"]
        args["target"] = ground_class(s["target"])
    elif parsed.intent == "put":
        args["object"] = ground_class(s["object"])
        args["relation"] = s["relation"]
        args["target"] = ground_class(s["target"])
    elif parsed.intent == "bring":
        args["object"] = ground_class(s["object"])
        target = s.get("target")
        args["target"] = ground_class(target) if target and target not in ("me", "us") else None
    elif parsed.intent in ("teach", "do"):
        args["task"] = s["task"]
    elif parsed.intent == "explore":
        args["room"] = ground_class(s["room"], room=True)
    return GroundedRequest(parsed.intent, args)
