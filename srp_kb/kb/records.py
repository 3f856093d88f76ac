"""What the knowledge base stores, as plain records, and their N-Triples form.

An object instance::

    kb:object/cup a srp:ObjectInstance, srp:Cup ;
        srp:objectId "cup" ; skos:prefLabel "cup" ;
        srp:pose "0.9 0.1 0.74 0.0 0.0 1.57" ; srp:size "0.08 0.08 0.1" ;
        srp:classBelief kb:object/cup/belief/Cup ; srp:inRoom kb:room/kitchen ;
        srp:source "digest" ; srp:likelihood 0.93 .
    kb:object/cup/belief/Cup a srp:ClassBelief ; srp:class srp:Cup ; srp:p 0.9 .

A relation observation (the memories of GOP, seed 5.4.2)::

    kb:obs/<uuid> a sosa:Observation, srp:RelationObservation ;
        srp:subjectObject kb:object/coke ; srp:objectObject kb:object/box_1 ;
        srp:relation srp:In ; srp:pair kb:pair/coke/box_1 ; sosa:phenomenonTime "2026-01-01T10:00:00Z"^^xsd:dateTime ;
        prov:wasGeneratedBy kb:visit/visit_3 ; srp:source "ctmap" .
    kb:pair/coke/box_1 srp:seenIn kb:obs/<uuid> ; srp:lastIn "2026-01-01T10:00:00Z"^^xsd:dateTime .
    kb:visit/visit_3 a srp:Visit ; skos:prefLabel "visit_3" .

The two ``kb:pair`` triples are the observation's entries in its pair's memory index
(:mod:`srp_kb.kb.memory`): written in the same transaction, read with one index range
scan per pair.

A task: ``kb:task/<name> a srp:Task`` with ``skos:prefLabel``, ``srp:sceneName``,
``srp:perception``, ``dcterms:created``, ``srp:goalRelation`` nodes
(``srp:relation``, ``srp:subjectObject``, ``srp:objectObject``, ``srp:subjectClass``,
``srp:objectClass``) and its goal-scene objects (``dcterms:hasPart``, laid out like
world objects under ``kb:task/<name>/object/<id>``).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from datetime import datetime

from srp_kb.kb import terms as T

Pose6 = tuple[float, float, float, float, float, float]
Size3 = tuple[float, float, float]

#: CONTRACT scene relations <-> GOP relations (docs/internals.md)
SCENE_TO_GOP = {"on": "On", "in": "In", "near": "Proximity"}
GOP_TO_SCENE = {v: k for k, v in SCENE_TO_GOP.items()}
GOP_RELATIONS = ("In", "On", "Contain", "Support", "Proximity", "Disjoint")


@dataclass
class ObjectRecord:
    """One object instance: its most likely class, pose, size and class belief."""

    id: str
    cls: str
    pose: Pose6
    size: Size3
    class_belief: dict[str, float] = field(default_factory=dict)
    room: str | None = None
    source: str = "oracle"
    likelihood: float | None = None


@dataclass
class RelationObservation:
    """``relation(subject, object)`` seen at ``time`` during ``visit`` (GOP relation names)."""

    subject: str
    object: str
    relation: str
    time: datetime
    visit: str = "visit_0"
    source: str = "ctmap"


@dataclass
class TaskRecord:
    """A taught task: the goal scene graph (CONTRACT relation names) and its objects."""

    name: str
    goal: list[tuple[str, str, str]]
    objects: list[ObjectRecord] = field(default_factory=list)
    created: datetime = field(default_factory=lambda: T.to_utc(datetime.now()))
    perception: str = "oracle"
    scene: str = ""


@dataclass
class PairMemory:
    """The memories of one ordered pair (subject, object) for GOP (seed 5.4.2).

    ``counts`` is the long-term memory (observations per relation, F_LT);
    ``last_seen`` the short-term memory (latest time per relation, the t of eq. 5.4).
    Relations never observed for the pair are absent from both.
    """

    counts: dict[str, int] = field(default_factory=dict)
    last_seen: dict[str, datetime] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def frequency(self, relation: str) -> float:
        """F_LT: the share of this pair's observations that saw ``relation`` (0 if none)."""
        total = self.total
        return self.counts.get(relation, 0) / total if total else 0.0

    def age(self, relation: str, now: datetime) -> float | None:
        """Seconds since ``relation`` was last observed (the Delta t of eq. 5.4), or None."""
        seen = self.last_seen.get(relation)
        return None if seen is None else (T.to_utc(now) - seen).total_seconds()


def _vec(values: tuple[float, ...] | list[float], n: int, what: str) -> str:
    vals = [float(v) for v in values]
    if len(vals) != n:
        raise ValueError(f"{what} needs {n} numbers, got {len(vals)}")
    return " ".join(repr(v) for v in vals)


def parse_vec(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split())


def object_lines(rec: ObjectRecord, iri: str | None = None) -> list[str]:
    """N-Triples lines of one object instance (at ``iri``, default ``kb:object/<id>``)."""
    s = T.nt(iri or T.object_iri(rec.id))
    rdf_type = T.nt(str(T.RDF.type))
    lines = [
        f"{s} {rdf_type} {T.nt(T.srp_term('ObjectInstance'))} .",
        f"{s} {rdf_type} {T.nt(T.class_iri(rec.cls))} .",
        f"{s} {T.nt(T.srp_term('objectId'))} {T.lit(rec.id)} .",
        f"{s} {T.nt(str(T.SKOS.prefLabel))} {T.lit(rec.id)} .",
        f"{s} {T.nt(T.srp_term('pose'))} {T.lit(_vec(rec.pose, 6, 'pose'))} .",
        f"{s} {T.nt(T.srp_term('size'))} {T.lit(_vec(rec.size, 3, 'size'))} .",
        f"{s} {T.nt(T.srp_term('source'))} {T.lit(rec.source)} .",
    ]
    if rec.room is not None:
        lines.append(f"{s} {T.nt(T.srp_term('inRoom'))} {T.nt(T.room_iri(rec.room))} .")
    if rec.likelihood is not None:
        lines.append(f"{s} {T.nt(T.srp_term('likelihood'))} {T.lit_double(rec.likelihood)} .")
    base = iri or T.object_iri(rec.id)
    for cls, p in sorted(rec.class_belief.items()):
        b = T.nt(f"{base}/belief/{T.quote(cls, safe='')}")
        lines += [
            f"{s} {T.nt(T.srp_term('classBelief'))} {b} .",
            f"{b} {rdf_type} {T.nt(T.srp_term('ClassBelief'))} .",
            f"{b} {T.nt(T.srp_term('class'))} {T.nt(T.class_iri(cls))} .",
            f"{b} {T.nt(T.srp_term('p'))} {T.lit_double(p)} .",
        ]
    return lines


class _ObsTerms:
    """Pre-rendered constant terms of observation triples (hot path of the bench)."""

    def __init__(self) -> None:
        self.type = T.nt(str(T.RDF.type))
        self.sosa_obs = T.nt(str(T.SOSA.Observation))
        self.rel_obs = T.nt(T.srp_term("RelationObservation"))
        self.subj = T.nt(T.srp_term("subjectObject"))
        self.obj = T.nt(T.srp_term("objectObject"))
        self.rel = T.nt(T.srp_term("relation"))
        self.pair = T.nt(T.srp_term("pair"))
        self.time = T.nt(str(T.SOSA.phenomenonTime))
        self.gen = T.nt(str(T.PROV.wasGeneratedBy))
        self.source = T.nt(T.srp_term("source"))
        self.visit = T.nt(T.srp_term("Visit"))
        self.label = T.nt(str(T.SKOS.prefLabel))
        self.seen = {r: T.nt(f"{T.SRP_IRI}seen{r}") for r in GOP_RELATIONS}
        self.last = {r: T.nt(f"{T.SRP_IRI}last{r}") for r in GOP_RELATIONS}


_OBS: _ObsTerms | None = None


def observation_lines(obs: list[RelationObservation]) -> list[str]:
    """N-Triples lines of relation observations (11 per observation, 2 per new visit).

    The last two of each are the observation's entries in its pair's memory index
    (``srp:seen<Rel>`` the observation, ``srp:last<Rel>`` its time; :mod:`srp_kb.kb.memory`),
    so a visit's observations and their index entries are one write.
    """
    global _OBS
    if _OBS is None:
        _OBS = _ObsTerms()
    c = _OBS
    lines: list[str] = []
    visits: set[str] = set()
    for o in obs:
        if o.relation not in GOP_RELATIONS:
            from srp_kb.errors import UnknownNameError

            raise UnknownNameError("relation", o.relation, GOP_RELATIONS)
        if not isinstance(o.time, datetime):
            from srp_kb.errors import InputError

            raise InputError(
                f"observation {o.relation}({o.subject}, {o.object}): time must be a datetime, "
                f"got {type(o.time).__name__} {o.time!r} (offset sim seconds from an aware epoch)"
            )
        s = f"<{T.KB_IRI}obs/{uuid.uuid4().hex}>"
        v = T.nt(T.visit_iri(o.visit))
        pair = T.nt(T.pair_iri(o.subject, o.object))
        when = f'"{T.time_text(o.time)}"^^<{T.XSD}dateTime>'
        lines += [
            f"{s} {c.type} {c.sosa_obs} .",
            f"{s} {c.type} {c.rel_obs} .",
            f"{s} {c.subj} {T.nt(T.object_iri(o.subject))} .",
            f"{s} {c.obj} {T.nt(T.object_iri(o.object))} .",
            f"{s} {c.rel} {T.nt(T.relation_iri(o.relation))} .",
            f"{s} {c.pair} {pair} .",
            f"{s} {c.time} {when} .",
            f"{pair} {c.seen[o.relation]} {s} .",
            f"{pair} {c.last[o.relation]} {when} .",
            f"{s} {c.gen} {v} .",
            f"{s} {c.source} {T.lit(o.source)} .",
        ]
        if o.visit not in visits:
            visits.add(o.visit)
            lines += [f"{v} {c.type} {c.visit} .", f"{v} {c.label} {T.lit(o.visit)} ."]
    return lines


def task_lines(task: TaskRecord) -> list[str]:
    """N-Triples lines of a task, its goal relation nodes and its goal-scene objects."""
    t = T.task_iri(task.name)
    s = T.nt(t)
    rdf_type = T.nt(str(T.RDF.type))
    lines = [
        f"{s} {rdf_type} {T.nt(T.srp_term('Task'))} .",
        f"{s} {T.nt(str(T.SKOS.prefLabel))} {T.lit(task.name)} .",
        f"{s} {T.nt(T.srp_term('sceneName'))} {T.lit(task.scene)} .",
        f"{s} {T.nt(T.srp_term('perception'))} {T.lit(task.perception)} .",
        f"{s} {T.nt(str(T.DCTERMS.created))} {T.lit_time(task.created)} .",
    ]
    classes = {o.id: o.cls for o in task.objects}
    for obj in task.objects:
        o_iri = T.task_iri(task.name, "object", obj.id)
        lines.append(f"{s} {T.nt(str(T.DCTERMS.hasPart))} {T.nt(o_iri)} .")
        lines += object_lines(obj, o_iri)
    for i, (rel, a, b) in enumerate(task.goal):
        g = T.nt(T.task_iri(task.name, "goal", str(i)))
        gop = SCENE_TO_GOP.get(rel)
        rel_term = T.nt(T.relation_iri(gop)) if gop else T.lit(rel)
        lines += [
            f"{s} {T.nt(T.srp_term('goalRelation'))} {g} .",
            f"{g} {rdf_type} {T.nt(T.srp_term('GoalRelation'))} .",
            f"{g} {T.nt(T.srp_term('relation'))} {rel_term} .",
            f"{g} {T.nt(str(T.RDF.value))} {T.lit(str(i))} .",
            f"{g} {T.nt(T.srp_term('subjectObject'))} {T.nt(T.task_iri(task.name, 'object', a))} .",
            f"{g} {T.nt(T.srp_term('objectObject'))} {T.nt(T.task_iri(task.name, 'object', b))} .",
        ]
        for prop, oid in (("subjectClass", a), ("objectClass", b)):
            if oid in classes:
                lines.append(f"{g} {T.nt(T.srp_term(prop))} {T.nt(T.class_iri(classes[oid]))} .")
    return lines
