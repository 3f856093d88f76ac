"""Grounding: the words of a span to an ontology class (SKOS labels of ontology/srp.ttl), a
room class or a shipped world, each with a score in [0, 1].

Scores: the span's content words are exactly a label (1.0); a plural or spacing variant of
one (0.98); a label inside a longer span, less 0.04 per other content word (a floor of
0.8); a typo (rapidfuzz ratio >= ``FuzzyConfig.offer``): ``typo_scale`` x ratio, which stays
below the acting threshold, so a typo is offered back ("did you mean 'coke'?"), never
silently corrected. Two different classes in one span ("the tray and the fork") score
``conflict``. Classes go to scene instances in the tasks (``srp_kb.tasks.arrange``, whose
``AmbiguousObject`` names the candidates; the shell asks back).
"""

from __future__ import annotations

from dataclasses import dataclass

from rapidfuzz import fuzz, process

from cli.nl.lexicon import get_lexicon
from srp_kb.errors import InputError, UnknownNameError

STOP = frozenset({
    "the", "a", "an", "my", "your", "our", "his", "her", "their", "some", "any", "this", "that",
    "these", "those", "of", "one", "all", "every", "each", "please", "me", "us", "it", "its",
    "there", "here", "again", "now", "for", "bottle", "bottles", "piece", "pieces", "little",
    "big", "small", "red", "blue", "green", "white", "black", "old", "new", "usual", "usually",
    "just", "so", "and", "is", "are", "was", "were", "be", "i", "you", "we", "did", "do",
    "does", "have", "has", "got", "go", "gone", "went", "leave", "left", "put", "keep", "kept",
    "think", "might", "would", "could", "can", "should", "thing", "stuff", "over", "up", "down",
    "right", "away", "anywhere", "somewhere", "around", "last", "time", "today", "thanks",
    "thank", "pls", "plz", "kindly", "okay", "ok", "hey", "hi", "yo", "um", "uh", "see", "seen",
    "saw", "find", "know", "whole", "entire", "other", "another", "everywhere", "anything",
})


@dataclass(frozen=True)
class FuzzyConfig:
    """Typo tolerance: a typo is offered at ratio >= ``offer``, never acted on."""

    offer: float = 78.0  # rapidfuzz ratio (0..100) at which a near label is offered as did-you-mean
    typo_scale: float = 0.6  # score of a typo = typo_scale * ratio / 100 (< the acting threshold)
    extra_word: float = 0.04  # score lost per content word beside the label
    floor: float = 0.8  # lowest score of an exact label inside a longer span
    conflict: float = 0.3  # two different classes named in one span


FUZZY = FuzzyConfig()


@dataclass(frozen=True)
class Grounding:
    """A span's meaning: ``kind`` object | room | world; ``cls`` a class (or a world name)."""

    cls: str
    kind: str
    score: float
    said: str
    exact: bool = True


@dataclass(frozen=True)
class GroundedRequest:
    """A request whose object, target and room args are ontology class names."""

    intent: str
    args: dict[str, str | None]


def singular(word: str) -> list[str]:
    forms = [word]
    if word.endswith("ies") and len(word) > 4:
        forms.append(word[:-3] + "y")
    if word.endswith(("ses", "xes", "ches", "shes")):
        forms.append(word[:-2])
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        forms.append(word[:-1])
    return forms


def _variants(words: list[str]) -> list[tuple[str, bool]]:
    """(phrase, is the phrase as said): singular forms, joined ("lap top" -> "laptop"), hyphens."""
    out: list[tuple[str, bool]] = []
    for k, last in enumerate(singular(words[-1])):
        phrase = " ".join([*words[:-1], last])
        out.append((phrase, k == 0))
        if len(words) > 1:
            out += [(phrase.replace(" ", ""), False), (phrase.replace(" ", "-"), False)]
    return out


def _tables(kinds: tuple[str, ...]) -> list[tuple[str, dict[str, str]]]:
    lex = get_lexicon()
    out = []
    for kind in kinds:
        if kind == "world":
            out.append((kind, {w: w for w in lex.worlds}))
        else:
            out.append((kind, lex.rooms if kind == "room" else lex.objects))
    return out


def content_words(words: list[str] | str) -> list[str]:
    """The words that can name something; "of" stays between two of them ("box of popcorn")."""
    if isinstance(words, str):
        words = words.lower().replace("-", " ").split()
    out = [w for w in words if w not in STOP or w == "of"]
    return [w for i, w in enumerate(out) if w != "of" or 0 < i < len(out) - 1 and out[i + 1] != "of"]


def ground_span(words: list[str] | str, kinds: tuple[str, ...] = ("object",),
                fuzzy: FuzzyConfig = FUZZY) -> Grounding | None:
    """The best meaning of a span among ``kinds`` (tried in order on ties), or None."""
    said = content_words(words)
    if not said:
        return None
    tables = _tables(kinds)
    found: list[tuple[int, int, Grounding]] = []  # (start, end, grounding)
    n_words = len(said)
    taken = [False] * n_words
    for n in range(n_words, 0, -1):  # longest sub-span first: "coffee table" before "table"
        for start in range(0, n_words - n + 1):
            if any(taken[start : start + n]):
                continue
            hit = _exact(said[start : start + n], tables)
            if hit is not None:
                found.append((start, start + n, hit))
                for i in range(start, start + n):
                    taken[i] = True
    if found:
        classes = {g.cls for *_, g in found}
        best = max(found, key=lambda f: (f[1] - f[0], f[2].score))[2]
        if len(classes) > 1:
            return Grounding(best.cls, best.kind, fuzzy.conflict, " ".join(said), False)
        extra = n_words - sum(e - s for s, e, _ in found) - sum(
            1 for i, w in enumerate(said) if w == "of" and not taken[i])
        score = best.score if extra == 0 else max(fuzzy.floor, best.score - fuzzy.extra_word * extra)
        return Grounding(best.cls, best.kind, score, " ".join(said), extra == 0)
    typo = nearest(" ".join(said), kinds, fuzzy)
    if typo is None:
        return None
    label, kind, ratio = typo
    cls = dict(tables)[kind][label]
    return Grounding(cls, kind, fuzzy.typo_scale * ratio / 100.0, " ".join(said), False)


def _exact(words: list[str], tables: list[tuple[str, dict[str, str]]]) -> Grounding | None:
    for phrase, as_said in _variants(words):
        for kind, table in tables:
            if phrase in table:
                return Grounding(table[phrase], kind, 1.0 if as_said else 0.98, " ".join(words))
    return None


def nearest(said: str, kinds: tuple[str, ...], fuzzy: FuzzyConfig = FUZZY) -> tuple[str, str, float] | None:
    """The nearest label to a misspelt span, (label, kind, ratio), when ratio >= ``fuzzy.offer``."""
    best: tuple[str, str, float] | None = None
    for kind, table in _tables(kinds):
        m = process.extractOne(said, list(table), scorer=fuzz.ratio, score_cutoff=fuzzy.offer)
        if m is not None and (best is None or m[1] > best[2]):
            best = (m[0], kind, float(m[1]))
    return best


def suggestions(said: str, kinds: tuple[str, ...] = ("object",), fuzzy: FuzzyConfig = FUZZY) -> list[str]:
    """Labels near enough to offer ("keys" is offered nothing, not "cornflakes")."""
    out: list[tuple[float, str]] = []
    for _, table in _tables(kinds):
        for label, ratio, _ in process.extract(said, list(table), scorer=fuzz.ratio, limit=3,
                                                score_cutoff=fuzzy.offer):
            out.append((ratio, label))
    return [lab for _, lab in sorted(out, reverse=True)[:3]]


def ground_class(phrase: str, *, room: bool = False) -> str:
    """The class a noun phrase names exactly ("the coke can" -> "Coke"); a typo or an unknown
    word is an :class:`UnknownNameError` offering only labels close enough to mean it."""
    kinds = ("room",) if room else ("object",)
    g = ground_span(phrase, kinds)
    kind = kinds[0]
    if g is not None and g.exact or g is not None and g.score >= FUZZY.floor:
        return g.cls
    said = " ".join(content_words(phrase))
    if not said:
        raise InputError(f"no {kind} named in '{phrase}'")
    raise UnknownNameError(kind, said, suggestions(said, kinds))
