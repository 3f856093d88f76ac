"""The ontology (srp.ttl, commonsense.ttl), its DefinedNamespace and the catalog read from it."""

from __future__ import annotations

import math

import pytest
import rdflib
from rdflib import RDF

from srp_kb.errors import UnknownNameError
from srp_kb.paths import ontology_dir, scenes_dir
from srp_kb.scene import load_scene
from srp_kb.scene.catalog import (
    CONTAINER_CLASSES,
    GOP_RELATIONS,
    INVERSE,
    get_catalog,
    load_commonsense,
    relation_valid,
)
from srp_kb.scene.geometry import part_boxes
from srp_kb.vocab import SRP

NS = str(SRP)
REQUIRED = ["Tray", "Plate", "Cup", "Mug", "Bowl", "Fork", "Knife", "Spoon", "Coke", "Sprite", "Pringles", "CrackerBox", "Popcorn", "Milk", "Shampoo", "Loofah", "Cereal", "CoffeeMachine", "Laptop", "DVD", "TVRemote", "Table", "CoffeeTable", "Counter", "Cabinet", "Shelf", "Sink", "Fridge", "Sofa", "Bed", "Desk", "TV", "Box", "Basket", "Drawer"]
ROOMS = ["Kitchen", "LivingRoom", "Bedroom", "Bathroom", "Office", "Lounge", "ConferenceRoom"]
KB_TERMS = ["ObjectInstance", "RelationObservation", "Visit", "Task", "GoalRelation", "ClassBelief", "classBelief", "class", "p", "pose", "size", "inRoom", "subjectObject", "objectObject", "relation", "visit", "source", "likelihood", "goal", "goalRelation", "subjectClass", "objectClass", "sceneName", "perception", "frequency", "objectId"]


@pytest.fixture(scope="module")
def ttl() -> rdflib.Graph:
    return rdflib.Graph().parse(ontology_dir() / "srp.ttl", format="turtle")


def _namespace_terms() -> set[str]:
    terms = {k for k in SRP.__annotations__ if not k.startswith("_")}
    return terms | set(SRP._extras)


def test_defined_namespace_equals_turtle_both_ways(ttl: rdflib.Graph) -> None:
    in_ttl = {str(t)[len(NS):] for t in set(ttl.subjects()) | set(ttl.objects())
              if isinstance(t, rdflib.URIRef) and str(t).startswith(NS)}
    in_py = _namespace_terms()
    assert in_ttl - in_py == set(), "terms of srp.ttl missing from srp_kb.vocab.SRP"
    assert in_py - in_ttl == set(), "terms of srp_kb.vocab.SRP missing from srp.ttl"
    for term in in_py:  # every term is declared (has a type), not only used
        assert (SRP[term], RDF.type, None) in ttl, term
    with pytest.raises(AttributeError):
        _ = SRP.Cokee


def test_required_classes_rooms_and_kb_vocabulary() -> None:
    cat = get_catalog()
    for name in REQUIRED:
        info = cat.get(name)
        assert not info.is_room and all(s > 0 for s in info.size), name
    for name in ROOMS:
        assert cat.get(name).is_room
    assert set(ROOMS) <= set(cat.room_classes)
    assert set(REQUIRED) <= set(cat.object_classes)
    assert cat.object_classes == sorted(cat.object_classes)
    for term in KB_TERMS:
        assert SRP[term] is not None
    with pytest.raises(UnknownNameError, match="did you mean 'Coke'"):
        cat.get("Cokee")


def test_roles_categories_and_semantics() -> None:
    cat = get_catalog()
    containers = {n for n, c in cat.classes.items() if c.role == "container"}
    assert containers == set(CONTAINER_CLASSES)
    for name in ("Table", "CoffeeTable", "Tray", "Counter", "Shelf", "Desk", "Sofa", "Bed"):
        assert cat.is_surface(name)
    assert cat.get("Coke").categories[:2] == ("Drink", "Food")
    assert "Tableware" in cat.get("Spoon").categories
    assert "Furniture" in cat.get("Counter").categories and cat.get("Counter").is_landmark
    assert "Electronics" in cat.get("TVRemote").categories
    assert not cat.get("Coke").is_landmark
    assert cat.get("Coke").symmetry == "z" and cat.get("Laptop").symmetry is None
    assert cat.get("Sofa").detection_range == 5.0 and cat.get("Table").detection_range == 4.0
    assert cat.get("Cup").detection_range == 2.5
    assert cat.get("Counter").mu > 100 * cat.get("Coke").mu  # furniture persists far longer
    assert cat.get("Coke").size == (0.066, 0.066, 0.122)
    assert cat.get("Table").size == (1.2, 0.8, 0.74)


@pytest.mark.parametrize("word,cls", [
    ("coke", "Coke"), ("coke can", "Coke"), ("Coca-Cola", "Coke"), ("can of coke", "Coke"),
    ("remote", "TVRemote"), ("tv remote", "TVRemote"), ("remote control", "TVRemote"),
    ("coffee machine", "CoffeeMachine"), ("coffee maker", "CoffeeMachine"),
    ("cracker box", "CrackerBox"), ("crackers", "CrackerBox"), ("living room", "LivingRoom"),
])
def test_labels_people_say(word: str, cls: str) -> None:
    assert get_catalog().classes_for_word(word) == [cls]


def test_gop_relations_and_inverses(ttl: rdflib.Graph) -> None:
    for rel in GOP_RELATIONS:
        assert (SRP[rel], RDF.type, SRP.SpatialRelation) in ttl
        assert (SRP[rel], SRP.inverse, SRP[INVERSE[rel]]) in ttl
        assert INVERSE[INVERSE[rel]] == rel


def test_movable_tabletop_classes_fit_the_gripper() -> None:
    cat = get_catalog()
    for name in ("Plate", "Cup", "Mug", "Bowl", "Fork", "Knife", "Spoon", "Coke", "Sprite",
                 "Pringles", "CrackerBox", "Popcorn", "Milk", "Cereal", "Shampoo", "Loofah",
                 "TVRemote"):
        info = cat.get(name)
        assert info.graspable and min(info.size[:2]) <= 0.095, name
    assert not cat.get("Tray").graspable and not cat.get("Table").graspable


@pytest.mark.parametrize("name", sorted(n for n, c in get_catalog().classes.items()
                                        if not c.is_room and n != "Floor"))
def test_shape_parts_fill_the_bounding_box(name: str) -> None:
    cat = get_catalog()
    info = cat.get(name)
    parts = cat.shape_parts(name)
    assert parts and all(p.kind in ("box", "cylinder") for p in parts)
    pose = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    lo = [math.inf] * 3
    hi = [-math.inf] * 3
    for centre, axes, half in part_boxes(pose, parts):
        corners = [centre + axes @ (s * half) for s in
                   ([x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1))]
        for c in corners:
            lo = [min(a, b) for a, b in zip(lo, c, strict=True)]
            hi = [max(a, b) for a, b in zip(hi, c, strict=True)]
    sx, sy, sz = info.size
    tol = 2e-3
    assert lo[0] >= -sx / 2 - tol and hi[0] <= sx / 2 + tol, name
    assert lo[1] >= -sy / 2 - tol and hi[1] <= sy / 2 + tol, name
    assert lo[2] >= -tol and hi[2] <= sz + tol, name
    assert hi[2] >= sz - tol and lo[2] <= tol, name  # the parts reach top and bottom


def test_commonsense_invalid_zero_valid_positive_and_normalised() -> None:
    cat = get_catalog()
    assert cat.commonsense("Coke", "In", "Table") == 0.0  # a table is no container
    assert cat.commonsense("Laptop", "On", "Kitchen") == 0.0  # 5.4.2's example
    assert cat.commonsense("Table", "On", "Coke") == 0.0
    assert cat.commonsense("Coke", "In", "Box") > cat.commonsense("Coke", "On", "Box")
    assert cat.commonsense("Coke", "In", "Box") == cat.commonsense("Box", "Contain", "Coke")
    assert cat.commonsense("CoffeeMachine", "On", "Counter") > 0.5
    assert cat.commonsense("Pringles", "In", "Cabinet") > cat.commonsense("Pringles", "On", "Table")
    table = load_commonsense(ontology_dir() / "commonsense.ttl")
    pairs: dict[tuple[str, str], float] = {}
    for (ci, rel, cj), f in table.items():
        assert 0.0 <= f <= 1.0
        assert (f == 0.0) or relation_valid(cat, ci, rel, cj), (ci, rel, cj)
        if ci != cj:
            pairs[(ci, cj)] = pairs.get((ci, cj), 0.0) + f
    assert pairs and all(abs(s - 1.0) < 2e-3 for s in pairs.values())
    text = (ontology_dir() / "commonsense.ttl").read_text()
    assert "dcterms:source" in text and "Hand-estimated" in text


def test_commonsense_covers_every_pair_of_the_shipped_scenes() -> None:
    table = load_commonsense(ontology_dir() / "commonsense.ttl")
    covered = {(a, b) for a, _r, b in table} | {(b, a) for a, _r, b in table}
    for path in sorted(scenes_dir().rglob("*.yaml")):
        scene = load_scene(path)
        names = sorted({o.cls for o in scene.objects} | {r.cls for r in scene.rooms})
        for a in names:
            for b in names:
                assert (a, b) in covered, (path.name, a, b)
