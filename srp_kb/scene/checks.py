"""Checks of scene documents (CONTRACT section 1), one error line per problem.

:class:`SceneChecker` validates the parts of a parsed scene document and collects lines
``"<file>: <object or section>: <what is wrong>"`` with the nearest valid name where one
exists; :mod:`srp_kb.scene.loader` raises them together as one ``SceneError``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

from rapidfuzz import process
from shapely.geometry import LinearRing, Polygon

from srp_kb.scene.catalog import CONTAINER_CLASSES, Catalog
from srp_kb.scene.model import Placement, Room, Vec2, Wall

FORMAT_VERSIONS = (1,)
ID_RE = re.compile(r"[a-z][a-z0-9_]*\Z")
TOP_KEYS = ("srp_scene", "name", "kind", "objects", "rooms", "walls", "robot", "placements")
OBJECT_KEYS = ("id", "class", "pose", "on", "in", "at", "size")
KINDS = ("tabletop", "building")
MAX_COORD = 1.0e4  # metres / radians: anything larger is a typo
MAX_SIZE = 100.0


def near_name(word: str, choices: Any) -> str:
    best = process.extractOne(str(word), list(choices), score_cutoff=60)
    return f"; did you mean '{best[0]}'?" if best else ""


def walk_numbers(node: Any, path: str) -> Iterator[tuple[str, float]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk_numbers(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk_numbers(v, f"{path}[{i}]")
    elif isinstance(node, float) and not math.isfinite(node):
        yield path, node


def _vector(value: Any, n: int) -> tuple[float, ...] | str:
    """``value`` as n finite floats, or a message saying what is wrong."""
    if not isinstance(value, list | tuple):
        return f"must be a list of {n} numbers, got {type(value).__name__}"
    if len(value) != n:
        return f"must have {n} numbers, got {len(value)}"
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return f"must hold numbers only, got {v!r}"
        if not math.isfinite(float(v)):
            return "holds a NaN or infinite number"
        if abs(float(v)) > MAX_COORD:
            return f"holds {v!r}, out of range (|value| <= {MAX_COORD:g})"
        out.append(float(v))
    return tuple(out)


class SceneChecker:
    """Collects the problems of one scene document in ``errors``."""

    def __init__(self, path: Path, catalog: Catalog) -> None:
        self.path = path
        self.catalog = catalog
        self.errors: list[str] = []

    def err(self, where: str, msg: str) -> None:
        self.errors.append(f"{self.path}: {where}: {msg}" if where else f"{self.path}: {msg}")

    def objects(self, raw: Any, placed_ids: set[str]) -> list[dict[str, Any]]:
        if raw is None:
            self.err("", "missing 'objects' (a list of at least one object)")
            return []
        if not isinstance(raw, list) or not raw:
            self.err("objects", "must be a non-empty list of objects")
            return []
        seen: set[str] = set()
        good: list[dict[str, Any]] = []
        for i, item in enumerate(raw):
            if not isinstance(item, dict):
                self.err(f"objects[{i}]", "must be a mapping with id and class")
                continue
            oid = item.get("id")
            where = f"object '{oid}'" if isinstance(oid, str) else f"objects[{i}]"
            ok = True
            if oid is None:
                self.err(where, "missing 'id'")
                ok = False
            elif not isinstance(oid, str) or not ID_RE.match(oid):
                self.err(where, f"bad id {oid!r} (must match [a-z][a-z0-9_]*)")
                ok = False
            elif oid in seen:
                self.err(where, "duplicate id")
                ok = False
            else:
                seen.add(oid)
            for key in item:
                if key not in OBJECT_KEYS:
                    self.err(where, f"unknown key '{key}'{near_name(key, OBJECT_KEYS)}")
                    ok = False
            cls = item.get("class")
            if cls is None:
                self.err(where, "missing 'class'")
                ok = False
            elif not isinstance(cls, str) or cls not in self.catalog.classes:
                self.err(where, f"unknown class '{cls}'{near_name(cls, self.catalog.object_classes)}")
                ok = False
            elif self.catalog.get(cls).is_room:
                self.err(where, f"'{cls}' is a room class; rooms go under 'rooms'")
                ok = False
            rec: dict[str, Any] = {"id": oid, "class": cls}
            for key, n in (("pose", 6), ("size", 3), ("at", 2)):
                if key in item:
                    vec = _vector(item[key], n)
                    if isinstance(vec, str):
                        self.err(where, f"'{key}' {vec}")
                        ok = False
                    else:
                        rec[key] = vec
            if "size" in rec and not all(0 < v <= MAX_SIZE for v in rec["size"]):
                self.err(where, f"'size' must be positive and at most {MAX_SIZE:g} m")
                ok = False
            for key in ("on", "in"):
                if key in item:
                    if not isinstance(item[key], str):
                        self.err(where, f"'{key}' must name an object id, got {item[key]!r}")
                        ok = False
                    else:
                        rec[key] = item[key]
            if "on" in item and "in" in item:
                self.err(where, "has both 'on' and 'in'; give one")
                ok = False
            if "pose" in item and ("on" in item or "in" in item):
                self.err(where, "has both 'pose' and 'on'/'in'; give one")
                ok = False
            if "at" in item and "on" not in item and "in" not in item:
                self.err(where, "'at' needs 'on' or 'in'")
                ok = False
            if (ok and "pose" not in item and "on" not in item and "in" not in item
                    and oid not in placed_ids):
                self.err(where, "needs a 'pose', or 'on'/'in' a supporter")
                ok = False
            if ok:
                good.append(rec)
        return good

    def supporters(self, recs: list[dict[str, Any]]) -> None:
        by_id = {r["id"]: r for r in recs}
        for r in recs:
            for key in ("on", "in"):
                target = r.get(key)
                if target is None:
                    continue
                self.target(f"object '{r['id']}'", key, target, by_id)
        for r in recs:  # cycles
            chain = [r["id"]]
            cur = r
            while True:
                nxt = cur.get("on") or cur.get("in")
                if nxt is None or nxt not in by_id:
                    break
                if nxt in chain:
                    if nxt == r["id"]:
                        self.err(f"object '{r['id']}'", "placement cycle: "
                                 + " -> ".join([*chain, nxt]))
                    break
                chain.append(nxt)
                cur = by_id[nxt]

    def target(self, where: str, key: str, target: str, by_id: dict[str, dict[str, Any]]) -> bool:
        if target not in by_id:
            self.err(where, f"supporter '{target}' ({key}) does not exist{near_name(target, by_id)}")
            return False
        cls = by_id[target]["class"]
        if key == "in" and cls not in CONTAINER_CLASSES:
            self.err(where, f"'in: {target}' needs a container ({cls} is not one; use 'on: {target}')")
            return False
        if key == "on" and cls in CONTAINER_CLASSES:  # CONTRACT 2: a container's load is `in`
            self.err(where, f"'on: {target}' names a container ({cls}); use 'in: {target}'")
            return False
        return True

    def rooms(self, raw: Any, ids: set[str]) -> list[Room]:
        if raw is None:
            return []
        if not isinstance(raw, list):
            self.err("rooms", "must be a list of {id, class, polygon}")
            return []
        rooms: list[Room] = []
        for i, item in enumerate(raw):
            rid = item.get("id") if isinstance(item, dict) else None
            where = f"room '{rid}'" if isinstance(rid, str) else f"rooms[{i}]"
            if not isinstance(item, dict):
                self.err(where, "must be a mapping {id, class, polygon}")
                continue
            if not isinstance(rid, str) or not ID_RE.match(rid):
                self.err(where, f"bad id {rid!r} (must match [a-z][a-z0-9_]*)")
                continue
            if rid in ids:
                self.err(where, "duplicate id")
                continue
            ids.add(rid)
            cls = item.get("class")
            if cls not in self.catalog.room_classes:
                self.err(where, f"unknown room class '{cls}'{near_name(str(cls), self.catalog.room_classes)}")
                continue
            poly = item.get("polygon")
            pts = [_vector(p, 2) for p in poly] if isinstance(poly, list) else []
            bad = [p for p in pts if isinstance(p, str)]
            if not isinstance(poly, list) or len(poly) < 3 or bad:
                self.err(where, "'polygon' must be a list of at least 3 [x, y] points"
                         + (f" (a point {bad[0]})" if bad else ""))
                continue
            shape = Polygon(pts)
            if not shape.is_valid or shape.area <= 1e-9:
                self.err(where, "'polygon' is not a simple polygon with an area")
                continue
            if not LinearRing(pts).is_ccw:
                self.err(where, "'polygon' must be counter-clockwise")
                continue
            rooms.append(Room(id=rid, cls=cls, polygon=cast(list[Vec2], pts)))
        return rooms

    def walls(self, raw: Any) -> list[Wall]:
        if raw is None:
            return []
        if not isinstance(raw, list):
            self.err("walls", "must be a list of {from: [x, y], to: [x, y]}")
            return []
        walls = []
        for i, item in enumerate(raw):
            if not isinstance(item, dict) or set(item) != {"from", "to"}:
                self.err(f"walls[{i}]", "must be {from: [x, y], to: [x, y]}")
                continue
            a, b = _vector(item["from"], 2), _vector(item["to"], 2)
            if isinstance(a, str) or isinstance(b, str):
                self.err(f"walls[{i}]", f"'from'/'to' {a if isinstance(a, str) else b}")
                continue
            if math.dist(a, b) < 1e-6:
                self.err(f"walls[{i}]", "has zero length")
                continue
            walls.append(Wall(start=cast(Vec2, a), end=cast(Vec2, b)))
        return walls

    def robot(self, raw: Any) -> tuple[float, float, float] | None:
        if raw is None:
            return None
        if not isinstance(raw, dict) or set(raw) != {"pose"}:
            self.err("robot", "must be {pose: [x, y, yaw]}")
            return None
        vec = _vector(raw["pose"], 3)
        if isinstance(vec, str):
            self.err("robot", f"'pose' {vec}")
            return None
        return (vec[0], vec[1], vec[2])

    def placements(self, raw: Any, recs: list[dict[str, Any]]) -> dict[str, list[Placement]]:
        if raw is None:
            return {}
        if not isinstance(raw, dict):
            self.err("placements", "must map object ids to lists of {p, on|in, at}")
            return {}
        by_id = {r["id"]: r for r in recs}
        out: dict[str, list[Placement]] = {}
        for oid, entries in raw.items():
            where = f"placements of '{oid}'"
            if oid not in by_id:
                self.err(where, f"object '{oid}' does not exist{near_name(oid, by_id)}")
                continue
            if not isinstance(entries, list) or not entries:
                self.err(where, "must be a non-empty list of {p, on|in, at}")
                continue
            good: list[Placement] = []
            total = 0.0
            for j, e in enumerate(entries):
                w = f"{where}[{j}]"
                if not isinstance(e, dict) or "p" not in e or set(e) - {"p", "on", "in", "at"}:
                    self.err(w, "must be {p, on: id | in: id, at: [u, v] (optional)}")
                    continue
                p = e["p"]
                if isinstance(p, bool) or not isinstance(p, int | float) or not 0 <= p <= 1:
                    self.err(w, f"'p' must be a probability in [0, 1], got {p!r}")
                    continue
                total += float(p)
                keys = [k for k in ("on", "in") if k in e]
                if len(keys) != 1 or not isinstance(e[keys[0]], str):
                    self.err(w, "needs exactly one of 'on' / 'in' naming an object id")
                    continue
                target = e[keys[0]]
                if not self.target(w, keys[0], target, by_id):
                    continue
                if self._under(target, oid, by_id):
                    self.err(w, f"placement cycle: '{target}' rests on '{oid}'")
                    continue
                at: Vec2 | None = None
                if "at" in e:
                    vec = _vector(e["at"], 2)
                    if isinstance(vec, str):
                        self.err(w, f"'at' {vec}")
                        continue
                    at = (vec[0], vec[1])
                good.append(Placement(p=float(p), on=e.get("on"), in_=e.get("in"), at=at))
            if len(good) == len(entries) and abs(total - 1.0) > 1e-6:
                self.err(where, f"probabilities sum to {total:g}, not 1")
            out[oid] = good
        return out

    @staticmethod
    def _under(target: str, oid: str, by_id: dict[str, dict[str, Any]]) -> bool:
        cur: Any = target
        seen: set[str] = set()
        while cur in by_id and cur not in seen:
            if cur == oid:
                return True
            seen.add(cur)
            cur = by_id[cur].get("on") or by_id[cur].get("in")
        return False


