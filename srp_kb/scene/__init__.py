"""srp_kb.scene: scene files, the object catalog and scene graphs (plain data).

Imports neither the knowledge base nor the simulator. See docs/internals.md ("Catalog",
"Scenes", "Scene graph").
"""

from __future__ import annotations

from srp_kb.scene.catalog import GOP_RELATIONS, INVERSE, Catalog, ClassInfo, get_catalog
from srp_kb.scene.graph import ObjectState, SceneGraph, compute_scene_graph, scene_graph, states_of
from srp_kb.scene.loader import load_scene, resolve_placements
from srp_kb.scene.model import Placement, Pose6, Room, Scene, SceneObject, Wall
from srp_kb.scene.shapes import Part

__all__ = [
    "GOP_RELATIONS", "INVERSE", "Catalog", "ClassInfo", "ObjectState", "Part", "Placement",
    "Pose6", "Room", "Scene", "SceneGraph", "SceneObject", "Wall", "compute_scene_graph",
    "get_catalog", "load_scene", "resolve_placements", "scene_graph", "states_of",
]
