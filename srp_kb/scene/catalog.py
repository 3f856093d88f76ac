"""The object catalog: every class of ``ontology/srp.ttl`` with its geometry and semantics.

Read once from the ontology (``get_catalog()`` is cached). For each class: the default
bounding box, the primitive shape, the role (``container`` | ``surface`` | ``object``,
CONTRACT section 2), the size class for the detection range of 5.6.1 (large 5 m, mid
4 m, small 2.5 m), its categories (rdfs:subClassOf ancestors, nearest first), SKOS labels,
the CT-Map persistence constant mu of eq. 4.3, mass and symmetry.

Roles. Containers are exactly Bowl, Box, Mug, Cabinet, Sink, Basket, Drawer and Fridge.
Surfaces (things are put ``on`` them): Table, CoffeeTable, Desk, Counter, Shelf, Tray,
Plate, Sofa, Bed and Floor. Every other class is an ``object``; objects may still carry
others (a cup on a laptop is ``on``).

Shapes (exact numbers in :mod:`srp_kb.scene.shapes`, which builds them). Every part is a
box or a z-axis cylinder in the object frame (bottom-face centre, z up); there is no
sphere: round things such as the loofah are cylinders.

- ``box``: one box; ``cylinder``: one cylinder of radius min(sx, sy)/2.
- ``tray``: base 0.008 thick + four rims 0.01 thick up to sz (inner floor 0.008).
- ``open_box`` (Box, Basket, Drawer): base and four walls 0.01 thick, open top.
- ``bowl``: base disk 0.004 thick + 12 box staves 0.004 thick on the rim circle.
- ``mug``: a bowl-like body of diameter sy at the -x end + a handle box to +x.
- ``cabinet`` (Cabinet, Fridge): open at +x; bottom, top, back, sides and one mid shelf,
  0.02 thick.
- ``sink``: a base block up to sz - 0.2 and a basin of four 0.02 walls above it.
- ``table`` (Table, CoffeeTable, Desk): top slab 0.04 + four 0.05 legs inset 0.03.
- ``sofa``: seat box up to 0.45 + back box 0.2 deep on the -y edge (faces +y).
- ``shelf`` (Shelf): open-front bookcase facing +y: back and side panels 0.02 thick and
  boards at known heights (bottom, top, and about every 0.34 m between), each a support
  surface.

:func:`shape_parts` / :meth:`Catalog.shape_parts` give the parts of a class at a size, the
same for pybullet bodies and for the DIGEST depth renderer.

Graspable: every movable tabletop class is at most 0.095 m across along one horizontal
axis so that the Fetch gripper (0.10 m opening) closes on it; plates are therefore
0.20 x 0.09 m sandwich plates, bowls 0.095 m dessert bowls and spoons 0.075 m coffee
spoons (they fit in the bowl). ``ClassInfo.graspable`` says so.

Common sense. :meth:`Catalog.commonsense` is F_CS of GOP (5.4.2) read from
``ontology/commonsense.ttl``: a stored value, else the inverse relation's stored value for
the swapped pair, else a small default for a valid expression and 0 for an invalid one
(:func:`relation_valid`, e.g. In(x, Table) = 0 since a table is no container).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from srp_kb.errors import UnknownNameError
from srp_kb.paths import ontology_dir
from srp_kb.scene.shapes import (
    Part,
    SupportArea,
    SupportSurface,
    parts_for_shape,
    support_area,
    support_surfaces,
)

GOP_RELATIONS = ("In", "On", "Contain", "Support", "Proximity", "Disjoint")
INVERSE = {"In": "Contain", "Contain": "In", "On": "Support", "Support": "On",
           "Proximity": "Proximity", "Disjoint": "Disjoint"}
CONTAINER_CLASSES = frozenset({"Bowl", "Box", "Mug", "Cabinet", "Sink", "Basket", "Drawer", "Fridge"})
DETECTION_RANGE = {"large": 5.0, "mid": 4.0, "small": 2.5}
GRIPPER_OPENING = 0.10
DEFAULT_COMMONSENSE = 0.02
SRP = "https://srp.dev/ontology#"
_SKOS = "http://www.w3.org/2004/02/skos/core#"
_RDFS_SUB = "http://www.w3.org/2000/01/rdf-schema#subClassOf"


@dataclass(frozen=True)
class ClassInfo:
    """One ontology class as the rest of srp sees it (docs/internals.md, "Catalog")."""

    name: str
    size: tuple[float, float, float]
    shape: str
    role: str
    size_class: str
    categories: tuple[str, ...]
    labels: tuple[str, ...]
    mu: float
    is_room: bool
    is_landmark: bool
    symmetry: str | None
    mass: float
    parents: tuple[str, ...] = field(default=())

    @property
    def detection_range(self) -> float:
        """Effective observation range in metres (5.6.1)."""
        return DETECTION_RANGE.get(self.size_class, 2.5)

    @property
    def graspable(self) -> bool:
        """Fits the Fetch gripper along one horizontal axis (and is not furniture/a room)."""
        if self.is_room or self.is_landmark:
            return False
        return min(self.size[0], self.size[1]) < GRIPPER_OPENING


def _literal_text(term: object) -> str:
    return str(term)


class Catalog:
    """All classes of the ontology; F_CS from commonsense.ttl (loaded on first use)."""

    def __init__(self, classes: dict[str, ClassInfo], commonsense_path: Path | None = None) -> None:
        self.classes = classes
        self.room_classes = sorted(n for n, c in classes.items() if c.is_room)
        self.object_classes = sorted(
            n for n, c in classes.items() if not c.is_room and n != "Floor"
        )
        self._commonsense_path = commonsense_path
        self._cs: dict[tuple[str, str, str], float] | None = None
        self._by_label: dict[str, list[str]] = {}
        for name, info in classes.items():
            for label in info.labels:
                self._by_label.setdefault(label, []).append(name)

    def get(self, name: str) -> ClassInfo:
        """The class ``name``; :class:`UnknownNameError` with the nearest names otherwise."""
        info = self.classes.get(name)
        if info is None:
            raise UnknownNameError("class", name, self.classes)
        return info

    def __contains__(self, name: object) -> bool:
        return name in self.classes

    def is_container(self, name: str) -> bool:
        return self.get(name).role == "container"

    def is_surface(self, name: str) -> bool:
        return self.get(name).role == "surface"

    def classes_for_word(self, word: str) -> list[str]:
        """Classes one of whose labels is exactly ``word`` (case and outer spaces ignored)."""
        return sorted(self._by_label.get(" ".join(word.lower().split()), []))

    def shape_parts(self, name: str, size: tuple[float, float, float] | None = None) -> list[Part]:
        """The primitive parts of class ``name`` at ``size`` (default size if None)."""
        info = self.get(name)
        return parts_for_shape(info.shape, size or info.size)

    def support_surfaces(self, name: str, size: tuple[float, float, float] | None = None) -> list[SupportSurface]:
        """The support model of class ``name`` at ``size`` (:func:`srp_kb.scene.shapes.support_surfaces`)."""
        info = self.get(name)
        return support_surfaces(info.shape, size or info.size)

    def support_area(self, name: str, size: tuple[float, float, float] | None, relation: str) -> SupportArea:
        """Where ``on:``/``in:`` puts an object on/in an instance of ``name`` (object frame)."""
        info = self.get(name)
        return support_area(info.shape, size or info.size, relation)

    # ------------------------------------------------------------------ common sense
    def _load_commonsense(self) -> dict[tuple[str, str, str], float]:
        if self._cs is None:
            self._cs = load_commonsense(self._commonsense_path) if self._commonsense_path else {}
        return self._cs

    def commonsense(self, ci: str, rel: str, cj: str) -> float:
        """F_CS(R_ij = rel) of GOP (5.4.2) for classes ``ci`` and ``cj``."""
        if rel not in INVERSE:
            raise UnknownNameError("relation", rel, GOP_RELATIONS)
        self.get(ci)
        self.get(cj)
        table = self._load_commonsense()
        value = table.get((ci, rel, cj))
        if value is None:
            value = table.get((cj, INVERSE[rel], ci))
        if value is None:
            return DEFAULT_COMMONSENSE if relation_valid(self, ci, rel, cj) else 0.0
        return value


def relation_valid(catalog: Catalog, ci: str, rel: str, cj: str) -> bool:
    """Whether ``rel(ci, cj)`` is a valid expression (invalid ones get F_CS = 0, 5.4.2).

    Rooms only contain things (In(x, Room), Contain(Room, x)); Floor only supports; In
    needs a container (or a room) big enough for the subject (sorted dimensions fit);
    furniture rests only on the floor; On needs the subject's footprint at most 1.5 times
    the supporter's; Proximity holds between any two non-room objects; Disjoint always.
    """
    if rel == "Disjoint":
        return True
    if rel == "Contain":
        return relation_valid(catalog, cj, "In", ci)
    if rel == "Support":
        return relation_valid(catalog, cj, "On", ci)
    a, b = catalog.get(ci), catalog.get(cj)
    if rel == "Proximity":
        return not a.is_room and not b.is_room and "Floor" not in (ci, cj)
    if a.is_room or ci == "Floor":
        return False
    if rel == "In":
        if b.is_room:
            return True
        if b.role != "container" or a.is_landmark:
            return False
        return all(x <= y for x, y in zip(sorted(a.size), sorted(b.size), strict=True))
    if rel == "On":
        if b.is_room:
            return False
        if cj == "Floor":
            return True
        if "Furniture" in a.categories:
            return False
        return a.size[0] * a.size[1] <= 1.5 * b.size[0] * b.size[1]
    raise UnknownNameError("relation", rel, GOP_RELATIONS)


def load_commonsense(path: Path) -> dict[tuple[str, str, str], float]:
    """Read the reified F_CS nodes of ``commonsense.ttl`` into ``{(ci, rel, cj): freq}``."""
    import pyoxigraph

    if not path.is_file():
        return {}
    nodes: dict[str, dict[str, str]] = {}
    keys = {SRP + "subjectClass": "s", SRP + "relation": "r", SRP + "objectClass": "o",
            SRP + "frequency": "f"}
    with path.open("rb") as fh:
        for quad in pyoxigraph.parse(fh, format=pyoxigraph.RdfFormat.TURTLE):
            key = keys.get(quad.predicate.value)
            if key:
                nodes.setdefault(str(quad.subject), {})[key] = quad.object.value
    table: dict[tuple[str, str, str], float] = {}
    n = len(SRP)
    for node in nodes.values():
        if len(node) == 4:
            table[(node["s"][n:], node["r"][n:], node["o"][n:])] = float(node["f"])
    return table


def _ancestors(name: str, parents: dict[str, list[str]]) -> tuple[str, ...]:
    """rdfs:subClassOf ancestors of ``name``, breadth first (nearest first)."""
    seen: list[str] = []
    queue = deque(parents.get(name, []))
    while queue:
        p = queue.popleft()
        if p not in seen:
            seen.append(p)
            queue.extend(parents.get(p, []))
    return tuple(seen)


def read_catalog(srp_ttl: Path, commonsense_ttl: Path | None = None) -> Catalog:
    """Build a :class:`Catalog` from ``srp.ttl`` (and F_CS from ``commonsense_ttl``)."""
    import rdflib

    g = rdflib.Graph()
    g.parse(srp_ttl, format="turtle")
    ns = len(SRP)

    def local(term: object) -> str | None:
        text = str(term)
        return text[ns:] if text.startswith(SRP) else None

    parents: dict[str, list[str]] = {}
    for s, o in g.subject_objects(rdflib.URIRef(_RDFS_SUB)):
        ls, lo = local(s), local(o)
        if ls and lo:
            parents.setdefault(ls, []).append(lo)
    for plist in parents.values():
        plist.sort()

    def value(subject: rdflib.URIRef, prop: str) -> str | None:
        v = g.value(subject, rdflib.URIRef(SRP + prop))
        return None if v is None else str(v)

    classes: dict[str, ClassInfo] = {}
    candidates = {local(s) for s in g.subjects(rdflib.RDF.type, rdflib.OWL.Class)}
    for name in sorted(c for c in candidates if c):
        uri = rdflib.URIRef(SRP + name)
        cats = _ancestors(name, parents)
        is_room = "Room" in cats
        size_text = value(uri, "defaultSize")
        if size_text is None and not is_room:
            continue  # a category or a KB record type, not a concrete class
        pref = [str(v).lower() for v in g.objects(uri, rdflib.URIRef(_SKOS + "prefLabel"))]
        alts = sorted(str(v).lower() for v in g.objects(uri, rdflib.URIRef(_SKOS + "altLabel")))
        size = tuple(float(x) for x in size_text.split()) if size_text else (0.0, 0.0, 0.0)
        classes[name] = ClassInfo(
            name=name,
            size=(size[0], size[1], size[2]),
            shape=value(uri, "shape") or "box",
            role=value(uri, "role") or ("object" if not is_room else "room"),
            size_class=value(uri, "sizeClass") or "large",
            categories=cats,
            labels=tuple(dict.fromkeys(pref + alts)),
            mu=float(value(uri, "persistence") or math.inf),
            is_room=is_room,
            is_landmark=(value(uri, "landmark") or "false").lower() == "true",
            symmetry=value(uri, "symmetry"),
            mass=float(value(uri, "mass") or 0.0),
            parents=tuple(parents.get(name, [])),
        )
    return Catalog(classes, commonsense_ttl)


@cache
def get_catalog() -> Catalog:
    """The catalog of the installed ontology (``ontology_dir()``), read once."""
    root = ontology_dir()
    return read_catalog(root / "srp.ttl", root / "commonsense.ttl")


def shape_parts(cls: str, size: tuple[float, float, float] | None = None) -> list[Part]:
    """The primitive parts of class ``cls`` at ``size`` (its default size if None)."""
    return get_catalog().shape_parts(cls, size)
