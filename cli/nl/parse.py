"""Text -> :class:`ParsedRequest` (intent + the raw phrases of its slots).

Normalisation first: lower case, control characters and punctuation dropped, politeness
("could you ... please") stripped; then the lark grammar of :mod:`cli.nl.grammar`.
Nothing here touches the knowledge base; grounding is :mod:`cli.nl.ground`.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field
from functools import cache

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedEOF, UnexpectedInput

from cli.nl.grammar import GRAMMAR
from srp_kb.errors import InputError

MAX_REQUEST_CHARS = 300

_POLITE_PREFIX = re.compile(
    r"^(?:(?:hey|hi|hello|ok|okay|so|now|and|then|robot|srp|fetch robot)\b[\s,]*)*"
    r"(?:(?:please|kindly|pls|plz)\s+)?"
    r"(?:(?:could|can|would|will|won't|wouldn't)\s+(?:you|u)\s+(?:please\s+|kindly\s+)?)?"
    r"(?:(?:i\s+(?:want|need|would\s+like)|i'd\s+like|id\s+like)\s+(?:you\s+)?to\s+)?"
    r"(?:(?:please|kindly|pls|plz)\s+)?"
    r"(?:go\s+and\s+|go\s+ahead\s+and\s+|try\s+and\s+)?"
)
_POLITE_SUFFIX = re.compile(
    r"(?:\s+(?:please|pls|plz|now|thanks|thank\s+you|for\s+me|right\s+now|if\s+you\s+can|asap))+$"
)

#: paraphrases rewritten to the grammar's canonical forms before parsing
_REWRITES = (
    (re.compile(r"^where (?:can|could|do|would|should|might) (?:i|we) (?:find|get) (.+)$"), r"where is \1"),
    (re.compile(r"^where (?:did|have) (?:you|we|i) (?:last )?(?:see|seen|put|leave|left|spot|spotted) (.+)$"), r"where is \1"),
    (re.compile(r"^where do you (?:think|guess|reckon) (.+?) (?:is|are|might be|could be)$"), r"where is \1"),
    (re.compile(r"^(?:do you know |tell me )where (.+?) (?:is|are)$"), r"where is \1"),
    (re.compile(r"^(?:is there|are there) (?:a |an |any )?(.+?) (?:around|here|somewhere)$"), r"find \1"),
    (re.compile(r"^(?:show me|list) (?:what|everything|all) (?:is |that is |that's )?(on|in|inside) (.+)$"), r"what is \1 \2"),
    (re.compile(r"^(?:i (?:want|need|would like|'d like)) (?:a |an |the |some )?(.+)$"), r"bring me \1"),
)

RELATION_WORDS = {
    "on": "on", "onto": "on", "on top of": "on",
    "in": "in", "into": "in", "inside": "in", "inside of": "in",
    "next to": "near", "near": "near", "beside": "near", "by": "near", "close to": "near",
    "alongside": "near",
}


@dataclass(frozen=True)
class ParsedRequest:
    """An intent and the raw phrases of its slots (still words, not classes)."""

    intent: str
    slots: dict[str, str] = field(default_factory=dict)


def normalize(text: str) -> str:
    """Lower-case, drop control characters, emoji and punctuation, strip politeness."""
    if not isinstance(text, str):
        raise InputError("a request must be text")
    if len(text) > MAX_REQUEST_CHARS:
        raise InputError(
            f"request too long ({len(text)} characters; at most {MAX_REQUEST_CHARS})"
        )
    text = unicodedata.normalize("NFKC", text)
    text = text.replace("\u2019", "'").replace("\u2018", "'")
    kept = []
    for ch in text:
        cat = unicodedata.category(ch)
        if ch.isalnum() and ch.isascii() or ch in " '-_":
            kept.append(ch.lower())
        elif cat[0] in "CPSZ" or not ch.isascii():
            kept.append(" ")
        else:
            kept.append(" ")
    out = re.sub(r"\s+", " ", "".join(kept)).strip(" -'_")
    out = re.sub(r"(?<=\w)'s\b", " 's", out)  # "where's" -> "where 's"
    prev = None
    while prev != out:
        prev = out
        out = _POLITE_PREFIX.sub("", out, count=1).strip()
        out = _POLITE_SUFFIX.sub("", out).strip()
    out = out.replace(" 's", " is") if out.startswith(("where 's", "what 's")) else out
    for pattern, repl in _REWRITES:
        out = pattern.sub(repl, out)
    return out


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR, start="start", parser="earley", ambiguity="resolve")


def _words(tree: Tree) -> str:
    return " ".join(str(t) for t in tree.scan_values(lambda v: isinstance(v, Token)))


def _children(tree: Tree) -> tuple[list[Tree], list[Token]]:
    subtrees = [c for c in tree.children if isinstance(c, Tree)]
    tokens = [c for c in tree.children if isinstance(c, Token)]
    return subtrees, tokens


def parse_request(text: str) -> ParsedRequest:
    """Parse one request. Raises :class:`InputError` for text the grammar does not cover."""
    norm = normalize(text)
    if not norm:
        raise InputError("empty request; try 'help'")
    try:
        tree = _parser().parse(norm)
    except (UnexpectedInput, UnexpectedEOF):
        raise InputError(
            f"I did not understand '{norm[:80]}'; try 'find the coke', 'where is the remote', "
            "'put the cup on the tray', 'bring me the coke' or 'help'"
        ) from None
    intent = str(tree.data)
    nps, tokens = _children(tree)
    phrases = [_words(n) for n in nps]
    slots: dict[str, str] = {}
    if intent in ("find", "where"):
        slots["object"] = phrases[0]
    elif intent == "what":
        loc = next(t for t in tokens if t.type == "LOC")
        slots["relation"] = RELATION_WORDS[str(loc)]
        slots["target"] = phrases[0]
    elif intent == "put":
        prep = next(t for t in tokens if t.type == "PREP")
        slots.update(object=phrases[0], relation=RELATION_WORDS[str(prep)], target=phrases[1])
    elif intent == "bring":
        slots["object"] = phrases[0]
        if len(phrases) > 1:
            slots["target"] = phrases[1]
    elif intent in ("teach", "do"):
        words = phrases[0].split()
        while len(words) > 1 and words[0] in ("the", "a", "an", "my", "task", "our"):
            words = words[1:]
        slots["task"] = "_".join(words)
    elif intent == "explore":
        slots["room"] = phrases[0]
    return ParsedRequest(intent, slots)
