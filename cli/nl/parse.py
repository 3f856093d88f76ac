"""Text -> :class:`ParsedRequest` (intent + the raw phrases of its slots): the first pass.

Normalisation first: lower case, control characters and punctuation dropped, politeness
("could you ... please") stripped, at most ``MAX_REQUEST_CHARS`` characters; then the lark
grammar of :mod:`cli.nl.grammar` (LALR: well under a millisecond). What the grammar does not
cover goes to the second pass (:mod:`cli.nl.lexical`); :mod:`cli.nl.understand` joins them.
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
    r"(?:(?:could|can|would|will|won't|wouldn't|do)\s+(?:you|u)\s+(?:please\s+|kindly\s+|mind\s+)?)?"
    r"(?:(?:tell|show)\s+me\s+(?=what|where|which|if|whether))?"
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
    # a verb around its task name: "get the snack ready", "set it all up"
    (re.compile(r"^(get|make) (.+?) ready\b(?!.*\b(?:on|onto|in|into|inside|next|near|beside|by)\b)(.*)$"),
     r"get ready \2\3"),
    (re.compile(r"^set (.+?) up\b(?!.*\b(?:on|onto|in|into|inside|next|near|beside|by)\b)(.*)$"), r"set up \1\2"),
)
#: words that colour a request without changing it ("what can you actually do")
_ADVERBS = re.compile(r"\b(?:actually|really|basically|exactly|even|um+|uh+|erm|er)\b\s*")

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
    out = "".join(kept)
    out = re.sub(r"(?<![a-z0-9])'|'(?![a-z0-9])", " ", out)  # quotes, not apostrophes ("'coke'" -> coke)
    out = re.sub(r"\s+", " ", out).strip(" -'_")
    out = re.sub(r"(?<=\w)'s\b", " 's", out)  # "where's" -> "where 's"
    prev = None
    while prev != out:
        prev = out
        out = _POLITE_PREFIX.sub("", out, count=1).strip()
        out = _POLITE_SUFFIX.sub("", out).strip()
    out = out.replace(" 's", " is") if out.startswith(("where 's", "what 's")) else out
    out = _ADVERBS.sub("", out).strip()
    for pattern, repl in _REWRITES:
        out = pattern.sub(repl, out)
    return out


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR, start="start", parser="lalr")


def _words(tree: Tree) -> str:
    return " ".join(str(t) for t in tree.scan_values(lambda v: isinstance(v, Token)))


def _children(tree: Tree) -> tuple[list[Tree], list[Token]]:
    subtrees = [c for c in tree.children if isinstance(c, Tree)]
    tokens = [c for c in tree.children if isinstance(c, Token)]
    return subtrees, tokens


NOT_UNDERSTOOD = (
    "try 'find the coke', 'where is the remote', 'what is on the table', "
    "'put the cup on the tray', 'bring me the coke' or 'help'"
)


def parse_grammar(norm: str) -> ParsedRequest | None:
    """The grammar's parse of normalised text, or None where the grammar does not cover it."""
    try:
        tree = _parser().parse(norm)
    except (UnexpectedInput, UnexpectedEOF):
        return None
    for tok in tree.scan_values(lambda v: isinstance(v, Token)):
        end = tok.end_pos
        if end is not None and end < len(norm) and norm[end] != " ":
            return None  # a keyword matched inside a word ("dog" is not "do g")
    return _slots(tree)


def parse_request(text: str) -> ParsedRequest:
    """Parse one request with the grammar alone. :class:`InputError` for text it does not cover."""
    norm = normalize(text)
    if not norm:
        raise InputError("empty request; try 'help'")
    parsed = parse_grammar(norm)
    if parsed is None:
        raise InputError(f"I did not understand '{norm[:80]}'; {NOT_UNDERSTOOD}")
    return parsed


def _slots(tree: Tree) -> ParsedRequest:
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
        words = phrases[0].split()
        while len(words) > 1 and words[0] in ("me", "us"):
            words = words[1:]
        slots["object"] = " ".join(words)
        if len(phrases) > 1:
            slots["target"] = phrases[1]
    elif intent in ("teach", "do"):
        from cli.nl.lexical import task_name
        from cli.nl.lexicon import get_lexicon

        slots["task"] = task_name(phrases[0].split(), get_lexicon()) or "_".join(phrases[0].split())
    elif intent == "explore":
        slots["room"] = phrases[0]
    return ParsedRequest(intent, slots)
