"""Understanding a request: both passes, a confidence on every reading, and the decision.

First the lark grammar (:mod:`cli.nl.parse`) with its slots grounded; where it does not
cover the text, or its reading is unsure, the lexicon's second pass (:mod:`cli.nl.lexical`).
:func:`decide` returns the reading to act on only when its confidence reaches
``ACT_THRESHOLD``; otherwise it raises :class:`NotSure` (exit 2, "did you mean ...") carrying
the best readings, which the shell offers back. A guess is never acted on.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from cli.nl.compound import compound_readings, marked_words
from cli.nl.ground import content_words, ground_span, suggestions
from cli.nl.lexical import lexical_readings, task_readings
from cli.nl.lexicon import get_lexicon
from cli.nl.parse import NOT_UNDERSTOOD, ParsedRequest, normalize, parse_grammar
from cli.nl.readings import ACT_THRESHOLD, OFFER_THRESHOLD, Reading, label_of
from srp_kb.errors import InputError, UnknownNameError

_CLAUSE = re.compile(r"[,;:.!?]+\s+|\s+-+\s+")
#: a reading of one clause of several is a little less sure than one of the whole text
CLAUSE_FACTOR = 0.95


class NotSure(InputError):
    """The best reading is below the acting threshold: asked back, never carried out."""

    def __init__(self, lines: list[str], readings: list[Reading]) -> None:
        super().__init__(lines)
        self.readings = readings


@dataclass(frozen=True)
class Understanding:
    """The normalised text and its readings, best first."""

    text: str
    readings: tuple[Reading, ...]
    tasks: tuple[str, ...] | None = None

    @property
    def best(self) -> Reading | None:
        return self.readings[0] if self.readings else None

    @property
    def confident(self) -> bool:
        return self.best is not None and self.best.confidence >= ACT_THRESHOLD


def understand(text: str, tasks: Sequence[str] | None = None) -> Understanding:
    """All readings of a request (``tasks``: the KB's task names, to ground `do`)."""
    norm = normalize(text)
    if not norm:
        raise InputError("empty request; try 'help'")
    readings: list[Reading] = []
    parsed = parse_grammar(norm)
    if parsed is not None:
        readings += grammar_readings(parsed, tasks)
    if not readings or readings[0].confidence < 1.0:  # the second pass may read more (a room, ...)
        readings += lexical_readings(norm.split(), get_lexicon(), tasks)
    # "go to the kitchen and find the coke": two steps, the second the one to carry out
    readings += compound_readings(marked_words(text) if "," in text else norm.split(), get_lexicon(), tasks)
    clauses = [c for c in (normalize(part) for part in _CLAUSE.split(text)) if c]
    if len(clauses) > 1 and (not readings or max(r.confidence for r in readings) < ACT_THRESHOLD):
        # "i'm thirsty, bring me a coke": the request may be one clause of several
        for clause in clauses:
            readings += [r.scaled(CLAUSE_FACTOR) for r in lexical_readings(clause.split(), get_lexicon(), tasks)]
    best: dict[tuple, Reading] = {}
    for r in readings:
        if r.key() not in best or r.confidence > best[r.key()].confidence:
            best[r.key()] = r
    ranked = sorted(best.values(), key=lambda r: (-r.confidence, r.source != "grammar"))
    return Understanding(norm, tuple(ranked), tuple(tasks) if tasks is not None else None)


def grammar_readings(p: ParsedRequest, tasks: Sequence[str] | None = None) -> list[Reading]:
    """The grammar's parse with its slots grounded (confidence: the weakest slot's score)."""
    s = p.slots
    if p.intent in ("teach", "do"):
        return [Reading(r.intent, r.args, r.confidence, "grammar", r.doubt)
                for r in task_readings(p.intent, s["task"].split("_"), get_lexicon(), tasks)]
    if p.intent == "help":
        return [Reading("help", {}, 1.0, "grammar")]
    args: dict = {}
    parts = []
    for slot, kinds in (("object", ("object",)), ("target", ("object",)), ("room", ("room",))):
        phrase = s.get(slot)
        if phrase is None or slot == "target" and p.intent == "bring" and phrase in ("me", "us"):
            continue
        g = ground_span(phrase, kinds)
        if g is None:
            return []
        args[slot] = g.cls
        parts.append(g)
    if "relation" in s:
        args["relation"] = s["relation"]
    if p.intent == "bring":
        args.setdefault("target", None)
    conf = min((g.score for g in parts), default=1.0) * (1.0 if all(g.exact for g in parts) else 0.9)
    doubt = tuple(f"{g.said}~{g.cls}" for g in parts if not g.exact and g.score < 0.8)
    return [Reading(p.intent, args, conf, "grammar", doubt)]


def decide(u: Understanding) -> Reading:
    """The reading to act on; :class:`NotSure` / :class:`UnknownNameError` (exit 2) otherwise."""
    best = u.best
    if best is not None and best.confidence >= ACT_THRESHOLD:
        return best
    offers = [r for r in u.readings if r.confidence >= OFFER_THRESHOLD][:3]
    if not offers:
        raise _not_understood(u.text)
    if "unknown task" in offers[0].doubt:
        known = ", ".join(u.tasks or ()) or "none yet (teach one: 'remember this as NAME')"
        raise NotSure([f"unknown task '{offers[0].args['task']}'; the tasks I know: {known}"], offers)
    said = " or ".join(f"'{r.canonical()}'" for r in offers)
    typo = next((d for d in offers[0].doubt if "~" in d), None)
    if typo is not None:
        word, cls = typo.split("~", 1)
        kind = "task" if offers[0].intent in ("teach", "do") else (
            "room" if offers[0].intent == "explore" else "object")
        near = cls if kind == "task" else label_of(cls)
        lines = [f"unknown {kind} '{word}'; did you mean '{near}'?", f"did you mean {said}? (nothing was done)"]
    else:
        lines = [f"not sure what you mean by '{u.text[:80]}'; did you mean {said}? (nothing was done)"]
    raise NotSure(lines, offers)


def _not_understood(norm: str) -> InputError:
    """The clearest error for text with no reading: an unknown object named, else examples."""
    lex = get_lexicon()
    words = norm.split()
    for at in range(min(3, len(words))):
        m = lex.match(lex.intents, words, at)
        if m is None:
            continue
        n, intent = m
        rest = [w for w in content_words(words[at + n :]) if not lex.match(lex.relations, [w], 0)]
        if intent in ("help", "teach", "do") or not rest:
            break
        kind = "room" if intent == "explore" else "object"
        said = " ".join(rest)
        if ground_span(rest, ("object", "room")) is None:
            return UnknownNameError(kind, said, suggestions(said, (kind,)))
        break
    return InputError(f"I did not understand '{norm[:80]}'; {NOT_UNDERSTOOD}")
