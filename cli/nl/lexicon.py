"""The words the language front end knows, all read from the ontology.

- intents, prepositions and task-name fillers: the SKOS concepts of ``ontology/lexicon.ttl``
  (``skos:notation`` is the intent or relation name; ``prefLabel`` / ``altLabel`` the words
  people say; a ``hiddenLabel`` is understood but only approximately, so it is asked back);
- object and room words: the SKOS labels of the classes in ``ontology/srp.ttl`` (through the
  catalog);
- world words: the shipped building worlds (``scenes/building/*.yaml``).

Phrases are kept as word tuples so the parser matches whole words, longest first. Read once
per process (rdflib); nothing here imports torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

LEX_NS = "https://srp.dev/lexicon#"
_SKOS = "http://www.w3.org/2004/02/skos/core#"
Phrase = tuple[str, ...]


@dataclass(frozen=True)
class Lexicon:
    """Word tuples -> meaning; ``*_approx`` phrases are understood with a lower confidence."""

    intents: dict[Phrase, str]
    relations: dict[Phrase, str]
    relations_approx: dict[Phrase, str]
    fillers: frozenset[Phrase]
    objects: dict[str, str]  # label (and class name, lower case) -> class
    rooms: dict[str, str]
    worlds: frozenset[str]
    #: the longest phrase (in words) of each table, bounding the matcher's window
    longest: int

    def match(self, table: dict[Phrase, str], words: list[str], at: int) -> tuple[int, str] | None:
        """The longest phrase of ``table`` starting at ``words[at]``: (length, meaning)."""
        for n in range(min(self.longest, len(words) - at), 0, -1):
            hit = table.get(tuple(words[at : at + n]))
            if hit is not None:
                return n, hit
        return None


#: intents said with a verb, whose -ing form means the same ("putting the spoon in the bowl")
_VERB_INTENTS = frozenset({"find", "put", "bring", "teach", "do", "explore"})
_DOUBLING = frozenset({"put", "get", "set", "grab", "drop", "pop", "stop", "run", "map", "spot", "chop", "scan", "patrol"})
_NOT_VERBS = frozenset({"can", "could", "let", "see", "what", "where", "any", "have", "the", "this", "time", "setup"})


def _ing(verb: str) -> str:
    """The -ing form of a verb: put -> putting, place -> placing, fetch -> fetching."""
    if verb in _DOUBLING:
        return verb + verb[-1] + "ing"
    if verb.endswith("e") and not verb.endswith(("ee", "ye", "oe")) and len(verb) > 2:
        return verb[:-1] + "ing"
    return verb + "ing"


@cache
def get_lexicon() -> Lexicon:
    """The lexicon of the installed ontology, read once."""
    import rdflib

    from srp_kb.paths import ontology_dir, scenes_dir
    from srp_kb.scene.catalog import get_catalog

    g = rdflib.Graph().parse(ontology_dir() / "lexicon.ttl", format="turtle")
    in_scheme = rdflib.URIRef(_SKOS + "inScheme")
    notation = rdflib.URIRef(_SKOS + "notation")
    labels = {k: rdflib.URIRef(_SKOS + k) for k in ("prefLabel", "altLabel", "hiddenLabel")}
    tables: dict[str, dict[Phrase, str]] = {"Intents": {}, "Relations": {}, "Fillers": {}}
    approx: dict[Phrase, str] = {}
    for concept, scheme in g.subject_objects(in_scheme):
        name = str(scheme)[len(LEX_NS):]
        meaning = str(g.value(concept, notation))
        for kind, prop in labels.items():
            for label in g.objects(concept, prop):
                words = tuple(str(label).lower().replace("'s", " is").split())
                if kind == "hiddenLabel":
                    approx[words] = meaning
                else:
                    tables[name][words] = meaning
    for phrase, meaning in list(tables["Intents"].items()):   # "would you mind putting ..."
        if meaning in _VERB_INTENTS and phrase[0].isalpha() and len(phrase[0]) > 2 and phrase[0] not in _NOT_VERBS:
            tables["Intents"].setdefault((_ing(phrase[0]), *phrase[1:]), meaning)
    catalog = get_catalog()
    objects: dict[str, str] = {}
    rooms: dict[str, str] = {}
    for name, info in catalog.classes.items():
        index = rooms if info.is_room else objects
        for label in (*info.labels, name.lower()):
            index.setdefault(label.lower(), name)
    worlds = frozenset(p.stem.lower() for p in (scenes_dir() / "building").glob("*.yaml"))
    longest = max(len(p) for t in (*tables.values(), approx) for p in t)
    return Lexicon(
        intents=tables["Intents"],
        relations=tables["Relations"],
        relations_approx=approx,
        fillers=frozenset(tables["Fillers"]),
        objects=objects,
        rooms=rooms,
        worlds=worlds,
        longest=longest,
    )
