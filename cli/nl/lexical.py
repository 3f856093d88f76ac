"""The second pass: readings of a request the grammar does not cover, from the lexicon.

1. the intent: every action phrase of ``ontology/lexicon.ttl`` (longest first) near the start
   ("go get", "which things are", "what's sitting"); words before it other than fillers
   ("yo", "ok", "so") lower the confidence, a question word ("why", "how") nearly rules it out;
2. the rest is cut into spans at prepositions (``lex:Relations``: on, onto, in, into, inside,
   next to, beside, by ...) and connectors (to, for, from, and);
3. each span is grounded (:func:`cli.nl.ground.ground_span`: SKOS labels, plurals, rapidfuzz)
   to an object, a room or a world, and the intent's slots are filled from the spans;
4. task names lose their filler (``lex:TaskFiller``: "this as", "the ... task", "the ... one").

A reading's confidence is the product of its intent's, its spans' and its penalties' scores.
"""

from __future__ import annotations

from collections.abc import Sequence

from cli.nl.ground import STOP, Grounding, ground_span
from cli.nl.lexicon import Lexicon
from cli.nl.readings import Reading

LEAD = frozenset({"yo", "hey", "hi", "ok", "okay", "so", "um", "uh", "go", "just", "and", "then", "now",
                  "robot", "please", "oh", "well", "right", "alright", "also", "quickly", "quick"})
QUESTION = frozenset({"why", "how", "when", "who", "whose", "whom"})
CONNECTORS = {("over", "to"): "to", ("to",): "to", ("for",): "for", ("from",): "from", ("and",): "and",
              ("out", "of"): "from", ("off",): "from"}
DEIXIS = frozenset({"me", "us", "here", "you", "over", "there"})
MAX_START = 4  # an action phrase further in than this is not the request's verb

Span = tuple[str | None, list[str]]


def segments(words: Sequence[str], lex: Lexicon) -> list[Span]:
    """Cut at prepositions and connectors: [(None, first words), ("on", words), ("to", ...)]."""
    out: list[Span] = [(None, [])]
    i = 0
    while i < len(words):
        hit = _marker(words, i, lex)
        if hit is not None:
            n, marker = hit
            out.append((marker, []))
            i += n
            continue
        out[-1][1].append(words[i])
        i += 1
    return out


def _marker(words: Sequence[str], i: int, lex: Lexicon) -> tuple[int, str] | None:
    best: tuple[int, str] | None = None
    for n in range(min(lex.longest, len(words) - i), 0, -1):
        p = tuple(words[i : i + n])
        if p in lex.relations:
            return n, lex.relations[p]
        if p in lex.relations_approx:
            return n, lex.relations_approx[p] + "~"
        if p in CONNECTORS and best is None:
            best = (n, CONNECTORS[p])
    return best


def lexical_readings(words: list[str], lex: Lexicon, tasks: Sequence[str] | None = None) -> list[Reading]:
    """Every reading the lexicon supports, best first (may be empty)."""
    words = ["is" if w == "'s" else w for w in words]
    out: list[Reading] = []
    for at in range(min(MAX_START + 1, len(words))):
        m = lex.match(lex.intents, words, at)
        if m is None:
            continue
        n, intent = m
        before = [w for w in words[:at] if w not in LEAD]
        if any(w in QUESTION for w in words[:at]):
            base = 0.3
        else:
            base = max(0.45, 1.0 - 0.15 * len(before))
        for r in fill(intent, words[at + n :], lex, tasks):
            out.append(r.scaled(base, "words before the verb" if base < 1 else None))
        shorter = lex.match(lex.intents, words[: at + n - 1], at) if n > 1 else None
        if shorter is not None:  # "set up" may also be "set" + "up ..."
            k, other = shorter
            for r in fill(other, words[at + k :], lex, tasks):
                out.append(r.scaled(base * 0.8, "a shorter verb"))
    if not out:  # no verb: a bare noun phrase ("remote?") is most likely a where-question
        g = ground_span(words, ("object",))
        if g is not None and len([w for w in words if w not in STOP]) <= 3:
            out.append(Reading("where", {"object": g.cls}, round(0.5 * g.score, 4), doubt=("no verb",)))
    best: dict[tuple, Reading] = {}
    for r in out:
        if r.key() not in best or r.confidence > best[r.key()].confidence:
            best[r.key()] = r
    return sorted(best.values(), key=lambda r: -r.confidence)


def fill(intent: str, rest: list[str], lex: Lexicon, tasks: Sequence[str] | None) -> list[Reading]:
    """The readings of ``intent`` with slots from the words after its verb."""
    if intent in ("teach", "do"):
        return task_readings(intent, rest, lex, tasks)
    if intent == "help":
        content = [w for w in rest if w not in STOP]
        return [Reading("help", {}, 1.0 if not content else 0.4)]
    segs = segments(rest, lex)
    return {"find": _find, "where": _where, "what": _what, "put": _put, "bring": _bring,
            "explore": _explore}[intent](segs)


def _g(words: list[str], kinds: tuple[str, ...] = ("object",)) -> Grounding | None:
    return ground_span(words, kinds)


def _reading(intent: str, args: dict, parts: list[Grounding | None], factor: float = 1.0,
             doubt: tuple[str, ...] = ()) -> list[Reading]:
    if any(p is None for p in parts):
        return []
    score = min((p.score for p in parts if p is not None), default=1.0) * factor
    why = doubt + tuple(f"{p.said}~{p.cls}" for p in parts if p is not None and not p.exact and p.score < 0.8)
    return [Reading(intent, args, round(score, 4), "lexicon", why)]


def _place_hints(segs: list[Span], args: dict, parts: list) -> float:
    """Room / world hints of find and where ("in the kitchen", "in the apartment")."""
    factor = 1.0
    for marker, words in segs:
        if not [w for w in words if w not in STOP]:
            continue
        where = _g(words, ("room", "world", "object"))
        if marker in ("in", "on", "from") and where is not None and where.kind == "room":
            args["room"] = where.cls
            parts.append(where)
        elif marker in ("in", "from") and where is not None and where.kind == "world":
            args["world"] = where.cls
        elif marker is not None and where is not None and where.kind == "object":
            factor *= 0.9  # a landmark hint ("on the table"): searched for all the same
        else:
            factor *= 0.6
    return factor


def _find(segs: list[Span]) -> list[Reading]:
    head = segs[0][1]
    rest = segs[1:]
    first = _g(head, ("room", "object"))
    if first is not None and first.kind == "room" and rest and rest[0][0] == "for":
        # "search the living room for the remote"
        obj = _g(rest[0][1])
        args = {"object": obj.cls if obj else None, "room": first.cls}
        return _reading("find", args, [obj, first], _place_hints(rest[1:], args, []))
    if not [w for w in head if w not in STOP] and rest and rest[0][0] == "for":
        head, rest = rest[0][1], rest[1:]  # "search everywhere for the crackers"
    obj = _g(head)
    args: dict = {"object": obj.cls if obj else None}
    parts: list = [obj]
    factor = _place_hints(rest, args, parts)
    return _reading("find", args, parts, factor)


def _where(segs: list[Span]) -> list[Reading]:
    if not [w for w in segs[0][1] if w not in STOP]:  # "where on earth is the laptop": the first
        for i, (_, ws) in enumerate(segs[1:], start=1):  # span that names an object
            g = _g(ws)
            if g is not None and g.kind == "object":
                segs = [(None, ws)] + segs[i + 1 :]
                break
    words = [w for _, ws in segs[:1] for w in ws]
    obj = _g(words)
    args: dict = {"object": obj.cls if obj else None}
    parts: list = [obj]
    rest = [(m, ws) for m, ws in segs[1:] if m != "to"]  # "where's the remote got to"
    factor = _place_hints(rest, args, parts)
    return _reading("where", args, parts, factor)


def _what(segs: list[Span]) -> list[Reading]:
    rels = [(m, ws) for m, ws in segs[1:] if m and m.rstrip("~") in ("on", "in", "near")]
    if len(rels) != 1:
        return []
    marker, target_words = rels[0]
    target = _g(target_words, ("object", "room"))
    if target is not None and target.kind == "room":
        # "is the laptop in the office" asks where the laptop is, within a room; what is in a
        # whole room is not a question the answers take (a room is no landmark)
        obj = _g(segs[0][1])
        if obj is None or marker.rstrip("~") != "in":
            return []
        return _reading("where", {"object": obj.cls, "room": target.cls}, [obj, target])
    factor = 0.6 if marker.endswith("~") else 1.0
    args: dict = {"relation": marker.rstrip("~"), "target": target.cls if target else None}
    parts: list = [target]
    head = [w for w in segs[0][1] if w not in ("anything", "something", "everything", "things", "stuff")]
    if [w for w in head if w not in STOP]:
        obj = _g(head)
        if obj is None:
            factor *= 0.5
        else:
            args["object"] = obj.cls
            parts.append(obj)
    if len(segs) > 2:
        factor *= 0.5
    return _reading("what", args, parts, factor)


def _put(segs: list[Span]) -> list[Reading]:
    rels = [(i, m, ws) for i, (m, ws) in enumerate(segs) if m and m.rstrip("~") in ("on", "in", "near")]
    if not rels:
        return []
    i, marker, target_words = rels[0]
    obj = _g([w for _, ws in segs[:i] for w in ws])
    target = _g(target_words)
    factor = 0.6 if marker.endswith("~") else 1.0
    if len(segs) > i + 1:  # "... and the fork next to the plate": two requests in one
        factor *= 0.3
    args = {"object": obj.cls if obj else None, "relation": marker.rstrip("~"),
            "target": target.cls if target else None}
    return _reading("put", args, [obj, target], factor)


def _bring(segs: list[Span]) -> list[Reading]:
    obj = _g(segs[0][1])
    args: dict = {"object": obj.cls if obj else None, "target": None}
    parts: list = [obj]
    factor = 1.0
    for marker, words in segs[1:]:
        content = [w for w in words if w not in STOP and w not in DEIXIS]
        if not content:
            continue  # "to me", "for me", "over here"
        if marker == "and" and "it" in words:
            continue  # "get the dvd and bring it here"
        g = _g(words, ("object", "room"))
        if marker == "to" and g is not None and g.kind == "object":
            args["target"] = g.cls
            parts.append(g)
        elif marker == "from" and g is not None and g.kind == "room":
            args["room"] = g.cls
            parts.append(g)
        elif marker and marker.rstrip("~") in ("on", "in", "near") and g is not None and g.kind == "object":
            # "i want the fork next to the plate": a put
            return _reading("put", {"object": args["object"], "relation": marker.rstrip("~"), "target": g.cls},
                            [obj, g], 0.9 * (0.6 if marker.endswith("~") else 1.0))
        elif marker == "from" and g is not None:
            factor *= 0.95
        else:
            factor *= 0.5
    return _reading("bring", args, parts, factor)


def _explore(segs: list[Span]) -> list[Reading]:
    words = [w for _, ws in segs for w in ws]
    room = _g(words, ("room",))
    if room is None:
        return []
    return _reading("explore", {"room": room.cls}, [room], 1.0 if len(segs) == 1 else 0.7)


def task_name(words: list[str], lex: Lexicon) -> str:
    """The task name without its filler: "this as tea time" -> tea_time, "the lunch one" -> lunch;
    "as" introduces the name ("remember how this looks as lunch" -> lunch)."""
    if "as" in words[:-1]:
        words = words[len(words) - words[::-1].index("as") :]
    out: list[str] = []
    i = 0
    while i < len(words):
        for n in range(min(lex.longest, len(words) - i), 0, -1):
            if tuple(words[i : i + n]) in lex.fillers:
                i += n
                break
        else:
            out.append(words[i])
            i += 1
    return "_".join(w.replace("-", "_") for w in out)


def task_readings(intent: str, rest: list[str], lex: Lexicon, tasks: Sequence[str] | None) -> list[Reading]:
    """teach / do readings: the name without filler; for `do`, grounded in the KB's ``tasks`` if given."""
    name = task_name(rest, lex)
    if not name or not name.replace("_", "").isalnum():
        return []
    n_words = name.count("_") + 1
    conf = 0.95 if n_words <= 3 else 0.5
    if intent == "do" and tasks is not None:
        words = name.split("_")
        inner = [t for t in tasks if "_".join(words).find(t) >= 0 and t.split("_")[0] in words]
        if name in tasks:
            conf = 1.0
        elif inner:  # "the old breakfast tray" names the known task breakfast_tray
            return [Reading(intent, {"task": max(inner, key=len)}, 0.9)]
        else:
            from rapidfuzz import fuzz, process

            near = process.extractOne(name, list(tasks), scorer=fuzz.ratio, score_cutoff=78) if tasks else None
            if near is None:
                return [Reading(intent, {"task": name}, 0.5, "lexicon", ("unknown task",))]
            return [Reading(intent, {"task": near[0]}, 0.55, "lexicon", (f"{name}~{near[0]}",))]
    return [Reading(intent, {"task": name}, conf)]
