"""Several steps in one request, the last the one to carry out: "go to the kitchen and find the
coke", "find the coke and bring it to me", "open the fridge and put the milk in it", "go to the
kitchen, get the milk and bring it over here", "the plate, where is it?".

The text is cut at a connector ("and", "then", "and then", "after that", a comma) that a verb of
``lex:Intents`` follows; the clauses are read by the lexicon's pass (:mod:`cli.nl.lexical`; the
last part may itself be several steps), and the earlier clause gives the later what it leaves
open:

- a room: explore / go to ROOM, then find / where / bring -> the later step within that room;
  then teach / do -> the task as said (a task is done where its table is);
- an object, for a pronoun ("it", "them", "that"): find / grab / open X, then bring / put / what
  ... it -> the later step with X in the pronoun's place;
- a clause with no verb the lexicon knows and no object ("turn around and ..."): the later step
  alone, a little less sure.

Anything else (two unrelated requests: "find the coke and explore the kitchen") gives no
reading here: the decision then offers the clauses back rather than guessing.
"""

from __future__ import annotations

from collections.abc import Sequence

from cli.nl.ground import STOP, ground_span
from cli.nl.lexical import LEAD, lexical_readings
from cli.nl.lexicon import Lexicon
from cli.nl.parse import normalize
from cli.nl.readings import ACT_THRESHOLD, Reading

COMMA = "<,>"
SEPARATORS: tuple[tuple[str, ...], ...] = (
    (COMMA, "and", "then"), (COMMA, "then"), (COMMA, "and"), ("and", "after", "that"), ("and", "then"),
    ("after", "that"), (COMMA,), ("and",), ("then",))
PRONOUNS = frozenset({"it", "them", "that", "this", "those", "these"})
#: a reading made of two clauses is a little less sure than one of a single clause
COMPOUND_FACTOR = 0.95
#: the later step alone, after a clause that names nothing ("turn around and ...")
ALONE_FACTOR = 0.85
#: how far into the first clause its object may start ("pick up the cup": after a verb the lexicon lacks)
OBJECT_START = 3
MAX_DEPTH = 3


def compound_readings(words: list[str], lex: Lexicon, tasks: Sequence[str] | None = None,
                      depth: int = 0) -> list[Reading]:
    """Readings of ``words`` (``COMMA`` tokens where the text had a comma) as "FIRST <connector>
    SECOND" (may be empty), best first."""
    out: list[Reading] = []
    if depth < MAX_DEPTH:
        for i in range(1, len(words) - 1):
            for sep in SEPARATORS:
                if tuple(words[i : i + len(sep)]) != sep:
                    continue
                first, second = _plain(words[:i]), words[i + len(sep):]
                if first and second and _starts_with_verb(_clause(second), lex):
                    out += _merged(first, second, lex, tasks, depth)
                break
    best: dict[tuple, Reading] = {}
    for r in out:
        if r.key() not in best or r.confidence > best[r.key()].confidence:
            best[r.key()] = r
    return sorted(best.values(), key=lambda r: -r.confidence)


def _plain(words: list[str]) -> list[str]:
    return [w for w in words if w != COMMA]


def _clause(words: list[str]) -> list[str]:
    """A clause as a request of its own: commas out, politeness and paraphrases as for a whole text."""
    text = " ".join(_plain(words))
    return (normalize(text) or text).split()


def marked_words(text: str) -> list[str]:
    """The normalised words of ``text`` with a ``COMMA`` token where it had a comma."""
    out: list[str] = []
    for part in (normalize(p) for p in text.split(",")):
        if part:
            out += ([COMMA] if out else []) + part.split()
    return out


def _starts_with_verb(words: list[str], lex: Lexicon) -> bool:
    words = ["is" if w == "'s" else w for w in words]
    at = 0
    while at < len(words) - 1 and words[at] in LEAD and lex.match(lex.intents, words, at) is None:
        at += 1
    return lex.match(lex.intents, words, at) is not None


def _first_object(first: list[str]) -> tuple[str | None, float]:
    """The object a clause names, after a verb the lexicon may lack ("open the fridge")."""
    best: tuple[str | None, float] = (None, 0.0)
    for k in range(min(OBJECT_START, len(first) - 1) + 1):
        g = ground_span(first[k:], ("object",))
        if g is not None and g.kind == "object" and g.score * (1.0 - 0.05 * k) > best[1]:
            best = (g.cls, g.score * (1.0 - 0.05 * k))
    return best


def _merged(first: list[str], second: list[str], lex: Lexicon, tasks: Sequence[str] | None,
            depth: int) -> list[Reading]:
    first = _clause(first)
    firsts = lexical_readings(first, lex, tasks)
    r1 = firsts[0] if firsts and firsts[0].confidence >= ACT_THRESHOLD else None
    obj = r1.args.get("object") if r1 is not None else None
    score1 = r1.confidence if r1 is not None else 0.0
    if obj is None and (r1 is None or r1.intent != "explore"):
        obj, score1 = _first_object(first)
        if obj is not None:
            r1 = None
    plain = _clause(second)
    said_pronoun = obj is not None and any(w in PRONOUNS for w in plain)
    if said_pronoun:
        second = [obj.lower() if w in PRONOUNS else w for w in second]
        plain = _clause(second)
    seconds = lexical_readings(plain, lex, tasks) + compound_readings(second, lex, tasks, depth + 1)
    seconds.sort(key=lambda r: -r.confidence)
    out: list[Reading] = []
    for r2 in seconds[:4]:
        args = dict(r2.args)
        alone = False
        if r1 is not None and r1.intent == "explore":
            if r2.intent in ("find", "where", "bring"):
                if args.get("room") not in (None, r1.args["room"]):
                    continue  # "go to the kitchen and find the coke in the bedroom"
                args["room"] = r1.args["room"]
            elif r2.intent not in ("teach", "do"):
                continue
        elif said_pronoun:
            if obj not in args.values() or r2.intent in ("explore", "teach", "do", "help"):
                continue
            if r1 is not None and r1.intent not in ("find", "bring", "where"):
                continue
        elif r1 is None and obj is None and not [w for w in first if w not in STOP and w not in LEAD]:
            continue
        elif r1 is None and obj is None:
            alone = True
        else:
            continue
        conf = round(r2.confidence * ALONE_FACTOR if alone else min(score1, r2.confidence) * COMPOUND_FACTOR, 4)
        out.append(Reading(r2.intent, args, conf, "lexicon", r2.doubt + ("two clauses",)))
    return out
