"""Answers to questions about the world: "where is X" and "what is on / in X".

``where`` ranks places from the KB's memories when it has some: every relation observation
(In / On / Proximity, and the inverses Contain / Support) between an instance of the target
class and a landmark, scored by frequency (F_LT, the LT factor of eq. 5.3) and recency (the
persistence p_stay = exp(-dt / mu) of eq. 4.3, dt measured from the class's latest
observation, mu the class's ``srp:persistence``), half each. With no memories it falls back
on common sense alone (the GOP marginals B(R_ij) of the ontology's F_CS, seed 5.4) and says
so (``basis``). Places carry human room names ("living room", "conference room 1"), never
room ids.

Without relation observations but with a map (``srp map``), places are read from the map's
estimated poses (:func:`map_places`). ``what_is`` answers from the scene given, or else from
the latest observation (one visit) of the target in the KB, else the map: never a mix.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from srp_kb.errors import UnknownNameError
from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.model import Scene

#: observed relation -> (scene relation, whether the target is the observation's subject)
_FORWARD = {"In": "in", "On": "on", "Proximity": "near"}
_BACKWARD = {"Contain": "in", "Support": "on", "Proximity": "near"}
NEAR_WEIGHT = 0.5  # "near" places are vaguer than "in" / "on": ranked after them at equal evidence
MAP_Z_TOL = 0.12  # m: an object's bottom this close to a landmark's top (mapped poses) rests on it
MAP_NEAR_M = 0.8  # m: a mapped object this close to a landmark's footprint is near it


@dataclass(frozen=True)
class Place:
    relation: str  # in | on | near
    landmark: str  # instance id
    p: float
    seen: int = 0  # observations of the target there (0 on common sense)
    last_seen: datetime | None = None


@dataclass(frozen=True)
class WhereAnswer:
    target: str
    places: list[Place]
    basis: str  # "memories" (relation observations) | "map" (the KB's map) | "common sense" | "nothing"
    observations: int = 0

    def to_json(self) -> dict[str, Any]:
        return {"basis": self.basis, "observations": self.observations,
                "places": [[p.relation, p.landmark, p.p] for p in self.places]}


@dataclass(frozen=True)
class WhatAnswer:
    relation: str
    target: str
    objects: list[tuple[str, str]]  # (id, class)
    source: str  # "scene <name>" | "visit <name>" | "map" | "nothing" (in the world, not observed yet)
    when: datetime | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"objects": [i for i, _ in self.objects], "source": self.source,
                "time": self.when.isoformat() if self.when else None}


def _label(cls: str) -> str:
    """A class as people write it ("CoffeeTable" -> "coffee table")."""
    info = get_catalog().classes.get(cls)
    return info.labels[0] if info and info.labels else cls.lower()


def room_names(scene: Scene, catalog: Catalog | None = None) -> dict[str, str]:
    """Room id -> what people call it: the class's label ("living room"), numbered where a world
    has several of one class ("conference room 1", from the id's digits or the order)."""
    catalog = catalog or get_catalog()
    per_cls = Counter(r.cls for r in scene.rooms)
    seen: Counter[str] = Counter()
    out: dict[str, str] = {}
    for r in scene.rooms:
        info = catalog.classes.get(r.cls)
        label = info.labels[0] if info and info.labels else r.id.replace("_", " ")
        if per_cls[r.cls] > 1:
            seen[r.cls] += 1
            digits = re.findall(r"\d+", r.id)
            label += f" {digits[-1] if digits else seen[r.cls]}"
        out[r.id] = label
    return out


def where(kb: Any, scene: Scene, target_cls: str, *, room: str | None = None, now: datetime | None = None,
          catalog: Catalog | None = None, gop: Any = None, top: int = 3) -> WhereAnswer:
    """The most likely places of ``target_cls`` in ``scene`` (``room``: a room class to keep)."""
    catalog = catalog or get_catalog()
    keep = _room_filter(scene, room)
    memory = _from_memories(kb, scene, target_cls, catalog, keep)
    if memory is not None:
        places, n = memory
        return WhereAnswer(target_cls, places[:top], "memories", n)
    mapped = _from_map(kb, target_cls, catalog, keep)
    if mapped:
        return WhereAnswer(target_cls, mapped[:top], "map")
    places = _from_common_sense(kb, scene, target_cls, catalog, keep, now, gop)
    return WhereAnswer(target_cls, places[:top], "common sense" if places else "nothing")


def map_places(records: list[Any], catalog: Catalog) -> dict[str, tuple[str, str]]:
    """Object id -> (in | on | near, landmark id) read from the KB's map (``srp map``). The map's
    poses are estimates (landmarks tilt a few degrees), so this reads a place with tolerances:
    the object's centre over a landmark's footprint (+5 cm) with its bottom within
    ``MAP_Z_TOL`` of the top is on it (inside a container's height: in it); else the nearest
    footprint within ``MAP_NEAR_M`` is near it."""
    from shapely.geometry import Point

    from srp_kb.scene.geometry import footprint, z_range

    def info(cls: str) -> Any:
        return catalog.classes.get(cls)

    holders = [r for r in records if info(r.cls) is not None and (
        info(r.cls).is_landmark or catalog.is_container(r.cls) or catalog.is_surface(r.cls))]
    shapes = [(h, footprint(h.pose, h.size), z_range(h.pose, h.size)) for h in holders]
    out: dict[str, tuple[str, str]] = {}
    for r in records:
        if info(r.cls) is None or info(r.cls).is_landmark:
            continue
        pt = Point(float(r.pose[0]), float(r.pose[1]))
        bottom = z_range(r.pose, r.size)[0]
        best: tuple[float, str, str] | None = None
        for h, fp, (lo, hi) in shapes:
            if h.id == r.id:
                continue
            if fp.buffer(0.05).contains(pt):
                if catalog.is_container(h.cls) and lo - 0.02 <= bottom <= hi:
                    cand = (0.0, "in", h.id)
                elif abs(bottom - hi) <= MAP_Z_TOL:
                    cand = (0.0, "on", h.id)
                else:
                    continue
            else:
                d = float(fp.distance(pt))
                if d > MAP_NEAR_M:
                    continue
                cand = (1.0 + d, "near", h.id)
            if best is None or cand[0] < best[0]:
                best = cand
        if best is not None:
            out[r.id] = (best[1], best[2])
    return out


def _from_map(kb: Any, target_cls: str, catalog: Catalog, keep: set[str] | None) -> list[Place]:
    """Places of the mapped instances of the class, weighted by their class belief."""
    if kb is None:
        return []
    records = kb.objects()
    places = map_places(records, catalog)
    weight: dict[tuple[str, str], float] = {}
    for r in records:
        if r.cls != target_cls or r.id not in places or keep is not None and places[r.id][1] not in keep:
            continue
        w = float(r.class_belief.get(target_cls, 1.0)) * (NEAR_WEIGHT if places[r.id][0] == "near" else 1.0)
        weight[places[r.id]] = weight.get(places[r.id], 0.0) + w
    z = sum(weight.values())
    if z <= 0:
        return []
    return [Place(rel, lm, round(w / z, 3)) for (rel, lm), w in sorted(weight.items(), key=lambda kv: -kv[1])]


def _room_filter(scene: Scene, room_cls: str | None) -> set[str] | None:
    """Object ids inside rooms of class ``room_cls`` (None: no filter)."""
    if room_cls is None:
        return None
    from srp_kb.scene.graph import scene_graph

    rooms = {r.id for r in scene.rooms if r.cls == room_cls}
    if not rooms:
        raise UnknownNameError("room", room_cls, sorted({r.cls for r in scene.rooms}))
    return {o for o, r in scene_graph(scene).rooms.items() if r in rooms}


def _from_memories(kb: Any, scene: Scene, target_cls: str, catalog: Catalog,
                   keep: set[str] | None) -> tuple[list[Place], int] | None:
    if kb is None:
        return None
    records = kb.objects()
    targets = sorted({o.id for o in scene.objects if o.cls == target_cls}
                     | {r.id for r in records if r.cls == target_cls})
    landmarks = sorted({o.id for o in scene.objects if o.cls != target_cls
                        and (catalog.get(o.cls).is_landmark or catalog.is_container(o.cls)
                             or catalog.is_surface(o.cls))})
    if keep is not None:
        landmarks = [lm for lm in landmarks if lm in keep]
    if not targets or not landmarks:
        return None
    pairs = [(t, lm) for t in targets for lm in landmarks] + [(lm, t) for t in targets for lm in landmarks]
    mem = kb.pair_memory(pairs)
    seen: dict[tuple[str, str], list] = {}
    for (s, o), m in mem.items():
        table, landmark = (_FORWARD, o) if s in targets else (_BACKWARD, s)
        for rel, n in m.counts.items():
            if rel not in table or not n:
                continue
            entry = seen.setdefault((table[rel], landmark), [0, None])
            # an observation is stored once per direction: count each direction's own records
            entry[0] = max(entry[0], int(n))
            last = m.last_seen.get(rel)
            if last is not None and (entry[1] is None or last > entry[1]):
                entry[1] = last
    _drop_support_chain(seen, scene)
    total = sum(n for n, _ in seen.values())
    if total == 0:
        return None
    latest = max((t for _, t in seen.values() if t is not None), default=None)
    mu = catalog.get(target_cls).mu
    freq = {k: n / total for k, (n, _) in seen.items()}
    rec = {k: (math.exp(-(latest - t).total_seconds() / mu) if latest is not None and t is not None
               and math.isfinite(mu) else 1.0) for k, (_, t) in seen.items()}
    rec_total = sum(rec.values()) or 1.0
    score = {k: (0.5 * freq[k] + 0.5 * rec[k] / rec_total) * (NEAR_WEIGHT if k[0] == "near" else 1.0)
             for k in seen}
    z = sum(score.values())
    places = [Place(rel, lm, round(s / z, 3), seen[(rel, lm)][0], seen[(rel, lm)][1])
              for (rel, lm), s in sorted(score.items(), key=lambda kv: (-kv[1], kv[0]))]
    return places, total


def _drop_support_chain(seen: dict[tuple[str, str], list], scene: Scene) -> None:
    """Sightings "on the table" that were sightings "in the box on the table" count once: the
    memories follow the support chain (srp_kb.tasks.memories), so "on X" keeps only the
    sightings not explained by a place resting on X."""
    from srp_kb.scene.graph import scene_graph

    supporter = scene_graph(scene).supporter
    for (rel, lm), entry in list(seen.items()):
        if rel != "on":
            continue
        inner = sum(n for (r, other), (n, _) in seen.items() if other != lm and supporter.get(other) == lm
                    and r in ("in", "on"))
        entry[0] = max(0, entry[0] - inner)
        if entry[0] == 0:
            del seen[(rel, lm)]


def _from_common_sense(kb: Any, scene: Scene, target_cls: str, catalog: Catalog, keep: set[str] | None,
                       now: datetime | None, gop: Any) -> list[Place]:
    """B(R_target,j) of the GOP over the world's landmarks, from F_CS alone (seed 5.4)."""
    from models.gop import RELATIONS
    from srp_kb.tasks.search_setup import prepare

    setup = prepare(scene, catalog, target_cls, "ids", None, now, gop)
    if setup.beliefs is None:
        return []
    tid = setup.objects[0].id
    cands: list[tuple[str, str, float]] = []
    for o in setup.objects[1:]:
        if keep is not None and o.id not in keep:
            continue
        b = setup.beliefs.of(tid, o.id)
        for r in ("In", "On", "Proximity"):
            p = float(b[RELATIONS.index(r)]) * (NEAR_WEIGHT * 0.5 if r == "Proximity" else 1.0)
            cands.append((_FORWARD[r], o.id, p))
    total = sum(p for *_, p in cands)
    if total <= 0:
        return []
    cands.sort(key=lambda c: (-c[2], c[1]))
    return [Place(r, j, round(p / total, 3)) for r, j, p in cands]


# -- what is on / in X ----------------------------------------------------------------------

def what_is(kb: Any, relation: str, target_cls: str, *, scene: Scene | None = None,
            world: Scene | None = None) -> WhatAnswer:
    """What is ``relation`` (on / in / near) an instance of ``target_cls``: from ``scene`` if
    given, else from the latest visit in which the KB observed the target (its instances in the
    KB and in ``world``), else the KB's map."""
    if scene is not None:
        return _from_scene(scene, relation, target_cls)
    records = kb.objects()
    targets = sorted({r.id for r in records if r.cls == target_cls}
                     | {o.id for o in (world.objects if world else []) if o.cls == target_cls})
    classes = {o.id: o.cls for o in (world.objects if world else [])} | {r.id: r.cls for r in records}
    observed = _latest_visit(kb, relation, target_cls, targets, classes)
    targets = [r.id for r in records if r.cls == target_cls]
    if observed is not None:
        return observed
    world_targets = [o.id for o in (world.objects if world else []) if o.cls == target_cls]
    if not targets and world_targets:
        return WhatAnswer(relation, target_cls, [], "nothing")  # in the world, never observed yet
    if not targets:
        known = sorted({_label(r.cls) for r in records} | {_label(o.cls) for o in (world.objects if world else [])})
        raise UnknownNameError("object", _label(target_cls), known or ["(the KB holds no map yet)"])
    cls = {r.id: r.cls for r in records}
    places = map_places(records, get_catalog())
    found = sorted(i for i, (rel, lm) in places.items() if rel == relation and lm in targets)
    return WhatAnswer(relation, target_cls, [(i, cls[i]) for i in found], "map")


def _related(relations: list[tuple[str, str, str]], rel: str, targets: set[str]) -> list[str]:
    out = {a for (r, a, b) in relations if r == rel and b in targets}
    if rel == "near":
        out |= {b for (r, a, b) in relations if r == "near" and a in targets}
    return sorted(out - targets)


def _from_scene(scene: Scene, relation: str, target_cls: str) -> WhatAnswer:
    from srp_kb.scene.graph import scene_graph

    targets = {o.id for o in scene.objects if o.cls == target_cls}
    if not targets:
        from srp_kb.errors import InputError

        raise InputError(f"there is no {_label(target_cls)} in scene {scene.name}; it has: "
                         + ", ".join(sorted({_label(o.cls) for o in scene.objects})))
    cls = {o.id: o.cls for o in scene.objects}
    found = _related(scene_graph(scene).relations, relation, targets)
    return WhatAnswer(relation, target_cls, [(i, cls[i]) for i in found], f"scene {scene.name}")


def _latest_visit(kb: Any, relation: str, target_cls: str, targets: list[str],
                  cls: dict[str, str]) -> WhatAnswer | None:
    """The relation observations of the target's latest observed visit (one episode)."""
    if not targets:
        return None
    from srp_kb.kb import terms as T

    gop_rel = {"on": "On", "in": "In", "near": "Proximity"}[relation]
    values = " ".join(f"<{T.object_iri(t)}>" for t in targets)
    q = (T.sparql_prefixes()
         + "SELECT ?s ?rel ?t ?v WHERE { VALUES ?o { " + values + " } "
         "?x srp:objectObject ?o ; srp:subjectObject ?s ; srp:relation ?rel ; "
         "sosa:phenomenonTime ?t ; prov:wasGeneratedBy ?v . }")
    rows = kb.query(q).rows
    if not rows:
        return None
    obs = [(str(r["s"]), str(r["rel"]), T.parse_time(str(r["t"])), str(r["v"])) for r in rows]
    _, _, when, visit = max(obs, key=lambda o: o[2])
    prefix = f"{T.KB_IRI}object/"
    found = sorted({T.from_iri(s, prefix) for s, rel, _, v in obs
                    if v == visit and rel == T.relation_iri(gop_rel) and s.startswith(prefix)} - set(targets))
    name = T.from_iri(visit, f"{T.KB_IRI}visit/") if visit.startswith(f"{T.KB_IRI}visit/") else visit
    return WhatAnswer(relation, target_cls, [(i, cls.get(i, "")) for i in found],
                      f"visit {name}", when)
