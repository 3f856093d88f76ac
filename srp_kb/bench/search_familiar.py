"""The familiar building's memories from ``srp map`` (seed 5.6.3): map -> KB -> GOP -> find.

:func:`mapped_memory` runs the mapping task (:func:`srp_kb.tasks.mapping.map_world`, what
``srp map --visits V`` runs: CT-Map over the pybullet Fetch's kinect frames, the placements
resampled per visit) into a temporary embedded KB; the search then reads that KB's relation
memories (LT counts, ST times) through GOP exactly as ``srp find`` would.

The map names what it finds itself (``table``, ``counter_2``, ``box``, ...); the search tracks
the world file's ids. :func:`aliases` pairs them without ground truth: a landmark (furniture
the world file places, known to the search as its map) with the nearest mapped object of its
class within ``max_m``; a target (a hidden mover, one instance per class) with the map's first
track of its class (the class name in lower case). :class:`AliasKB` then answers
``pair_memory`` and ``objects`` in the search's ids. Nothing here reads where a mover is.
"""

from __future__ import annotations

import math
import shutil
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from srp_kb.bench.base import Progress


def aliases(scene: Any, records: list[Any], max_m: float = 1.0) -> dict[str, list[str]]:
    """Scene id -> the mapped ids that are that object (see the module docstring); ids the map did
    not find are absent.

    A new visit may find an object again under a new track (``popcorn_2``); all of them are the
    same object for the memory: a landmark takes every mapped object of its class within
    ``max_m`` that no other landmark of the class is nearer to, a target that is its class's
    only instance in the world takes every track of its class (else the one named after it).
    """
    movers = set(scene.placements)
    by_cls: dict[str, list[Any]] = {}
    for r in records:
        by_cls.setdefault(r.cls, []).append(r)
    out: dict[str, list[str]] = {}
    for o in scene.objects:
        cands = by_cls.get(o.cls, [])
        same = [p for p in scene.objects if p.cls == o.cls]
        if o.id in movers:
            ids = [r.id for r in cands] if len(same) == 1 else [r.id for r in cands if r.id == o.cls.lower()]
        else:
            fixed = [p for p in same if p.id not in movers]
            ids = [r.id for r in cands if math.dist(r.pose[:2], o.pose[:2]) <= max_m
                   and min(fixed, key=lambda p: math.dist(r.pose[:2], p.pose[:2])).id == o.id]
        if ids:
            out[o.id] = sorted(ids)
    return out


class AliasKB:
    """A read-only view of a KB in the search's ids (``alias``: search id -> the KB ids that are it).

    ``pair_memory`` merges the memories of every pair of aliases (LT counts add up, ST takes
    the latest time); ``objects`` gives each aliased object's first record under the search id.
    """

    def __init__(self, kb: Any, alias: dict[str, list[str]]) -> None:
        self.kb = kb
        self.alias = {k: list(v) for k, v in alias.items()}
        self.back = {v[0]: k for k, v in self.alias.items() if v}

    def pair_memory(self, pairs: list[tuple[str, str]]) -> dict[tuple[str, str], Any]:
        from srp_kb.kb.records import PairMemory

        expand = {(a, b): [(x, y) for x in self.alias.get(a, [a]) for y in self.alias.get(b, [b])] for a, b in pairs}
        raw = self.kb.pair_memory(sorted({q for qs in expand.values() for q in qs}))
        out: dict[tuple[str, str], Any] = {}
        for pair, qs in expand.items():
            mem = PairMemory()
            for q in qs:
                got = raw.get(q)
                if got is None:
                    continue
                for rel, n in got.counts.items():
                    mem.counts[rel] = mem.counts.get(rel, 0) + n
                for rel, t in got.last_seen.items():
                    mem.last_seen[rel] = max(t, mem.last_seen.get(rel, t))
            out[pair] = mem
        return out

    def objects(self) -> list[Any]:
        import dataclasses

        return [dataclasses.replace(r, id=self.back[r.id]) for r in self.kb.objects() if r.id in self.back]

    def close(self) -> None:
        self.kb.close()


def mapped_memory(folder: Path, doc: dict[str, Any], visits: int, seed: int,
                  progress: Progress) -> dict[str, Any]:
    """Map the world ``doc`` ``visits`` times into ``folder / "kb_map"``.

    Returns the KB path, the aliases, ``now`` (a day after the last visit: the time the
    searches run at, so the map's short-term memories have decayed and the long-term counts
    remain), and what the mapping recorded (frames, relations, objects, CPU-free wall seconds).
    """
    import time

    from srp_kb.kb import KnowledgeBase
    from srp_kb.scene.loader import scene_from_dict
    from srp_kb.tasks.mapping import map_world

    scene = scene_from_dict(doc)
    path = folder / "kb_map"
    kb = KnowledgeBase.embedded(path)
    tic = time.perf_counter()
    try:
        res = map_world(kb, scene, visits=visits, seed=seed, progress=progress)
    finally:
        kb.close()
    out = read_memory(path, doc)
    out.update({"frames": res.frames, "relations": res.relations_recorded, "wall_s": round(time.perf_counter() - tic, 1)})
    return out


def read_memory(path: Path | str, doc: dict[str, Any]) -> dict[str, Any]:
    """The aliases of a KB that ``srp map`` wrote, and ``now``: a day after its latest relation
    observation (so the same KB gives the same searches, whenever they run)."""
    from srp_kb.kb import KnowledgeBase
    from srp_kb.scene.loader import scene_from_dict

    scene = scene_from_dict(doc)
    kb = KnowledgeBase.embedded(path)
    try:
        records = kb.objects()
        ids = [r.id for r in records]
        mem = kb.pair_memory([(a, b) for a in ids for b in ids if a != b])
    finally:
        kb.close()
    times = [t for m in mem.values() for t in m.last_seen.values()]
    latest = max(times) if times else datetime(2026, 11, 1, tzinfo=UTC)
    alias = aliases(scene, records)
    return {"path": str(path), "alias": alias, "now": latest + timedelta(days=1), "objects": len(records),
            "frames": None, "relations": sum(m.total for m in mem.values()), "wall_s": None,
            "unmatched": sorted(o.id for o in scene.objects if o.id not in alias)}


def with_recent(memory: dict[str, Any], folder: Path, recent: list[tuple[str, str, str]], name: str) -> str:
    """A copy of the mapped KB plus ``recent`` relations (rel, subject, object in the search's
    ids) observed 5 minutes before ``memory["now"]`` (the ST memory of fig. 5.12)."""
    from srp_kb.kb import KnowledgeBase
    from srp_kb.kb.records import RelationObservation

    dest = folder / name
    shutil.copytree(memory["path"], dest)
    alias = memory["alias"]
    when = memory["now"] - timedelta(minutes=5)
    obs = [RelationObservation(alias.get(s, [s])[0], alias.get(o, [o])[0], r, when, "visit_recent", "bench-memory")
           for r, s, o in recent]
    kb = KnowledgeBase.embedded(dest)
    try:
        with kb.transaction() as txn:
            kb.add_observations(obs, txn=txn)
    finally:
        kb.close()
    return str(dest)
