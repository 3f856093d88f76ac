"""Vocabulary and instance IRIs of the knowledge base, and N-Triples term writers.

Ontology terms live in ``https://srp.dev/ontology#`` (prefix ``srp:``); they come from
:mod:`srp_kb.vocab` (the foundation's ``DefinedNamespace``) when it exists, else from a
plain :class:`rdflib.Namespace` with the same IRI. Instances live under
``https://srp.dev/kb/`` (prefix ``kb:``):

=============================  ==================================================
``kb:object/<id>``             a world object instance (``srp:ObjectInstance``)
``kb:object/<id>/belief/<C>``  one entry of its class belief (``srp:class``, ``srp:p``)
``kb:room/<id>``               a room named by ``srp:inRoom``
``kb:obs/<uuid>``              one relation observation (``sosa:Observation``)
``kb:pair/<s>/<o>``            the ordered pair of an observation (``srp:pair``): the
                               index key that keeps the GOP memories fast at 10^6;
                               subject of the pair's memory index (``srp:seen<R>``,
                               ``srp:last<R>``; :mod:`srp_kb.kb.memory`)
``kb:meta/memory-index``       ``srp:memoryIndex "1"`` while that index is complete
``kb:visit/<name>``            a visit (``srp:Visit``) that generated observations
``kb:task/<name>``             a taught task (``srp:Task``)
``kb:task/<name>/goal/<i>``    its i-th goal relation (``srp:goalRelation`` node)
``kb:task/<name>/object/<id>`` an object of its goal scene (``dcterms:hasPart``)
=============================  ==================================================

Ids and names are percent-encoded where they hold characters an IRI path cannot.
Writers below produce N-Triples text directly: both back ends load it (embedded:
``pyoxigraph.Store.load``/``update``; server: ``INSERT DATA``), which is much faster than
building rdflib terms for 10^6 observations.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from functools import lru_cache
from typing import Any
from urllib.parse import quote, unquote

from rdflib import Namespace, URIRef
from rdflib.namespace import DCTERMS, PROV, RDF, SKOS, SOSA, XSD

_SRP_DEFINED: Any = None
try:  # the foundation's DefinedNamespace (a misspelt term raises)
    from srp_kb.vocab import SRP as _SRP_DEFINED

    SRP_IRI = str(_SRP_DEFINED)
except (ImportError, SyntaxError):  # pragma: no cover - until srp_kb.vocab lands
    SRP_IRI = "https://srp.dev/ontology#"

KB_IRI = "https://srp.dev/kb/"
SRP = Namespace(SRP_IRI)
KB = Namespace(KB_IRI)

__all__ = [
    "DCTERMS", "KB", "KB_IRI", "PREFIXES", "PROV", "RDF", "SKOS", "SOSA", "SRP", "SRP_IRI", "XSD",
    "belief_iri", "class_iri", "curie", "from_iri", "lit", "lit_double", "lit_time", "nt", "object_iri",
    "obs_iri", "pair_iri", "parse_time", "relation_iri", "room_iri", "srp_term", "task_iri", "time_text", "to_utc",
    "visit_iri", "MEMORY_INDEX_IRI",
]


#: KB terms the ontology may not declare yet (srp:pair, the memory index); used unchecked
KB_EXTRA_TERMS = ("pair", "memoryIndex")

#: the node that says the memory index covers every observation (:mod:`srp_kb.kb.memory`)
MEMORY_INDEX_IRI = f"{KB_IRI}meta/memory-index"


def srp_term(name: str) -> str:
    """The IRI string of ontology term ``srp:name`` (checked against srp_kb.vocab if present)."""
    if _SRP_DEFINED is not None and name not in KB_EXTRA_TERMS:
        return str(getattr(_SRP_DEFINED, name))
    return SRP_IRI + name


PREFIXES = {
    "srp": SRP_IRI,
    "kb": KB_IRI,
    "rdf": str(RDF),
    "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
    "xsd": str(XSD),
    "skos": str(SKOS),
    "sosa": str(SOSA),
    "prov": str(PROV),
    "dcterms": str(DCTERMS),
    "owl": "http://www.w3.org/2002/07/owl#",
}


def sparql_prefixes() -> str:
    """``PREFIX`` lines for every prefix above."""
    return "".join(f"PREFIX {p}: <{iri}>\n" for p, iri in PREFIXES.items())


_SAFE = re.compile(r"[A-Za-z0-9_.~-]+")


@lru_cache(maxsize=65536)
def _seg(name: str) -> str:
    """One IRI path segment: ids as they are when safe, else percent-encoded (cached: hot).

    ``.`` and ``..`` are encoded too (``%2E``): servers that normalise IRIs (Jena) would
    otherwise remove them as dot segments (RFC 3986 5.2.4).
    """
    if name in (".", ".."):
        return name.replace(".", "%2E")
    return name if _SAFE.fullmatch(name) else quote(name, safe="")


def object_iri(obj_id: str) -> str:
    return f"{KB_IRI}object/{_seg(obj_id)}"


def belief_iri(obj_id: str, cls: str) -> str:
    return f"{KB_IRI}object/{_seg(obj_id)}/belief/{_seg(cls)}"


def room_iri(room_id: str) -> str:
    return f"{KB_IRI}room/{_seg(room_id)}"


def obs_iri(key: str) -> str:
    return f"{KB_IRI}obs/{_seg(key)}"


def pair_iri(subj: str, obj: str) -> str:
    return f"{KB_IRI}pair/{_seg(subj)}/{_seg(obj)}"


def visit_iri(name: str) -> str:
    return f"{KB_IRI}visit/{_seg(name)}"


def task_iri(name: str, *rest: str) -> str:
    tail = "".join(f"/{_seg(r)}" for r in rest)
    return f"{KB_IRI}task/{_seg(name)}{tail}"


def class_iri(cls: str) -> str:
    """The ontology class IRI of a class name (``Coke`` -> ``srp:Coke``); not checked."""
    return SRP_IRI + _seg(cls)


def relation_iri(relation: str) -> str:
    """``srp:On`` etc. for a GOP relation name."""
    return SRP_IRI + _seg(relation)


def from_iri(iri: str, prefix: str) -> str:
    """The id a ``prefix + quoted id`` IRI names (inverse of the builders above)."""
    if not iri.startswith(prefix):
        raise ValueError(f"{iri} does not start with {prefix}")
    return unquote(iri[len(prefix):])


_ESCAPES = str.maketrans({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r"})


def nt(iri: str) -> str:
    """An IRI as an N-Triples term."""
    return f"<{iri}>"


def lit(text: str) -> str:
    """A plain string literal as an N-Triples term."""
    return f'"{text.translate(_ESCAPES)}"'


def lit_double(x: float) -> str:
    return f'"{float(x)!r}"^^<{XSD}double>'


def to_utc(t: datetime) -> datetime:
    """Naive datetimes are read as UTC; everything is stored and returned as aware UTC."""
    return t.replace(tzinfo=UTC) if t.tzinfo is None else t.astimezone(UTC)


def time_text(t: datetime) -> str:
    """The canonical lexical form of an ``xsd:dateTime`` in UTC: ``Z`` suffix, fractional
    seconds without trailing zeros (what Oxigraph's ``STR`` gives back, so the memory index
    rebuilt on the server matches the one written by the client)."""
    u = to_utc(t)
    text = u.replace(microsecond=0, tzinfo=None).isoformat()
    if u.microsecond:
        text += f".{u.microsecond:06d}".rstrip("0")
    return text + "Z"


def lit_time(t: datetime) -> str:
    """An ``xsd:dateTime`` literal in UTC with a ``Z`` suffix."""
    return f'"{time_text(t)}"^^<{XSD}dateTime>'


def parse_time(text: str) -> datetime:
    """Parse an ``xsd:dateTime`` lexical form into an aware UTC datetime."""
    return to_utc(datetime.fromisoformat(text.replace("Z", "+00:00")))


def uri(iri: str) -> URIRef:
    return URIRef(iri)


def curie(text: str) -> str:
    """``https://srp.dev/ontology#On`` -> ``srp:On`` (IRIs only; other text unchanged)."""
    for p, iri in PREFIXES.items():
        rest = text[len(iri):]
        if text.startswith(iri) and (p == "kb" or not any(c in rest for c in "/#")):
            return f"{p}:{rest}"
    return text
