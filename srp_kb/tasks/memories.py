"""Past visits of a familiar building, for the search benchmark's long- and short-term memory.

Used by ``srp bench search`` (5.6.3), not by ``srp find`` (which reads whatever ``srp map``
recorded). Each visit samples the world's hidden placements, computes the ground-truth scene
graph, and records, for the pairs the simulated detector would have seen (each object seen
with the detector's close-range true-positive rate; landmark pairs as well as the movers'), the GOP relation of the pair: In / On
through the support chain (coke in a box on the table gives In(coke, box) and On(coke,
table), as 5.6.3.3 reads it), Proximity for ``near``, Disjoint otherwise.
"""

from __future__ import annotations

from datetime import datetime, timedelta

import numpy as np

from srp_kb.kb.records import RelationObservation
from srp_kb.scene import resolve_placements, scene_graph
from srp_kb.scene.model import Scene


def pair_relations(scene: Scene, subjects: list[str], objects: list[str]) -> dict[tuple[str, str], str]:
    """The GOP relation of every (subject, object) pair in a resolved scene."""
    sg = scene_graph(scene)
    sup = sg.supporter
    kind = {(a, b): r for r, a, b in sg.relations if r in ("on", "in")}
    near = {(a, b) for r, a, b in sg.relations if r == "near"} | {(b, a) for r, a, b in sg.relations if r == "near"}
    out: dict[tuple[str, str], str] = {}
    for s in subjects:
        chain = []  # (object, link kind into it)
        cur = s
        while sup.get(cur):
            nxt = sup[cur]
            chain.append((nxt, kind.get((cur, nxt), "on")))
            cur = nxt
        for o in objects:
            if o == s:
                continue
            link = next((k for c, k in chain if c == o), None)
            if link is not None:
                out[(s, o)] = "In" if link == "in" else "On"
            elif (s, o) in near:
                out[(s, o)] = "Proximity"
            else:
                out[(s, o)] = "Disjoint"
    return out


def generate_visits(
    scene: Scene,
    movers: list[str],
    landmarks: list[str],
    visits: int = 20,
    seed: int = 0,
    end: datetime | None = None,
    every: timedelta = timedelta(hours=8),
    p_seen: float = 0.9,
) -> list[RelationObservation]:
    """Relation observations of ``visits`` past visits, the last one at ``end``.

    ``end`` defaults to a day ago: these are past visits, so short-term memory (eq. 5.4,
    mu = 12 min) must not read the last of them as something seen a moment ago.
    """
    rng = np.random.default_rng(seed)
    end = end or datetime.now().astimezone() - timedelta(days=1)
    out: list[RelationObservation] = []
    for v in range(visits):
        world = resolve_placements(scene, rng)
        t = end - every * (visits - 1 - v)
        seen = {o for o in movers + landmarks if rng.random() < p_seen}
        # every pair seen together, landmarks included: the robot remembers that the counter in
        # one room was never near the counter in another (LT of every pair, 5.4.2)
        both = [o for o in movers + landmarks if o in seen]
        rels = pair_relations(world, both, both)
        for (s, o), r in sorted(rels.items()):
            out.append(RelationObservation(s, o, r, t, visit=f"visit_{v}", source="bench-memory"))
    return out
