"""Scene graphs from perceived poses: resting-pose projection and relation hysteresis.

Perceived poses carry errors of a few millimetres to a few centimetres (DIGEST, seed
3.4.1); the scene-graph rules (CONTRACT section 2, ``srp_kb.scene.graph``) have sharp
thresholds (a 2 cm support gap, a 0.10 m near gap).  Two steps keep the graph a robot
derives from its belief stable:

- ``settle``: objects at rest lie on a face, on the surface under them.  Roll and pitch
  within ``snap_angle`` of a quarter turn are snapped to it, and an object whose bottom is
  within ``drop`` above (or ``sink`` below) the highest surface under its footprint centre
  is put on that surface (a tray's inner floor, the top of anything else); one with no
  surface that near falls onto the highest surface under its centre (``max_fall``).  An object
  standing in a container (its footprint within the container's, its centre over the inner
  floor, its bottom between ``sink`` below the container's bottom and its top: depth sees
  only what rises above the wall) is raised to the inner floor when below it, else left
  where it is, and moved back within the container's footprint (at most ``in_push``) when
  its estimate pokes out; a cylinder in it takes the container's yaw (its own is unobservable).  Surfaces are the support model's
  (:mod:`srp_kb.scene.support`): a tray's inner floor takes only an object whose footprint
  lies within the rims, so a fork estimated across a rim is not dropped into the tray, and an
  object standing below a tray's floor beside it is not raised onto its rims (a tray's class
  model may be larger than the tray).  An
  object standing inside a tray's rims (footprint centre over the inner floor, bottom below
  the rim tops; depth sees only what rises above the rim, so the estimate may sink up to
  ``hidden_sink`` into the base and poke through a rim) is pushed back within the rims by
  at most ``wall_push`` and put on the inner floor.  Before that, a tray itself (mostly
  hidden under what it holds, so its estimate is the least certain) is moved in its plane by
  at most ``tray_push`` so that what stands inside its walls fits within them (the support
  model says where it must be), a plate whose estimate runs into an object standing over it
  (fitted at the object's height) is put under it, and a plate under an object standing at
  the plate's top height is moved (at most ``plate_push``) so that the object's centre is
  over it.  Objects
  are settled bottom-up; a plate or tray estimated on its edge is first laid on its face, and
  a container (a bowl) estimated on its side where an upright object stands in its volume is
  stood upright under it (``belief_support.upright_under``).
- ``hysteresis_graph``: the strict graph of the belief, except that a relation the robot
  believed before (``prior``: the last graph with the effect of its own action) is kept
  while the geometry stays within a tolerance of the rule's threshold -- a supporter while
  the gap between the bottom and its surface is within ``support_tol`` and the footprints
  overlap, a near relation while the footprint gap is below ``NEAR_GAP + near_tol``.  A
  relation is entered at the rule's threshold and left only beyond it plus the tolerance.
  A believed supporter is let go where the strict graph gives another supporter whose
  surface under the object's centre lies closer to its bottom (``_rests_lower``: a coke
  knocked off a tray onto the table beside it is on the table, even though its bottom is
  within the tolerance of the tray's rim tops).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon

from srp_kb.scene.catalog import CONTAINER_CLASSES, get_catalog
from srp_kb.scene.geometry import footprint, z_range
from srp_kb.scene.graph import NEAR_GAP, ObjectState, SceneGraph, compute_scene_graph
from srp_kb.scene.model import Room
from srp_kb.scene.support import WALL_MARGIN, is_upright, world_surfaces
from srp_kb.tasks.belief_support import (
    clear_of_standing,
    fit_under,
    fit_walls,
    flat,
    laid_flat,
    under_standing,
    upright_under,
    walled,
)

Relation = tuple[str, str, str]


@dataclass(frozen=True)
class BeliefGraphConfig:
    """Tolerances of the resting-pose projection and of the relation hysteresis (m, rad)."""

    snap_angle: float = 0.6
    drop: float = 0.04
    sink: float = 0.03
    support_tol: float = 0.035
    near_tol: float = 0.03
    #: an estimate over a container's inner floor whose footprint pokes out of the container
    #: (its lower part hidden by the wall) is moved back within it by up to this much
    in_push: float = 0.04
    #: an estimate whose lower part is hidden behind a rim may sink this far below a walled
    #: supporter's bottom (into a tray's base) and still rest on it
    hidden_sink: float = 0.012
    #: an object standing within a walled surface (a tray's floor) whose estimate pokes through
    #: a wall is pushed back inside by up to this much (it cannot stand in the wall)
    wall_push: float = 0.03
    #: a walled supporter (a tray, mostly hidden under what it holds) is moved in its plane by
    #: up to this much per axis so that what stands within its walls fits inside them
    tray_push: float = 0.04
    #: a thin surface (a plate) under an object standing at its top height is moved by up to
    #: this much per axis so that the object's centre lies ``plate_margin`` inside it
    plate_push: float = 0.04
    #: a walled supporter may be estimated this much higher still above the surface under it
    #: and be dropped onto it (its rims may be up to 4 cm higher than its class model's)
    rim_slack: float = 0.04
    plate_margin: float = 0.01
    #: an estimate with no surface within ``drop`` under it (fitted to what depth saw of it:
    #: a loofah labelled a bowl sits with the bowl's floor on the loofah's top, a cup half
    #: hidden behind a box floats) falls onto the highest surface under its footprint
    #: centre within this distance: nothing at rest floats
    max_fall: float = 0.3
    #: a plate whose estimate runs into an upright object overlapping this share of that
    #: object's footprint is put under it (``belief_support.under_standing``)
    stand_overlap: float = 0.3
    #: a thin object (a fork) whose estimate lies under an upright object standing at its
    #: height is moved out from under it by up to this much (``belief_support.clear_of_standing``)
    thin_push: float = 0.06
    #: a thin object DIGEST saw this far above its rest (m) or tilted this far (rad) is searched
    #: again on its surface after a full perception (``belief_support.off_rest``)
    rest_lift: float = 0.012
    rest_tilt: float = 0.35


def _surfaces_under(b: ObjectState, fa: Polygon, tol: float) -> list[float]:
    """World heights of b's support surfaces (the support model, :mod:`srp_kb.scene.support`)
    under the centre of footprint ``fa``; a walled one (a tray's floor) only when ``fa`` lies
    within it up to ``tol``."""
    centre = fa.centroid
    out = []
    for s in world_surfaces(b.cls, b.pose, b.size):
        region = s.region.buffer(tol) if tol > 0 else s.region
        if not region.contains(centre):
            continue
        if s.walled and not s.region.buffer(max(tol, WALL_MARGIN)).contains(fa):
            continue
        out.append(s.z)
    return out


def _round(cls: str) -> bool:
    """Whether the class's shape is symmetric about its z axis (its yaw is unobservable)."""
    try:
        return get_catalog().get(cls).shape == "cylinder"
    except (KeyError, LookupError):
        return False


def _container_floor(b: ObjectState, o: ObjectState, bottom: float, config: BeliefGraphConfig,
                     ) -> tuple[float, tuple[float, float]] | None:
    """(world z of container b's inner floor, xy shift) when object ``o`` (bottom ``bottom``;
    a cylinder with b's yaw, its own being unobservable) stands in b: its footprint centre over the inner floor's area, its
    bottom between ``sink`` below b's bottom and b's top. Depth sees only the part above the
    wall, so an estimate may sit low and a little off; a physical object in b lies within b's
    footprint, so the shift (at most ``in_push``, towards the floor's centre) is the least
    that puts ``fa`` within b's footprint (zero when it already lies there)."""
    if b.cls not in CONTAINER_CLASSES or not is_upright(b.pose):
        return None
    b_bottom, b_top = z_range(b.pose, b.size)
    if not (b_bottom - config.sink < bottom < b_top):
        return None
    try:
        area = get_catalog().support_area(b.cls, tuple(b.size), "in")
    except (KeyError, ValueError, LookupError):
        return None
    if _round(o.cls):
        o = replace(o, pose=(*o.pose[:5], b.pose[5]))
    fa = footprint(o.pose, o.size)
    c, s = math.cos(b.pose[5]), math.sin(b.pose[5])
    dx, dy = fa.centroid.x - b.pose[0], fa.centroid.y - b.pose[1]
    u, v = c * dx + s * dy - area.centre[0], -s * dx + c * dy - area.centre[1]
    if area.radius is not None:
        if math.hypot(u, v) > area.radius:
            return None
    elif abs(u) > area.half[0] or abs(v) > area.half[1]:
        return None
    fb = footprint(b.pose, b.size).buffer(-0.002)
    if fb.contains(fa):
        return b_bottom + area.height, (0.0, 0.0)
    # towards the inner floor's centre (world xy), the least step of a fine grid that fits
    centre = np.array([b.pose[0] + c * area.centre[0] - s * area.centre[1],
                       b.pose[1] + s * area.centre[0] + c * area.centre[1]])
    towards = centre - np.array([fa.centroid.x, fa.centroid.y])
    dist = float(np.linalg.norm(towards))
    if dist < 1e-9:
        return None                                 # centred, yet too big to lie within b
    steps = np.linspace(0.0, min(dist, config.in_push), 13)[1:]
    corners = np.asarray(fa.exterior.coords)[:-1]
    moved = corners[None, :, :] + (steps[:, None] * towards / dist)[:, None, :]      # [S, K, 2]
    inside = shapely.contains_xy(fb, moved[..., 0], moved[..., 1]).all(axis=1)       # convex: corners suffice
    if not inside.any():
        return None
    t = float(steps[int(np.argmax(inside))])
    return b_bottom + area.height, (float(towards[0] / dist * t), float(towards[1] / dist * t))


def _into_walls(o: ObjectState, b: ObjectState, bottom: float, config: BeliefGraphConfig) -> ObjectState | None:
    """``o`` moved within b's walled surface (a tray's inner floor, the support model) when
    it stands inside b's walls: its footprint centre over the walled floor, its bottom below
    b's top (the rims). Depth sees only what rises above a rim, so an estimate may poke a
    centimetre through it; the object is shifted (at most ``wall_push``) so that its
    footprint lies within the floor. None when b has no walled surface there, or no shift
    is needed or possible."""
    if not is_upright(b.pose):
        return None
    b_top = z_range(b.pose, b.size)[1]
    if bottom >= b_top:
        return None                                 # above the rims: it may lie across one
    try:
        surfaces = get_catalog().support_surfaces(b.cls, tuple(b.size))
    except (KeyError, ValueError, LookupError):
        return None
    c, s = math.cos(b.pose[5]), math.sin(b.pose[5])
    corners = np.asarray(footprint(o.pose, o.size).exterior.coords)[:-1] - np.asarray(b.pose[:2])
    local = corners @ np.array([[c, -s], [s, c]])   # (u, v) in b's frame
    centre = local.mean(axis=0)
    for w in (x for x in surfaces if x.walled and x.hole is None):
        lo = np.asarray(w.centre) - np.asarray(w.half)
        hi = np.asarray(w.centre) + np.asarray(w.half)
        if np.any(centre < lo) or np.any(centre > hi):
            continue
        f_lo, f_hi = local.min(axis=0), local.max(axis=0)
        shift = np.where(f_hi - f_lo >= hi - lo, (lo + hi) / 2 - (f_lo + f_hi) / 2,
                         np.maximum(lo - f_lo, 0.0) - np.maximum(f_hi - hi, 0.0))
        if not np.any(np.abs(shift) > 1e-9) or np.abs(shift).max() > config.wall_push:
            return None
        dx, dy = c * shift[0] - s * shift[1], s * shift[0] + c * shift[1]
        return replace(o, pose=(o.pose[0] + dx, o.pose[1] + dy, *o.pose[2:]))
    return None


def _beside_walls(b: ObjectState, bottom: float, heights: list[float]) -> list[float]:
    """``heights`` of b's surfaces under an object, less a walled supporter's rim tops when
    the object's bottom is below b's walled floor: it stands beside the tray, whose class
    model may be larger than the tray itself, and not on its rims (an object across a rim
    lies at the rim's height)."""
    if not walled(b):
        return heights
    floors = [s.z for s in world_surfaces(b.cls, b.pose, b.size) if s.walled]
    if not floors or bottom >= min(floors) - 0.002:
        return heights
    return [z for z in heights if any(abs(z - f) < 1e-9 for f in floors)]


def _snap(angle: float, tol: float) -> float:
    k = round(angle / (math.pi / 2))
    return k * math.pi / 2 if abs(angle - k * math.pi / 2) <= tol else angle


def _over_container(out: dict[str, ObjectState], oid: str) -> bool:
    """Whether ``oid``'s footprint centre lies over a container's footprint (it may lean in it)."""
    centre = footprint(out[oid].pose, out[oid].size).centroid
    return any(b.id != oid and b.cls in CONTAINER_CLASSES and footprint(b.pose, b.size).contains(centre)
               for b in out.values())


def settle(objects: Sequence[ObjectState], movable: set[str], config: BeliefGraphConfig = BeliefGraphConfig(),
           ) -> list[ObjectState]:
    """The resting-pose projection of the module docstring, for the ids in ``movable``."""
    out = {o.id: o for o in objects}
    order = sorted(movable & set(out), key=lambda i: z_range(out[i].pose, out[i].size)[0])
    for tid in order:                               # trays and plates first: where what they hold says
        if not _over_container(out, tid):           # a spoon leans in a bowl
            out[tid] = laid_flat(out[tid])
        if out[tid].cls in CONTAINER_CLASSES:       # a bowl on its side beside the coke it holds
            out[tid] = upright_under(out, tid, config)
        if walled(out[tid]):
            out[tid] = fit_walls(out, tid, config)
        elif flat(out[tid]):
            out[tid] = under_standing(out, tid, config)
            out[tid] = fit_under(out, tid, config)
        else:                                       # a fork under a can's estimate (levelled first)
            out[tid] = clear_of_standing(out, tid, config)
    # two passes: what stands in a container but was estimated below the container's bottom
    # comes first bottom-up, and is raised to the floor the container settled to on the second
    for oid in order + order:
        o = out[oid]
        r, p = _snap(o.pose[3], config.snap_angle), _snap(o.pose[4], config.snap_angle)
        o = replace(o, pose=(o.pose[0], o.pose[1], o.pose[2], r, p, o.pose[5]))
        fa = footprint(o.pose, o.size)
        bottom = z_range(o.pose, o.size)[0]
        inside = False
        best = None
        # a tray's rims are 2-6 cm high, its model's 2 cm: fitted to the rims it sits high
        drop = config.drop + (config.rim_slack if walled(o) else 0.0)
        fall = None
        for b in out.values():
            if b.id == oid:
                continue
            fb = footprint(b.pose, b.size)
            if not fa.intersects(fb) or fa.intersection(fb).area <= 1e-6:
                continue
            b_bottom, b_top = z_range(b.pose, b.size)
            found = _container_floor(b, o, bottom, config)
            if found is not None:                   # in the container (partly hidden by its wall)
                inside = True
                floor, (sx, sy) = found
                o = replace(o, pose=(o.pose[0] + sx, o.pose[1] + sy, *o.pose[2:]))
                if bottom < floor:
                    o = replace(o, pose=(o.pose[0], o.pose[1], o.pose[2] + floor - bottom, *o.pose[3:]))
                if _round(o.cls):                   # a cylinder's yaw is not seen: the container's
                    o = replace(o, pose=(*o.pose[:5], b.pose[5]))
                break
            # a supporter lies below (support is acyclic); only behind a rim (a walled surface:
            # a tray's floor) may the estimate have sunk below the supporter's bottom -- a bowl
            # never rests on the spoon in it, nor a tray on the plate it holds
            if b_bottom >= bottom + (config.hidden_sink if walled(b) else -0.003):
                continue
            if not fb.contains(fa.centroid):
                continue                            # it rests on what is under its centre
            pushed = _into_walls(o, b, bottom, config)
            if pushed is not None:                  # standing inside a tray's rims
                o = pushed
                fa = footprint(o.pose, o.size)
            for s in _beside_walls(b, bottom, _surfaces_under(b, fa, 0.0)):
                if bottom - drop <= s <= bottom + config.sink and (best is None or s > best):
                    best = s
                if bottom - config.max_fall <= s <= bottom + config.sink and (fall is None or s > fall):
                    fall = s
        best = best if best is not None else fall
        if not inside and best is not None:
            o = replace(o, pose=(o.pose[0], o.pose[1], o.pose[2] + best - bottom, *o.pose[3:]))
        out[oid] = o
    return [out[o.id] for o in objects]


def _supports(a: ObjectState, b: ObjectState, rel: str, tol: float) -> bool:
    """Whether b may still be a's supporter (``rel`` on | in) within ``tol``."""
    fa, fb = footprint(a.pose, a.size), footprint(b.pose, b.size)
    if not fa.intersects(fb) or fa.intersection(fb).area <= 1e-6:
        return False
    a_bottom = z_range(a.pose, a.size)[0]
    b_bottom, b_top = z_range(b.pose, b.size)
    if rel == "in":
        return b_bottom - tol < a_bottom < b_top + tol and fb.buffer(tol).contains(fa.centroid)
    if not fb.buffer(tol).contains(fa.centroid):   # it rests on what is under its centre
        return False                                 # (a plate knocked off a tray may still overlap it)
    return any(abs(a_bottom - z) <= tol for z in _surfaces_under(b, fa, tol))


def _gap(a: ObjectState, b: ObjectState) -> float | None:
    """The least |a's bottom - z| over b's support surfaces under a's footprint centre
    (:func:`_surfaces_under`, no tolerance); None when b has none there."""
    fa = footprint(a.pose, a.size)
    heights = _surfaces_under(b, fa, 0.0)
    bottom = z_range(a.pose, a.size)[0]
    return min((abs(bottom - z) for z in heights), default=None)


def _rests_lower(a: ObjectState, strict: ObjectState | None, prior: ObjectState) -> bool:
    """Whether the belief's geometry explains ``a`` resting on its strict supporter (another
    object than the one believed before) better than on ``prior``: a surface of the strict
    supporter lies under a's footprint centre closer to a's bottom than any of prior's.  A coke
    knocked off a tray stands on the table beside it, its centre a few cm off the tray and its
    bottom within the hysteresis tolerance of the tray's rim tops: the table explains it, the
    robot's own place does not (the action's effect is not confirmed by what it sees)."""
    if strict is None or strict.id == prior.id:
        return False
    mine = _gap(a, strict)
    if mine is None:
        return False
    before = _gap(a, prior)
    return before is None or mine < before


def hysteresis_graph(objects: Sequence[ObjectState], kind: str, rooms: Sequence[Room] = (),
                     prior: Sequence[Relation] | None = None,
                     config: BeliefGraphConfig = BeliefGraphConfig()) -> SceneGraph:
    """The scene graph of ``objects`` with the hysteresis of the module docstring."""
    strict = compute_scene_graph(objects, kind, rooms)
    if not prior:
        return strict
    by_id = {o.id: o for o in objects}
    supporter = dict(strict.supporter)
    for rel, a, b in prior:
        if rel not in ("on", "in") or a not in by_id or b not in by_id or supporter.get(a) == b:
            continue
        chain, cur = set(), b                       # keep support acyclic
        while cur is not None and cur not in chain:
            chain.add(cur)
            cur = supporter.get(cur)
        if a in chain:
            continue
        if _supports(by_id[a], by_id[b], rel, config.support_tol) and not _rests_lower(
                by_id[a], by_id.get(strict.supporter.get(a) or ""), by_id[b]):
            supporter[a] = b
    prior_near = {frozenset((a, b)) for rel, a, b in prior if rel == "near"}
    ids = sorted(by_id)
    prints = {i: footprint(by_id[i].pose, by_id[i].size) for i in ids}
    g = nx.DiGraph()
    for o in objects:
        g.add_node(o.id, cls=o.cls, pose=tuple(o.pose), size=tuple(o.size))
    relations: list[Relation] = []
    for a, b in supporter.items():
        if b is None:
            continue
        if b not in g:
            g.add_node(b, cls="Floor")
        rel = "in" if by_id.get(b) is not None and by_id[b].cls in CONTAINER_CLASSES else "on"
        g.add_edge(a, b, relation=rel)
        relations.append((rel, a, b))
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            if supporter.get(a) is None or supporter.get(a) != supporter.get(b):
                continue
            gap = prints[a].distance(prints[b])
            limit = NEAR_GAP + (config.near_tol if frozenset((a, b)) in prior_near else 0.0)
            if gap <= limit + 1e-6:
                g.add_edge(a, b, relation="near")
                relations.append(("near", a, b))
    held_up = {b for b in supporter.values() if b is not None}
    clear = sorted(i for i in ids if i not in held_up)
    return SceneGraph(graph=g, relations=sorted(relations), clear=clear, rooms=dict(strict.rooms),
                      supporter=supporter)


def apply_action(relations: Sequence[Relation], name: str, args: Sequence[str]) -> list[Relation]:
    """The relations the robot believes after its own successful action (its effect):
    ``pick`` removes the object's relations; ``place_on``/``place_in`` give it its new
    supporter; ``place_near`` puts it on the anchor's supporter, near the anchor."""
    obj = args[0]
    rest = [r for r in relations if obj not in (r[1], r[2]) or (r[0] in ("on", "in") and r[2] == obj)]
    if name == "place_on":
        rest.append(("on", obj, args[1]))
    elif name == "place_in":
        rest.append(("in", obj, args[1]))
    elif name == "place_near":
        anchor = args[1]
        sup = next((r for r in rest if r[0] in ("on", "in") and r[1] == anchor), None)
        if sup is not None:
            rest.append((sup[0], obj, sup[2]))
        rest.append(("near", *sorted((obj, anchor))))
    return sorted(set(rest))
