"""Scene files (CONTRACT section 1): YAML 1.2 -> checked, resolved :class:`Scene`.

Every problem is collected and reported at once as one line naming the file, the object
and what is wrong (:class:`SceneError`), with the nearest valid name where one exists.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from srp_kb.errors import SceneError
from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.checks import (
    FORMAT_VERSIONS,
    KINDS,
    TOP_KEYS,
    SceneChecker,
    near_name,
    walk_numbers,
)
from srp_kb.scene.graph import scene_graph
from srp_kb.scene.model import Scene, SceneObject
from srp_kb.scene.placement import PlacementError, interpenetrations, resolve_poses
from srp_kb.scene.robot_pose import default_robot_pose, robot_clashes


def _read_yaml(path: Path) -> Any:
    yaml = YAML(typ="safe", pure=True)
    yaml.version = (1, 2)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
    try:
        return yaml.load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SceneError(f"{path}: {where}bad YAML: {problem}") from None


def load_scene(path: str | Path, catalog: Catalog | None = None) -> Scene:
    """Read, check and resolve a scene file. :raises SceneError: one line per problem."""
    path = Path(path)
    catalog = catalog or get_catalog()
    doc = _read_yaml(path)
    if not isinstance(doc, dict):
        raise SceneError(f"{path}: must be a YAML mapping (srp_scene, name, kind, objects)")
    return scene_from_dict(doc, path, catalog)


def scene_from_dict(doc: dict[str, Any], path: Path | str = "<scene>",
                    catalog: Catalog | None = None) -> Scene:
    """Check and resolve an already parsed scene document (see :func:`load_scene`)."""
    catalog = catalog or get_catalog()
    ck = SceneChecker(Path(path), catalog)
    for where, value in walk_numbers(doc, ""):
        ck.err(where, f"holds {value} (NaN or infinite numbers are not allowed)")
    for key in doc:
        if key not in TOP_KEYS:
            ck.err("", f"unknown key '{key}'{near_name(key, TOP_KEYS)}")
    version = doc.get("srp_scene")
    if version is None:
        ck.err("", "missing 'srp_scene' (the format version; use srp_scene: 1)")
    elif version not in FORMAT_VERSIONS or isinstance(version, bool):
        ck.err("", f"unsupported srp_scene version {version!r} (supported: 1)")
    name = doc.get("name")
    if not isinstance(name, str) or not name:
        ck.err("", "missing 'name' (a string)")
    kind = doc.get("kind")
    if kind not in KINDS:
        ck.err("", "missing 'kind' (tabletop | building)" if kind is None
               else f"unknown kind '{kind}'{near_name(kind, KINDS)}")
    if kind == "tabletop":
        for key in ("rooms", "walls", "placements"):
            if key in doc:
                ck.err("", f"'{key}' is only for building scenes (kind: building)")
    raw_places = doc.get("placements")
    placed_ids = set(raw_places) if isinstance(raw_places, dict) else set()
    recs = ck.objects(doc.get("objects"), placed_ids)
    ck.supporters(recs)
    ids = {r["id"] for r in recs}
    rooms = ck.rooms(doc.get("rooms"), set(ids))
    walls = ck.walls(doc.get("walls"))
    robot = ck.robot(doc.get("robot"))
    placements = ck.placements(raw_places, recs)
    if ck.errors:
        raise SceneError(ck.errors)
    objects = []
    for r in recs:
        info = catalog.get(r["class"])
        obj = SceneObject(id=r["id"], cls=r["class"], pose=r.get("pose", (0.0,) * 6),
                          size=r.get("size", info.size), on=r.get("on"), in_=r.get("in"),
                          at=r.get("at"))
        if "pose" not in r and obj.supporter_spec is None:
            entry = max(placements[r["id"]], key=lambda e: e.p)
            obj = obj.model_copy(update={"on": entry.on, "in_": entry.in_, "at": entry.at})
        objects.append(obj)
    scene = Scene(name=cast(str, name), kind=cast(Any, kind), objects=objects, rooms=rooms, walls=walls, robot=robot,
                  placements=placements, source=Path(path))
    return _robot(_resolve(scene, catalog, None, frozenset()), catalog)


def _robot(scene: Scene, catalog: Catalog) -> Scene:
    """Refuse a robot pose that overlaps a body; give a tabletop scene without one the
    default stand (:mod:`srp_kb.scene.robot_pose`)."""
    where = scene.source or Path("<scene>")
    if scene.robot is not None:
        clashes = robot_clashes(scene.robot, scene.objects)
        if clashes:
            raise SceneError([f"{where}: robot: the Fetch base at ({scene.robot[0]:g}, {scene.robot[1]:g}) "
                              f"overlaps object '{oid}' by {d * 100:.1f} cm" for oid, d in clashes])
        return scene
    if scene.kind != "tabletop":
        return scene
    pose = default_robot_pose(scene.objects, catalog=catalog)
    if pose is None:
        if scene.objects and robot_clashes((0.0, 0.0, 0.0), scene.objects):
            raise SceneError(f"{where}: robot: no free stand for the Fetch by a support surface; give 'robot: {{pose: [x, y, yaw]}}'")
        return scene
    return scene.model_copy(update={"robot": pose})


def _resolve(scene: Scene, catalog: Catalog, rng: np.random.Generator | None,
             randomise: frozenset[str]) -> Scene:
    """Place relational objects, refuse interpenetration, and check the graph agrees.

    The last check guarantees that an object placed ``on: X`` / ``in: X`` has X as its
    supporter in the scene graph (not, say, a taller neighbour under an overhang).
    """
    where = scene.source or Path("<scene>")
    try:
        objects = resolve_poses(scene.objects, catalog, rng, randomise)
    except PlacementError as exc:
        raise SceneError(f"{where}: object '{exc.object_id}': {exc.message}") from None
    clashes = interpenetrations(objects, catalog)
    if clashes:
        raise SceneError([f"{where}: objects '{a}' and '{b}' interpenetrate by {d * 100:.1f} cm "
                          "(more than 1 cm)" for a, b, d in clashes])
    placed = scene.with_objects(objects)
    graph = scene_graph(placed)
    wrong = []
    for o in objects:
        spec = o.supporter_spec
        if spec is not None and graph.supporter.get(o.id) != spec[1]:
            actual = graph.supporter.get(o.id)
            wrong.append(f"{where}: object '{o.id}': placed {spec[0]} '{spec[1]}' but it would rest "
                         f"{'on nothing' if actual is None else 'on ' + repr(actual)}; move it with 'at'")
    if wrong:
        raise SceneError(wrong)
    return placed


def resolve_placements(scene: Scene, rng: np.random.Generator,
                       catalog: Catalog | None = None, attempts: int = 20) -> Scene:
    """Sample every ``placements`` entry with ``rng`` and re-place the scene accordingly.

    Each object with a hidden distribution goes to one entry drawn by ``p``; without an
    ``at`` its spot on the supporter is drawn uniformly among the free ones. Objects
    resting on a moved object move with it. A draw that cannot be placed (no room, a
    clash) is drawn again, up to ``attempts`` times. Same generator state, same scene.
    """
    catalog = catalog or get_catalog()
    index = {o.id: i for i, o in enumerate(scene.objects)}
    error: SceneError | None = None
    for _ in range(max(1, attempts)):
        objects = list(scene.objects)
        for oid, entries in scene.placements.items():
            p = np.array([e.p for e in entries], dtype=float)
            e = entries[int(rng.choice(len(entries), p=p / p.sum()))]
            i = index[oid]
            objects[i] = objects[i].model_copy(update={"on": e.on, "in_": e.in_, "at": e.at})
        try:
            return _resolve(scene.with_objects(objects), catalog, rng, frozenset(scene.placements))
        except SceneError as exc:
            error = exc
    assert error is not None
    raise error
