"""The srp ontology vocabulary as an rdflib ``DefinedNamespace``.

Every term of ``ontology/srp.ttl`` is listed here and nothing else (``_fail = True``: a
misspelt term such as ``SRP.Cokee`` raises ``AttributeError``). tests/test_ontology.py
checks the class and the Turtle file agree both ways.
"""

from __future__ import annotations

from rdflib.namespace import DefinedNamespace, Namespace
from rdflib.term import URIRef


class SRP(DefinedNamespace):
    """``https://srp.dev/ontology#`` (prefix ``srp:``)."""

    _NS = Namespace("https://srp.dev/ontology#")
    _fail = True
    _extras = ["class"]  # a Python keyword: use SRP["class"]

    # classes: object classes, categories, rooms, KB record types
    Appliance: URIRef
    Basket: URIRef
    Bathroom: URIRef
    Bed: URIRef
    Bedroom: URIRef
    Bowl: URIRef
    Box: URIRef
    Cabinet: URIRef
    Cereal: URIRef
    ClassBelief: URIRef
    CoffeeMachine: URIRef
    CoffeeTable: URIRef
    Coke: URIRef
    CommonsenseFrequency: URIRef
    ConferenceRoom: URIRef
    Container: URIRef
    Corridor: URIRef
    Counter: URIRef
    CrackerBox: URIRef
    Cup: URIRef
    DVD: URIRef
    Desk: URIRef
    Drawer: URIRef
    Drink: URIRef
    Electronics: URIRef
    Floor: URIRef
    Food: URIRef
    Fork: URIRef
    Fridge: URIRef
    Furniture: URIRef
    GoalRelation: URIRef
    Kitchen: URIRef
    Knife: URIRef
    Landmark: URIRef
    Laptop: URIRef
    LivingRoom: URIRef
    Loofah: URIRef
    Lounge: URIRef
    Media: URIRef
    Milk: URIRef
    Mug: URIRef
    ObjectInstance: URIRef
    Office: URIRef
    PhysicalObject: URIRef
    Plate: URIRef
    Popcorn: URIRef
    Pringles: URIRef
    RelationObservation: URIRef
    Room: URIRef
    SceneRelation: URIRef
    Shampoo: URIRef
    Shelf: URIRef
    Sink: URIRef
    Snack: URIRef
    Sofa: URIRef
    SpatialRelation: URIRef
    Spoon: URIRef
    Sprite: URIRef
    Storage: URIRef
    Surface: URIRef
    TV: URIRef
    TVRemote: URIRef
    Table: URIRef
    Tableware: URIRef
    Task: URIRef
    Toiletry: URIRef
    Tray: URIRef
    Utensil: URIRef
    Visit: URIRef

    # the six GOP spatial relations (individuals of SpatialRelation)
    Contain: URIRef
    Disjoint: URIRef
    In: URIRef
    On: URIRef
    Proximity: URIRef
    Support: URIRef

    # properties
    classBelief: URIRef
    defaultSize: URIRef
    frequency: URIRef
    goal: URIRef
    goalRelation: URIRef
    inRoom: URIRef
    inverse: URIRef
    landmark: URIRef
    likelihood: URIRef
    mass: URIRef
    objectClass: URIRef
    objectId: URIRef
    objectObject: URIRef
    p: URIRef
    pair: URIRef  # the ordered (subject, object) pair node of an observation (KB index key)
    perception: URIRef
    persistence: URIRef
    pose: URIRef
    relation: URIRef
    role: URIRef
    sceneName: URIRef
    shape: URIRef
    size: URIRef
    sizeClass: URIRef
    source: URIRef
    subjectClass: URIRef
    subjectObject: URIRef
    symmetry: URIRef
    visit: URIRef


SRP_NS = "https://srp.dev/ontology#"
