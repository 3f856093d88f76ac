"""Scene graphs to RDF (rdflib, SRP vocabulary) and back.

Layout, with ``B`` the instance base (default ``https://srp.dev/scene/<scene name>/``)::

    B  srp:sceneName "tray_goal_breakfast" .
    B:cup a srp:ObjectInstance ; srp:objectId "cup" ; srp:class srp:Cup ;
          srp:pose "x y z roll pitch yaw" ; srp:size "sx sy sz" ; srp:inRoom B:kitchen .
    [] a srp:SceneRelation ; srp:subjectObject B:cup ; srp:relation srp:On ;
       srp:objectObject B:plate .

Scene relations map to GOP relations: on -> srp:On, in -> srp:In, near -> srp:Proximity.
``floor`` is ``B:floor a srp:Floor``; rooms are ``B:<room id>`` with their ``srp:objectId``.
Numbers are written with ``repr`` so that a round trip is exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import networkx as nx
from rdflib import RDF, BNode, Graph, Literal, Namespace, URIRef

from srp_kb.errors import InputError
from srp_kb.scene.graph import FLOOR, ObjectState, SceneGraph
from srp_kb.vocab import SRP

TO_GOP = {"on": SRP.On, "in": SRP.In, "near": SRP.Proximity}
FROM_GOP = {v: k for k, v in TO_GOP.items()}


def _numbers(values: Sequence[float]) -> Literal:
    return Literal(" ".join(repr(float(v)) for v in values))


def scene_graph_to_rdf(graph: SceneGraph, objects: Sequence[ObjectState], scene_name: str,
                       base: str | None = None) -> Graph:
    """An rdflib Graph holding the objects and relations of ``graph`` (see module doc)."""
    ns = Namespace(base or f"https://srp.dev/scene/{scene_name}/")
    g = Graph()
    g.bind("srp", str(SRP))
    root = URIRef(str(ns))
    g.add((root, SRP.sceneName, Literal(scene_name)))
    for o in objects:
        node = ns[o.id]
        g.add((node, RDF.type, SRP.ObjectInstance))
        g.add((node, SRP.objectId, Literal(o.id)))
        g.add((node, SRP["class"], SRP[o.cls]))
        g.add((node, SRP.pose, _numbers(o.pose)))
        g.add((node, SRP.size, _numbers(o.size)))
        room = graph.rooms.get(o.id)
        if room is not None:
            g.add((node, SRP.inRoom, ns[room]))
            g.add((ns[room], SRP.objectId, Literal(room)))
    for rel, a, b in graph.relations:
        if b == FLOOR:
            g.add((ns[FLOOR], RDF.type, SRP.Floor))
            g.add((ns[FLOOR], SRP.objectId, Literal(FLOOR)))
        r = BNode()
        g.add((r, RDF.type, SRP.SceneRelation))
        g.add((r, SRP.subjectObject, ns[a]))
        g.add((r, SRP.relation, TO_GOP[rel]))
        g.add((r, SRP.objectObject, ns[b]))
    return g


def _floats(lit: object, n: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in str(lit).split())
    except ValueError:
        values = ()
    if len(values) != n:
        raise InputError(f"bad {what} literal {str(lit)!r} in RDF scene graph")
    return values


def scene_graph_from_rdf(g: Graph) -> tuple[str, list[ObjectState], SceneGraph]:
    """Read back what :func:`scene_graph_to_rdf` wrote: (scene name, objects, graph)."""
    names = [str(v) for v in g.objects(None, SRP.sceneName)]
    scene_name = names[0] if names else ""

    def oid(node: Any) -> str:
        value = g.value(node, SRP.objectId)
        if value is None:
            raise InputError(f"RDF node {node} has no srp:objectId")
        return str(value)

    objects: list[ObjectState] = []
    rooms: dict[str, str] = {}
    for node in g.subjects(RDF.type, SRP.ObjectInstance):
        cls_uri = g.value(node, SRP["class"])
        cls = str(cls_uri)[len(str(SRP)):] if cls_uri is not None else ""
        pose = _floats(g.value(node, SRP.pose), 6, "srp:pose")
        size = _floats(g.value(node, SRP.size), 3, "srp:size")
        ident = oid(node)
        objects.append(ObjectState(ident, cls, pose, size))  # type: ignore[arg-type]
        room = g.value(node, SRP.inRoom)
        if room is not None:
            rooms[ident] = oid(room)
    objects.sort(key=lambda o: o.id)
    relations: list[tuple[str, str, str]] = []
    for r in g.subjects(RDF.type, SRP.SceneRelation):
        rel = FROM_GOP.get(cast(URIRef, g.value(r, SRP.relation)))
        if rel is None:
            raise InputError(f"RDF scene relation {r} has no known srp:relation")
        relations.append((rel, oid(g.value(r, SRP.subjectObject)), oid(g.value(r, SRP.objectObject))))
    relations.sort()
    supporter: dict[str, str | None] = {o.id: None for o in objects}
    nxg = nx.DiGraph()
    for o in objects:
        nxg.add_node(o.id, cls=o.cls, pose=o.pose, size=o.size)
    for rel, a, b in relations:
        if rel != "near":
            supporter[a] = b
        if b == FLOOR and FLOOR not in nxg:
            nxg.add_node(FLOOR, cls="Floor")
        nxg.add_edge(a, b, relation=rel)
    supported = {b for b in supporter.values() if b is not None}
    clear = sorted(o.id for o in objects if o.id not in supported)
    return scene_name, objects, SceneGraph(graph=nxg, relations=relations, clear=clear,
                                           rooms=rooms, supporter=supporter)
