"""Regenerate ontology/commonsense.ttl: F_CS(class_i, relation, class_j) of GOP (5.4.2).

Run from the checkout: ``.venv/bin/python ontology/build_commonsense.py``.

How the numbers are made: the seed counted image-search hits ("cup on the table" over
"on the table"); without network access we use hand-estimated household co-occurrence
scores on a 0-10 scale (``SCORES`` below: how often one sees that relation between the
two kinds of thing in homes and offices), with defaults for every other valid expression
(On/In 0.5, Proximity 0.5, Disjoint 2). Invalid expressions (``relation_valid``: In a
non-container, On a room, furniture on a cup, ...) are 0, as 5.4.2 prescribes. For each
class pair the six relations are then normalised to sum to 1. Stored once per unordered
pair (i <= j); F_CS(j, inverse(r), i) = F_CS(i, r, j).

Pairs: every pair of classes that share a shipped scene (rooms and the Floor of building
scenes included) and every search target against every landmark, container, surface
and room class.
"""

from __future__ import annotations

import sys
from itertools import combinations_with_replacement
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from srp_kb.scene.catalog import INVERSE, Catalog, read_catalog, relation_valid  # noqa: E402
from srp_kb.scene.loader import load_scene  # noqa: E402

DEFAULT = {"On": 0.5, "In": 0.5, "Proximity": 0.5, "Disjoint": 2.0}
TARGETS = ("CoffeeMachine", "Laptop", "Cup", "Pringles", "Popcorn", "Coke", "Sprite", "DVD",
           "TVRemote", "Mug", "Milk", "Cereal", "CrackerBox")
FURNITURE = ("Table", "CoffeeTable", "Desk", "Counter", "Shelf", "Cabinet", "Sink", "Fridge",
             "Sofa", "Bed", "Drawer", "TV")


def _scores() -> dict[tuple[str, str, str], float]:
    s: dict[tuple[str, str, str], float] = {}

    def put(ci: str, rel: str, **targets: float) -> None:
        for cj, v in targets.items():
            s[(ci, rel, cj)] = v

    for drink in ("Coke", "Sprite"):
        put(drink, "In", Box=8, Fridge=6, Basket=2, Cabinet=2, Lounge=6, Kitchen=5,
            ConferenceRoom=3, LivingRoom=4, Office=2)
        put(drink, "On", Table=5, Counter=3, CoffeeTable=4, Tray=4, Desk=2, Shelf=2)
    put("Coke", "Proximity", Sprite=7, Pringles=3, Popcorn=3)
    put("Pringles", "In", Cabinet=8, Basket=3, Box=3, Lounge=5, Kitchen=5, LivingRoom=3)
    put("Pringles", "On", Table=3, Counter=3, Shelf=4, Tray=3, CoffeeTable=3)
    put("Popcorn", "On", Table=6, Counter=3, CoffeeTable=4, Shelf=3, Tray=3)
    put("Popcorn", "In", Cabinet=4, Box=3, Lounge=6, Kitchen=5, LivingRoom=4)
    put("Popcorn", "Proximity", Pringles=4, Sprite=3)
    put("CrackerBox", "In", Cabinet=6, Kitchen=6, Lounge=4)
    put("CrackerBox", "On", Shelf=5, Table=3, Counter=3)
    put("Cereal", "In", Cabinet=6, Kitchen=8)
    put("Cereal", "On", Shelf=4, Table=4, Counter=4, Tray=4)
    put("Cereal", "Proximity", Bowl=5, Milk=6)
    put("Milk", "In", Fridge=9, Kitchen=8)
    put("Milk", "On", Table=3, Counter=3, Tray=4)
    put("Milk", "Proximity", Bowl=3)
    for ware in ("Cup", "Mug"):
        put(ware, "On", Table=6, Counter=5, CoffeeTable=5, Desk=4, Plate=5, Tray=5, Shelf=3)
        put(ware, "In", Sink=4, Cabinet=4, Kitchen=6, LivingRoom=3, Office=3, Lounge=5,
            ConferenceRoom=3, Bedroom=1)
        put(ware, "Proximity", Plate=5, CoffeeMachine=4, Laptop=2)
    put("Plate", "On", Table=6, Tray=6, Counter=4)
    put("Plate", "In", Sink=4, Cabinet=5, Kitchen=7)
    put("Plate", "Proximity", Cup=5, Bowl=4)
    put("Bowl", "On", Table=6, Tray=5, Counter=4)
    put("Bowl", "In", Sink=4, Cabinet=5, Kitchen=7)
    for tool in ("Fork", "Knife", "Spoon"):
        put(tool, "In", Drawer=7, Sink=3, Kitchen=7)
        put(tool, "On", Table=4, Tray=4, Plate=3, Counter=3)
        put(tool, "Proximity", Plate=6)
    put("Spoon", "In", Bowl=5, Mug=5, Cup=0)
    put("Spoon", "Proximity", Mug=4, Cup=4, Bowl=4)
    put("Fork", "Proximity", Knife=5)
    put("Tray", "On", Table=6, Counter=5, CoffeeTable=4)
    put("CoffeeMachine", "On", Counter=9, Table=3, Shelf=1)
    put("CoffeeMachine", "Proximity", Sink=4, Fridge=3)
    put("CoffeeMachine", "In", Kitchen=9, Office=2, LivingRoom=1, Lounge=4)
    put("Laptop", "On", Desk=8, CoffeeTable=5, Table=5, Bed=3, Sofa=3, Counter=1)
    put("Laptop", "In", Office=8, LivingRoom=4, Bedroom=3, ConferenceRoom=5, Kitchen=1)
    put("DVD", "On", Counter=4, Shelf=5, CoffeeTable=4, Table=3)
    put("DVD", "In", ConferenceRoom=5, LivingRoom=5, Lounge=3, Cabinet=3)
    put("DVD", "Proximity", TV=6)
    put("TVRemote", "On", Table=5, CoffeeTable=7, Sofa=5, Counter=3, Desk=2)
    put("TVRemote", "In", LivingRoom=8, Lounge=6, ConferenceRoom=4, Bedroom=3)
    put("TVRemote", "Proximity", TV=6, Sofa=5)
    put("TV", "On", Cabinet=4, Shelf=2)
    put("TV", "In", LivingRoom=8, Lounge=4, Bedroom=3, ConferenceRoom=4)
    for box in ("Box", "Basket"):
        put(box, "On", Table=5, Counter=5, Floor=5, Shelf=4)
        put(box, "In", Lounge=4, Kitchen=4, Office=3)
    for furn in FURNITURE:
        put(furn, "On", Floor=9)
    put("Counter", "In", Kitchen=9, Lounge=6, ConferenceRoom=5, Office=1)
    put("Sink", "In", Kitchen=8, Bathroom=8, Lounge=5)
    put("Cabinet", "In", Kitchen=7, Lounge=5, Office=3, Bathroom=4)
    put("Fridge", "In", Kitchen=9, Lounge=4)
    put("Table", "In", Kitchen=6, LivingRoom=4, Lounge=7, ConferenceRoom=7)
    put("CoffeeTable", "In", LivingRoom=9, Lounge=5)
    put("Sofa", "In", LivingRoom=9, Lounge=6)
    put("Bed", "In", Bedroom=10)
    put("Desk", "In", Office=9, Bedroom=4)
    put("Shelf", "In", LivingRoom=5, Office=5)
    put("Drawer", "In", Kitchen=6, Bedroom=5, Office=5)
    put("Sink", "Proximity", Counter=8)
    put("Fridge", "Proximity", Counter=6)
    put("CoffeeTable", "Proximity", Sofa=8)
    put("Counter", "Proximity", Table=3, Cabinet=5)
    put("Sofa", "Proximity", TV=5)
    put("Desk", "Proximity", Shelf=3)
    put("Shampoo", "In", Bathroom=9, Basket=4)
    put("Shampoo", "On", Shelf=5, Counter=3)
    put("Shampoo", "Proximity", Loofah=6)
    put("Loofah", "In", Bathroom=9, Basket=5)
    return s


def frequencies(catalog: Catalog, a: str, b: str, scores: dict[tuple[str, str, str], float]) -> dict[str, float]:
    """The six normalised F_CS values of the ordered pair (a, b)."""

    def score(ci: str, rel: str, cj: str) -> float:
        return scores.get((ci, rel, cj), DEFAULT[rel])

    raw = {
        "In": score(a, "In", b), "On": score(a, "On", b),
        "Contain": score(b, "In", a), "Support": score(b, "On", a),
        "Proximity": max(score(a, "Proximity", b), score(b, "Proximity", a)),
        "Disjoint": DEFAULT["Disjoint"],
    }
    for rel in raw:
        if not relation_valid(catalog, a, rel, b):
            raw[rel] = 0.0
    total = sum(raw.values())
    return {rel: v / total for rel, v in raw.items()}


def class_pairs(catalog: Catalog) -> list[tuple[str, str]]:
    pairs: set[tuple[str, str]] = set()
    for path in sorted((ROOT / "scenes").rglob("*.yaml")):
        scene = load_scene(path, catalog)
        names = {o.cls for o in scene.objects} | {r.cls for r in scene.rooms}
        if scene.kind == "building":
            names.add("Floor")
        pairs.update(combinations_with_replacement(sorted(names), 2))
    anchors = [n for n, c in catalog.classes.items()
               if c.is_room or c.is_landmark or c.role in ("container", "surface")]
    for t in TARGETS:
        for anchor in anchors:
            pairs.add(tuple(sorted((t, anchor))))  # type: ignore[arg-type]
    return sorted(pairs)


def main() -> None:
    catalog = read_catalog(ROOT / "ontology" / "srp.ttl")
    scores = _scores()
    for ci, _rel, cj in scores:
        catalog.get(ci)
        catalog.get(cj)
    lines = [
        "@prefix srp: <https://srp.dev/ontology#> .",
        "@prefix dcterms: <http://purl.org/dc/terms/> .",
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .",
        "",
        "# F_CS(class_i, relation, class_j): common-sense frequencies of GOP (seed 5.4.2).",
        "# Generated by ontology/build_commonsense.py; do not edit by hand.",
        "",
        "<https://srp.dev/ontology/commonsense> rdfs:label \"srp common-sense spatial relation frequencies\" ;",
        "    dcterms:source \"Hand-estimated household co-occurrence scores (0-10) per class pair and "
        "relation, defaults for other valid expressions, invalid expressions set to 0 (5.4.2), "
        "normalised per pair over In, On, Contain, Support, Proximity, Disjoint. "
        "See ontology/build_commonsense.py.\" .",
        "",
    ]
    n = 0
    for a, b in class_pairs(catalog):
        freq = frequencies(catalog, a, b, scores)
        for rel, v in freq.items():
            if a == b and rel in ("Contain", "Support"):
                continue  # same class: Contain(a, a) is In(a, a) read backwards
            lines.append(f"[] a srp:CommonsenseFrequency ; srp:subjectClass srp:{a} ; "
                         f"srp:relation srp:{rel} ; srp:objectClass srp:{b} ; srp:frequency {v:.4f} .")
            n += 1
    assert set(INVERSE) == {"In", "On", "Contain", "Support", "Proximity", "Disjoint"}
    (ROOT / "ontology" / "commonsense.ttl").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {n} frequencies")  # a build script, run by hand


if __name__ == "__main__":
    main()
