"""Two actions in one request, the second the one to carry out: "go to the kitchen and find the
coke", "find the coke and bring it to me", "grab the cup, then put it on the tray".

The text is cut at a connector ("and", "then", "and then", "after that") that a verb of
``lex:Intents`` follows; both clauses are read by the lexicon's pass (:mod:`cli.nl.lexical`),
and the first gives the second what it leaves open:

- a room: explore / go to ROOM, then find / where / bring -> the second within that room;
- an object, for a pronoun ("it", "them", "that one"): find / bring X, then bring / put it -> the
  second with X (bring and put find the object themselves, so the first step is part of them).

Anything else (two unrelated requests, "find the coke and explore the kitchen") gives no
compound reading: the decision then offers the clauses back rather than guessing.
"""

from __future__ import annotations

from collections.abc import Sequence

from cli.nl.ground import ground_span
from cli.nl.lexical import LEAD, lexical_readings
from cli.nl.lexicon import Lexicon
from cli.nl.readings import ACT_THRESHOLD, Reading

SEPARATORS: tuple[tuple[str, ...], ...] = (("and", "after", "that"), ("and", "then"), ("after", "that"), ("and",),
                                           ("then",))
PRONOUNS = frozenset({"it", "them", "that", "this", "those", "these", "one"})
#: a reading made of two clauses is a little less sure than one of a single clause
COMPOUND_FACTOR = 0.95
#: how far into the first clause its object may start ("pick up the cup": after a verb the lexicon lacks)
OBJECT_START = 3


def compound_readings(words: list[str], lex: Lexicon, tasks: Sequence[str] | None = None) -> list[Reading]:
    """Readings of ``words`` as "FIRST <connector> SECOND" (may be empty), best first."""
    out: list[Reading] = []
    for i in range(1, len(words) - 1):
        for sep in SEPARATORS:
            if tuple(words[i : i + len(sep)]) != sep:
                continue
            first, second = words[:i], words[i + len(sep):]
            if not first or not second or not _starts_with_verb(second, lex):
                continue
            out += _merged(first, second, lex, tasks)
            break
    best: dict[tuple, Reading] = {}
    for r in out:
        if r.key() not in best or r.confidence > best[r.key()].confidence:
            best[r.key()] = r
    return sorted(best.values(), key=lambda r: -r.confidence)


def _starts_with_verb(words: list[str], lex: Lexicon) -> bool:
    at = 0
    while at < len(words) - 1 and words[at] in LEAD and lex.match(lex.intents, words, at) is None:
        at += 1
    return lex.match(lex.intents, words, at) is not None


def _merged(first: list[str], second: list[str], lex: Lexicon, tasks: Sequence[str] | None) -> list[Reading]:
    firsts = lexical_readings(first, lex, tasks)
    r1 = firsts[0] if firsts else None
    obj = r1.args.get("object") if r1 is not None else None
    score1 = r1.confidence if r1 is not None else 0.0
    if obj is None or score1 < ACT_THRESHOLD:  # "pick up the cup and ...": a verb the lexicon lacks
        for k in range(min(OBJECT_START, len(first) - 1) + 1):
            g = ground_span(first[k:], ("object",))
            if g is not None and g.kind == "object":
                if g.score * (1.0 - 0.05 * k) > score1:
                    obj, score1, r1 = g.cls, g.score * (1.0 - 0.05 * k), None
                break
    if obj is not None:
        second = [obj.lower() if w in PRONOUNS else w for w in second]
    out: list[Reading] = []
    for r2 in lexical_readings(second, lex, tasks)[:3]:
        args = dict(r2.args)
        if r1 is not None and r1.intent == "explore" and r2.intent in ("find", "where", "bring"):
            if args.get("room") not in (None, r1.args["room"]):
                continue  # "go to the kitchen and find the coke in the bedroom"
            args["room"] = r1.args["room"]
        elif obj is not None and r2.intent in ("bring", "put") and args.get("object") == obj:
            if r1 is not None and r1.intent not in ("find", "bring", "where"):
                continue
        else:
            continue
        conf = round(min(score1, r2.confidence) * COMPOUND_FACTOR, 4)
        out.append(Reading(r2.intent, args, conf, "lexicon", r2.doubt + ("two clauses",)))
    return out
