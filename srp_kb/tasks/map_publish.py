"""What ``srp map`` publishes of CT-Map's estimates, and the GOP relations the published map shows.

Publication (:func:`publish`): a track is published where it was seen (:func:`seen_there`:
its estimate near its last detection, not where particles that "moved" out of view, eq. 4.3,
ended up unrefuted), detected ``min_hits`` times with an existence of ``min_existence``; on a
published container's inner floor (:func:`inner_floors`, :func:`rests_in`) with its top at the
rim it shows only that top over the walls, and ``min_hits_inside`` detections do. Relations
(:func:`map_relations`): In(a, c) + Contain where ``a`` rests on ``c``'s inner floor (or on
what rests there) below the rim, On(a, b) + Support for ``a`` standing on ``b`` (and On
through a container, 5.6.3.3), Proximity both ways for neighbours on the same support.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from datetime import datetime
from typing import TYPE_CHECKING

from shapely.geometry import Point, Polygon

from models.ctmap import MapObject
from srp_kb.kb.records import ObjectRecord, RelationObservation
from srp_kb.scene.catalog import get_catalog

if TYPE_CHECKING:
    from srp_kb.tasks.mapping import MappingConfig

__all__ = ["clear_of_stands", "inner_floors", "map_relations", "publish", "rests_in", "seen_there"]


def inner_floors(containers: set[str] | frozenset[str]) -> dict[str, float]:
    """Per container class the height of its inner floor above its bottom (the catalog's
    ``in`` support area: a box's base, a sink's basin over its base block)."""
    catalog = get_catalog()
    return {c: float(catalog.support_area(c, None, "in").height) for c in containers}


def _over_footprint(x: float, y: float, c: MapObject | ObjectRecord, margin: float) -> bool:
    dx, dy = x - c.pose[0], y - c.pose[1]
    cy, sy = math.cos(c.pose[5]), math.sin(c.pose[5])
    a, b = cy * dx + sy * dy, -sy * dx + cy * dy
    return abs(a) <= 0.5 * c.size[0] + margin and abs(b) <= 0.5 * c.size[1] + margin


def rests_in(e: MapObject | ObjectRecord, c: MapObject | ObjectRecord, floor: float, cfg: MappingConfig) -> bool:
    """``e`` could rest on container ``c``'s inner floor: over its footprint, its bottom
    within ``on_tol`` of the floor (``floor`` above ``c``'s bottom)."""
    return (_over_footprint(e.pose[0], e.pose[1], c, cfg.in_margin)
            and abs(e.pose[2] - (c.pose[2] + floor)) <= cfg.on_tol)


def seen_there(e: MapObject, cfg: MappingConfig) -> bool:
    """The estimate lies where the track was last detected (``seen_at``): not where particles
    that "moved" out of view (eq. 4.3) ended up unrefuted (inside a solid base, behind a wall)."""
    if e.seen_at is None:
        return False
    return math.dist(e.pose[:3], e.seen_at) <= cfg.seen_tol + 0.25 * max(e.size[0], e.size[1])


def clear_of_stands(e: MapObject, stands: Sequence[tuple[float, float]], cfg: MappingConfig) -> bool:
    """``e`` does not stand where the robot stood: a track on the floor (its bottom below
    ``stand_height``) whose footprint reaches within ``stand_radius`` of a place the robot's base
    occupied (free space by the robot's own motion) is not there. Objects higher up (on a table
    the robot stood beside, a shelf over it) are not judged."""
    if cfg.stand_radius <= 0 or e.pose[2] >= cfg.stand_height or not stands:
        return True
    foot = _footprint_of(e)
    return all(foot.distance(Point(x, y)) >= cfg.stand_radius for x, y in stands)


def publish(estimates: list[MapObject], hits: list[float], cfg: MappingConfig,
            containers: frozenset[str] = frozenset(), floors: dict[str, float] | None = None,
            stands: Sequence[tuple[float, float]] = ()) -> list[int]:
    """Indices of the tracks the map publishes: seen where they are estimated
    (:func:`seen_there`), detected ``min_hits`` times with an existence of ``min_existence``;
    of two same-class tracks whose footprints overlap by more than half the smaller one, the
    one with more detections. An object resting on the inner floor of a container (a class of
    ``containers``, itself published; ``floors`` its inner floor, default
    :func:`inner_floors`) whose top reaches the rim (within ``rim_tol``) shows only its top
    over the walls and is rarely detected: ``min_hits_inside`` detections publish it. Deeper
    inside, what the camera sees over the rim is the container's own walls and floor: the
    full ``min_hits``. Nothing is published where the robot's base stood (``stands``,
    :func:`clear_of_stands`)."""
    floors = inner_floors(containers) if floors is None else floors
    here = [seen_there(e, cfg) and clear_of_stands(e, stands, cfg) for e in estimates]

    def enough(i: int) -> bool:
        e = estimates[i]
        return here[i] and e.existence >= cfg.min_existence and hits[i] >= cfg.min_hits

    def shows_over_rim(e: MapObject, c: MapObject) -> bool:
        return (rests_in(e, c, floors.get(c.cls, 0.01), cfg)
                and e.pose[2] + e.size[2] >= c.pose[2] + c.size[2] - cfg.rim_tol)
    ok = [i for i in range(len(estimates)) if enough(i)]
    held = [estimates[j] for j in ok if estimates[j].cls in containers]
    ok += [i for i, e in enumerate(estimates) if i not in ok and here[i] and e.cls not in containers
           and e.existence >= cfg.min_existence and hits[i] >= cfg.min_hits_inside
           and any(shows_over_rim(e, c) for c in held)]
    ok.sort(key=lambda i: -hits[i])
    kept: list[int] = []
    for i in ok:
        e = estimates[i]
        r = 0.5 * min(e.size[0], e.size[1])
        if any(estimates[j].cls == e.cls and math.dist(estimates[j].pose[:3], e.pose[:3]) < max(r, 0.05) for j in kept):
            continue
        kept.append(i)
    return sorted(kept)


def _footprint_of(r: MapObject | ObjectRecord, margin: float = 0.0) -> Polygon:
    x, y, yaw = r.pose[0], r.pose[1], r.pose[5]
    hx, hy = 0.5 * r.size[0] + margin, 0.5 * r.size[1] + margin
    c, s = math.cos(yaw), math.sin(yaw)
    return Polygon([(x + c * a - s * b, y + s * a + c * b) for a, b in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))])


def map_relations(records: list[ObjectRecord], containers: set[str], cfg: MappingConfig, when: datetime,
                  visit: str, floors: dict[str, float] | None = None) -> list[RelationObservation]:
    """GOP relation observations of the estimated map (module docstring), both orientations.
    In(a, c) holds where ``a`` could rest inside ``c``: on its inner floor (``floors``, default
    :func:`inner_floors`) or on another object resting there, below the rim."""
    floors = inner_floors(containers) if floors is None else floors
    prints = {r.id: _footprint_of(r) for r in records}
    support: dict[str, tuple[str, str] | None] = {}

    def rests_inside(a: ObjectRecord, c: ObjectRecord) -> bool:
        if a.pose[2] > c.pose[2] + c.size[2] - 0.5 * a.size[2]:
            return False
        if rests_in(a, c, floors.get(c.cls, 0.01), cfg):
            return True
        return any(b.id not in (a.id, c.id) and rests_in(b, c, floors.get(c.cls, 0.01), cfg)
                   and abs(b.pose[2] + b.size[2] - a.pose[2]) <= cfg.on_tol
                   and _over_footprint(a.pose[0], a.pose[1], b, cfg.in_margin) for b in records)
    for a in records:
        centre = Point(a.pose[0], a.pose[1])
        inside = [c for c in records if c.id != a.id and c.cls in containers
                  and _footprint_of(c, cfg.in_margin).contains(centre) and rests_inside(a, c)]
        if inside:
            c = min(inside, key=lambda c: prints[c.id].area)
            support[a.id] = ("In", c.id)
            continue
        below = [b for b in records if b.id != a.id and abs(b.pose[2] + b.size[2] - a.pose[2]) <= cfg.on_tol
                 and _footprint_of(b, cfg.in_margin).contains(centre)]
        support[a.id] = ("On", max(below, key=lambda b: b.pose[2] + b.size[2]).id) if below else None
    out: list[RelationObservation] = []
    inverse = {"In": "Contain", "On": "Support", "Proximity": "Proximity"}

    def add(a: str, rel: str, b: str) -> None:
        out.append(RelationObservation(a, b, rel, when, visit, "ctmap"))
        out.append(RelationObservation(b, a, inverse[rel], when, visit, "ctmap"))

    for a, sup in support.items():
        if sup is None:
            continue
        add(a, sup[0], sup[1])
        above = support.get(sup[1])
        if sup[0] == "In" and above is not None and above[0] == "On":
            add(a, "On", above[1])  # a coke in a box on the table is on the table (5.6.3.3)
    ids = sorted(support)
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            sa, sb = support[a], support[b]
            if (sa[1] if sa else None) != (sb[1] if sb else None):
                continue
            if prints[a].distance(prints[b]) <= cfg.near_gap:
                add(a, "Proximity", b)
    return out
