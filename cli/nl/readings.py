"""A reading of a request: its intent, grounded args and a confidence, and how to say it back.

``canonical()`` is the request in the grammar's own words ("find the coke in the kitchen"),
offered back when the front end is not sure; ``gerund()`` is what the reply says it is doing
("finding the coke in the kitchen"), so the user sees which reading was taken.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: a reading below this confidence is asked back (shell) or refused with a did-you-mean (ask)
ACT_THRESHOLD = 0.75
#: readings at or above this confidence are offered back as "did you mean"
OFFER_THRESHOLD = 0.3


@dataclass(frozen=True)
class Reading:
    """One way to understand a request. ``args`` follow CONTRACT `ask` (class names)."""

    intent: str
    args: dict[str, Any]
    confidence: float
    source: str = "lexicon"  # grammar | lexicon
    #: why the confidence is low, for the error line (a typo's said word and its label)
    doubt: tuple[str, ...] = field(default=())

    def scaled(self, factor: float, why: str | None = None) -> Reading:
        doubt = self.doubt + ((why,) if why else ())
        return Reading(self.intent, self.args, round(self.confidence * factor, 4), self.source, doubt)

    def key(self) -> tuple:
        return self.intent, tuple(sorted((k, v) for k, v in self.args.items() if v is not None))

    def canonical(self) -> str:
        return _say(self, imperative=True)

    def gerund(self) -> str:
        return _say(self, imperative=False)


def label_of(cls: str | None) -> str:
    """The preferred label of a class, lower case ("TVRemote" -> "tv remote")."""
    if not cls:
        return ""
    from srp_kb.scene.catalog import get_catalog

    info = get_catalog().classes.get(cls)
    return info.labels[0] if info and info.labels else cls.lower()


def rel_words(rel: str) -> str:
    return "next to" if rel == "near" else rel


def _say(r: Reading, imperative: bool) -> str:
    a = r.args
    verb = {
        "find": ("find", "finding"), "where": ("where is", "looking up where"),
        "what": ("what is", "listing what is"), "put": ("put", "putting"),
        "bring": ("bring", "bringing"), "teach": ("remember this as", "learning task"),
        "do": ("set up", "setting up task"), "explore": ("explore", "exploring"), "help": ("help", "help"),
    }[r.intent][0 if imperative else 1]
    obj = f"the {label_of(a.get('object'))}" if a.get("object") else ""
    room = f" in the {label_of(a['room'])}" if a.get("room") else ""
    world = f" in the {a['world']}" if a.get("world") else ""
    match r.intent:
        case "find":
            return f"{verb} {obj}{room}{world}"
        case "where":
            return f"{verb} {obj}{room}" + ("" if imperative else " is")
        case "what":
            target = f"{rel_words(a['relation'])} the {label_of(a['target'])}"
            if a.get("object"):
                return (f"is there a {label_of(a['object'])} {target}" if imperative
                        else f"looking for a {label_of(a['object'])} {target}")
            return f"{verb} {target}"
        case "put":
            return f"{verb} {obj} {rel_words(a['relation'])} the {label_of(a['target'])}"
        case "bring":
            to = f" to the {label_of(a['target'])}" if a.get("target") else ("" if imperative else " to you")
            me = " me" if imperative and not a.get("target") else ""
            return f"{verb}{me} {obj}{room.replace(' in ', ' from ')}{to}"
        case "teach" | "do":
            name = a["task"]
            return f"{verb} {name}" if imperative else f"{verb} '{name}'"
        case "explore":
            return f"{verb} the {label_of(a['room'])}"
    return "help"
