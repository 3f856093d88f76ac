"""Scene graphs from poses and sizes (CONTRACT section 2, after seed section 3.4.2).

Supporters first, from each object's oriented box in the world (lying objects show the
footprint and height they have):

1. a container class enclosing ``a`` (footprint of a within the container's, a's bottom
   between the container's bottom and top): the innermost (smallest footprint);
2. otherwise the object with a support surface (the support model of
   :mod:`srp_kb.scene.support`: a tray's inner floor or rim tops, the top of anything else)
   within 2 cm of a's bottom whose region overlaps a's footprint: highest surface, then
   largest overlap (3.4.2's arg max of overlap area);
3. building scenes: ``floor`` when a's bottom is within 2 cm of z = 0.

A supporter's bottom always lies strictly below a's bottom, so support is acyclic.
``in(a, b)`` when b is a container class, else ``on(a, b)``; ``clear(a)`` when nothing has
a as supporter; ``near(a, b)`` (3.4.2's proximity) when a and b share a supporter and the
gap between their footprints is at most 0.10 m, listed once with a < b. Rooms: the room
whose polygon holds the footprint centre.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
from shapely.geometry import Point, Polygon

from srp_kb.scene.catalog import CONTAINER_CLASSES
from srp_kb.scene.geometry import footprint_of_corners, obb_corners
from srp_kb.scene.model import Pose6, Room, Scene, Vec3
from srp_kb.scene.support import WorldSurface, surface_under, world_surfaces

SUPPORT_TOL = 0.02
NEAR_GAP = 0.10
FLOOR = "floor"
_EPS = 1e-6


@dataclass(frozen=True)
class ObjectState:
    """An object's class, world pose and bounding-box size."""

    id: str
    cls: str
    pose: Pose6
    size: Vec3


def states_of(scene: Scene) -> list[ObjectState]:
    """The :class:`ObjectState` of every object of a loaded scene."""
    return [ObjectState(o.id, o.cls, o.pose, o.size) for o in scene.objects]


@dataclass
class SceneGraph:
    """Relations of a scene held in a networkx DiGraph (edge attribute ``relation``).

    Edges run subject -> object: ``on``/``in`` from an object to its supporter, ``near``
    once from the smaller id to the larger. ``floor`` appears as a node when used.
    """

    graph: nx.DiGraph
    relations: list[tuple[str, str, str]]
    clear: list[str]
    rooms: dict[str, str] = field(default_factory=dict)
    supporter: dict[str, str | None] = field(default_factory=dict)

    def holds(self, relation: str, a: str, b: str | None = None) -> bool:
        """Whether ``(relation, a, b)`` is in the graph (``clear`` takes one argument)."""
        if relation == "clear":
            return a in self.clear
        if relation == "near":
            a, b = sorted((a, b or ""))
        return (relation, a, b) in set(self.relations)

    def to_json(self, scene_name: str, objects: Sequence[ObjectState]) -> dict[str, Any]:
        """The CONTRACT ``graph`` JSON object."""
        return {
            "scene": scene_name,
            "objects": [{"id": o.id, "class": o.cls, "pose": [round(float(v), 6) for v in o.pose]}
                        for o in objects],
            "relations": [list(r) for r in self.relations],
            "clear": list(self.clear),
            "rooms": dict(self.rooms),
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneGraph):
            return NotImplemented
        return (self.relations == other.relations and self.clear == other.clear
                and self.rooms == other.rooms and self.supporter == other.supporter)


def compute_scene_graph(objects: Sequence[ObjectState], kind: str,
                        rooms: Sequence[Room] = ()) -> SceneGraph:
    """The scene graph of ``objects`` (CONTRACT section 2); ``kind`` tabletop | building."""
    ids = [o.id for o in objects]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate object ids")
    corners = {o.id: obb_corners(o.pose, o.size) for o in objects}
    prints = {k: footprint_of_corners(c) for k, c in corners.items()}
    heights = {k: (float(c[:, 2].min()), float(c[:, 2].max())) for k, c in corners.items()}
    cls = {o.id: o.cls for o in objects}
    boxes = {k: p.bounds for k, p in prints.items()}
    surfaces = {o.id: world_surfaces(o.cls, o.pose, o.size) for o in objects}
    supporter: dict[str, str | None] = {}
    for a in ids:
        supporter[a] = _supporter(a, ids, cls, prints, boxes, heights, surfaces, kind)

    g = nx.DiGraph()
    for o in objects:
        g.add_node(o.id, cls=o.cls, pose=tuple(o.pose), size=tuple(o.size))
    relations: list[tuple[str, str, str]] = []
    for a, b in supporter.items():
        if b is None:
            continue
        rel = "in" if cls.get(b) in CONTAINER_CLASSES else "on"
        if b == FLOOR and FLOOR not in g:
            g.add_node(FLOOR, cls="Floor")
        g.add_edge(a, b, relation=rel)
        relations.append((rel, a, b))
    for i, a in enumerate(sorted(ids)):
        for b in sorted(ids)[i + 1:]:
            sa = supporter[a]
            if sa is None or sa != supporter[b]:
                continue
            (ax0, ay0, ax1, ay1), (bx0, by0, bx1, by1) = boxes[a], boxes[b]
            if max(bx0 - ax1, ax0 - bx1, by0 - ay1, ay0 - by1) > NEAR_GAP + _EPS:
                continue  # bounding rectangles already farther apart than the near gap
            if prints[a].distance(prints[b]) <= NEAR_GAP + _EPS:
                g.add_edge(a, b, relation="near")
                relations.append(("near", a, b))
    supported = {b for b in supporter.values() if b is not None}
    clear = sorted(a for a in ids if a not in supported)
    room_of: dict[str, str] = {}
    if rooms:
        polys = [(r.id, Polygon(r.polygon)) for r in rooms]
        for a in ids:
            centre = prints[a].centroid
            if centre.is_empty:
                continue
            for rid, poly in polys:
                if poly.covers(Point(centre.x, centre.y)):
                    room_of[a] = rid
                    break
    return SceneGraph(graph=g, relations=sorted(relations), clear=clear, rooms=room_of,
                      supporter=supporter)


def _supporter(a: str, ids: Sequence[str], cls: dict[str, str], prints: dict[str, Polygon],
               boxes: dict[str, tuple[float, float, float, float]],
               heights: dict[str, tuple[float, float]], surfaces: dict[str, list[WorldSurface]],
               kind: str) -> str | None:
    bottom_a = heights[a][0]
    fa = prints[a]
    ax0, ay0, ax1, ay1 = boxes[a]
    # rule 1: innermost enclosing container
    enclosing = []
    for c in ids:
        if c == a or cls[c] not in CONTAINER_CLASSES:
            continue
        bottom_c, top_c = heights[c]
        if not (bottom_c < bottom_a - _EPS and bottom_a < top_c - 1e-3):
            continue
        cx0, cy0, cx1, cy1 = boxes[c]
        if ax0 < cx0 - 1e-3 or ay0 < cy0 - 1e-3 or ax1 > cx1 + 1e-3 or ay1 > cy1 + 1e-3:
            continue  # a's bounding rectangle sticks out of c's: a's footprint cannot lie within
        fc = prints[c]
        if fa.difference(fc).area <= 1e-6 + 1e-4 * fa.area:
            enclosing.append((fc.area, -bottom_c, c))
    if enclosing:
        return min(enclosing)[2]
    # rule 2: highest support surface within 2 cm of a's bottom, then largest overlap
    best: tuple[float, float, str] | None = None
    for b in ids:
        if b == a:
            continue
        bottom_b, top_b = heights[b]
        if bottom_a - top_b > SUPPORT_TOL + _EPS or not bottom_b < bottom_a - _EPS:
            continue
        bx0, by0, bx1, by1 = boxes[b]
        if bx0 >= ax1 or ax0 >= bx1 or by0 >= ay1 or ay0 >= by1:
            continue
        hit = surface_under(surfaces[b], bottom_a, fa, SUPPORT_TOL + _EPS)
        if hit is None:
            continue
        # quantised so that ties (equal surfaces and overlaps) do not depend on rounding noise
        # after a rigid motion of the scene; a tie goes to the smaller id
        key = (round(hit[0], 6), round(hit[1], 7), b)
        if best is None or key[:2] > best[:2] or (key[:2] == best[:2] and b < best[2]):
            best = key
    if best is not None:
        return best[2]
    # rule 3: the floor of building scenes
    if kind == "building" and abs(bottom_a) <= SUPPORT_TOL + _EPS:
        return FLOOR
    return None


def scene_graph(scene: Scene) -> SceneGraph:
    """The scene graph of a loaded scene (oracle poses)."""
    return compute_scene_graph(states_of(scene), scene.kind, scene.rooms)
