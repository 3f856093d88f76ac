""""Put the cup on the tray": one goal relation said in words, done with the SRP loop.

The request becomes a task whose goal is that one relation over the scene's own objects
(named ``put_<object>_<relation>_<target>``, stored in the KB like a taught task so the
memories record it), then :func:`srp_kb.tasks.srp.do` observes, plans, executes, replans and
verifies it exactly as for a demonstrated goal.
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from srp_kb.errors import InputError, UnknownNameError
from srp_kb.kb import KnowledgeBase, ObjectRecord, TaskRecord
from srp_kb.scene.loader import load_scene
from srp_kb.scene.model import Scene

RELATIONS = ("on", "in", "near")


class AmbiguousObject(InputError):
    """Several instances of the class named; carries the candidate ids."""

    def __init__(self, cls: str, candidates: list[str]) -> None:
        self.cls = cls
        self.candidates = candidates
        super().__init__(
            f"'{cls}' is ambiguous: it could be " + ", ".join(f"'{c}'" for c in candidates) + "; name one of them"
        )


def instance_of(scene: Scene, name: str) -> str:
    """The scene object an id or a class names (a class with one instance)."""
    ids = scene.ids()
    if name in ids:
        return name
    matches = sorted(o.id for o in scene.objects if o.cls == name)
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise AmbiguousObject(name, matches)
    raise UnknownNameError("object", name, [*ids, *sorted({o.cls for o in scene.objects})])


def put_relation(obj_cls: str, relation: str, target_cls: str, catalog: Any = None,
                 label: Any = str.lower) -> str:
    """The relation a "put" request asks for, as the scene graph (CONTRACT 2) says it: "in the
    tray" is ``on`` (a tray is a surface, whatever its rim), "on the bowl" is ``in`` (an object
    resting in a container is in it).  Refused (``InputError``, exit 2) before anything moves:
    moving furniture, and ``on``/``in`` a class that is neither a surface nor a container.
    ``label`` says a class in words."""
    if catalog is None:
        from srp_kb.scene.catalog import get_catalog

        catalog = get_catalog()
    if relation not in RELATIONS:
        raise InputError(f"unknown relation '{relation}'; use one of {', '.join(RELATIONS)}")
    if obj_cls in catalog.classes and catalog.get(obj_cls).is_landmark:
        raise InputError(f"the {label(obj_cls)} is furniture; I cannot move it")
    if relation == "near" or target_cls not in catalog.classes:
        return relation
    if catalog.is_container(target_cls):
        return "in"
    if catalog.is_surface(target_cls):
        return "on"
    raise InputError(f"nothing can be put {relation} the {label(target_cls)}: it is neither a surface nor a "
                     f"container; try 'near the {label(target_cls)}'")


def put(
    kb: KnowledgeBase, scene_path: str | Path, obj: str, relation: str, target: str,
    *, seed: int = 0, oracle: bool = False,
) -> dict[str, Any]:
    """Make ``relation(obj, target)`` hold in the scene; CONTRACT ``do`` JSON."""
    from srp_kb.tasks.srp import do

    if relation not in RELATIONS:
        raise InputError(f"unknown relation '{relation}'; use one of {', '.join(RELATIONS)}")
    scene = load_scene(scene_path)
    a, b = instance_of(scene, obj), instance_of(scene, target)
    cls = {o.id: o.cls for o in scene.objects}
    relation = put_relation(cls[a], relation, cls[b])
    if a == b:
        raise InputError(f"cannot put the {a} {relation} itself")
    name = f"put_{a}_{relation}_{b}"
    objects = [ObjectRecord(o.id, o.cls, tuple(o.pose), tuple(o.size)) for o in scene.objects if o.id in (a, b)]
    kb.save_task(TaskRecord(name, [(relation, a, b)], objects, datetime.now(UTC), "request", scene.name))
    return do(kb, name, scene_path, oracle=oracle, seed=seed)
