"""Hidden supporters from the support model (used by :func:`srp_kb.tasks.belief_graph.settle`).

A tray or a plate under what it holds is mostly hidden from the head camera, so its DIGEST
estimate is the least certain one; where it must be follows from what stands on it
(:mod:`srp_kb.scene.support`): every object standing within a tray's walls lies inside them
(``fit_walls``), and an object standing at a plate's top height rests on the plate
(``fit_under``).  Both move the supporter in its plane by the least shift that explains
what it holds, within a bound of the ``BeliefGraphConfig``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from srp_kb.scene.catalog import CONTAINER_CLASSES, get_catalog
from srp_kb.scene.geometry import footprint, z_range
from srp_kb.scene.graph import ObjectState
from srp_kb.scene.support import is_upright

if TYPE_CHECKING:
    from srp_kb.tasks.belief_graph import BeliefGraphConfig


def walled(b: ObjectState) -> bool:
    """Whether upright b has a walled support surface (a tray's inner floor)."""
    if not is_upright(b.pose):
        return False
    try:
        return any(w.walled for w in get_catalog().support_surfaces(b.cls, tuple(b.size)))
    except (KeyError, ValueError, LookupError):
        return False


def thin_surface(b: ObjectState) -> bool:
    """Whether b is of a thin supporter class (a plate, a tray: at most 3 cm high)."""
    try:
        return get_catalog().is_surface(b.cls) and b.size[2] <= 0.03 and not get_catalog().get(b.cls).is_landmark
    except (KeyError, ValueError, LookupError):
        return False


def laid_flat(b: ObjectState) -> ObjectState:
    """A thin supporter (a plate, a tray) or a thin, long object (a fork, :func:`thin_long`)
    estimated on its edge laid on its face about the same bounding-box centre: seen only at
    its ends beside what it holds, DIGEST may fit a plate standing up, and a fork's depth
    differs from the table's by little more than its width on edge; neither rests so at a
    table (its long axis keeps its heading)."""
    if is_upright(b.pose) or not (thin_surface(b) or thin_long(b)):
        return b
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", b.pose[3:6]).as_matrix()
    centre = np.asarray(b.pose[:3], dtype=float) + rot[:, 2] * b.size[2] / 2
    x_level = math.hypot(rot[0, 0], rot[1, 0]) > 0.3      # the long (x) axis is not vertical
    axis = rot[:, 0] if x_level else rot[:, 1]
    yaw = math.atan2(axis[1], axis[0]) - (0.0 if x_level else math.pi / 2)
    return replace(b, pose=(float(centre[0]), float(centre[1]), float(centre[2] - b.size[2] / 2), 0.0, 0.0, yaw))


def fit_walls(out: dict[str, ObjectState], tid: str, config: BeliefGraphConfig) -> ObjectState:
    """Walled supporter ``tid`` (a tray) moved in its plane so that what stands inside its
    walls lies within them: a tray under what it holds is mostly hidden, so its estimate is
    the least certain one, and the support model says where it must be -- every object whose
    footprint centre is over the walled floor and whose bottom is below the rims stands on
    that floor, within the walls.  The shift (tray frame, per axis at most ``tray_push``) is
    the smallest that fits all of them (the middle of the conflicting bounds when none does);
    objects wider than the floor do not constrain it."""
    t = out[tid]
    if not is_upright(t.pose):
        return t
    try:
        walls = [w for w in get_catalog().support_surfaces(t.cls, tuple(t.size)) if w.walled and w.hole is None]
    except (KeyError, ValueError, LookupError):
        return t
    if not walls:
        return t
    w = walls[0]
    lo, hi = np.asarray(w.centre) - np.asarray(w.half), np.asarray(w.centre) + np.asarray(w.half)
    t_bottom, t_top = z_range(t.pose, t.size)
    c, s = math.cos(t.pose[5]), math.sin(t.pose[5])
    rot = np.array([[c, -s], [s, c]])
    inside = []
    for o in out.values():
        if o.id == tid:
            continue
        bottom = z_range(o.pose, o.size)[0]
        if not (t_bottom - config.sink <= bottom < t_top):
            continue
        local = (np.asarray(footprint(o.pose, o.size).exterior.coords)[:-1] - np.asarray(t.pose[:2])) @ rot
        centre = local.mean(axis=0)
        if np.all(centre >= lo) and np.all(centre <= hi):
            inside.append(local)
    if not inside:
        return t
    f_lo = np.array([x.min(axis=0) for x in inside])            # [N, 2] extents in the tray frame
    f_hi = np.array([x.max(axis=0) for x in inside])
    fits = np.all(f_hi - f_lo < hi - lo, axis=1)
    if not fits.any():
        return t
    return shifted(t, rot, (f_hi[fits] - hi).max(axis=0), (f_lo[fits] - lo).min(axis=0), config.tray_push)


def flat(b: ObjectState) -> bool:
    """Whether upright b is a thin surface without walls (a plate): what stands on it hides it."""
    if not is_upright(b.pose) or b.size[2] > 0.03:
        return False
    try:
        return get_catalog().is_surface(b.cls) and not walled(b)
    except (KeyError, ValueError, LookupError):
        return False


def under_standing(out: dict[str, ObjectState], pid: str, config: BeliefGraphConfig) -> ObjectState:
    """Thin surface ``pid`` (a plate) put under an upright object its estimate runs into:
    a plate hidden under a cup is seen only at its ends, and DIGEST may fit it at the cup's
    height; two bodies cannot share a volume, and the plate is the hidden one.  When the
    plate's bottom lies between the object's bottom (less ``sink``) and its top and the
    footprints overlap by ``stand_overlap`` of the object's, the plate's top is put at the
    object's bottom (the lowest such object): what then rests on it follows from ``settle``."""
    t = out[pid]
    t_bottom = z_range(t.pose, t.size)[0]
    ft = footprint(t.pose, t.size)
    best = None
    for o in out.values():
        if o.id == pid or flat(o) or not is_upright(o.pose):
            continue
        o_bottom, o_top = z_range(o.pose, o.size)
        if not (o_bottom - config.sink < t_bottom < o_top) or t_bottom <= o_bottom - 0.003:
            continue
        fo = footprint(o.pose, o.size)
        if fo.area <= 0 or ft.intersection(fo).area < config.stand_overlap * fo.area:
            continue
        best = o_bottom if best is None else min(best, o_bottom)
    if best is None:
        return t
    return replace(t, pose=(*t.pose[:2], t.pose[2] + best - z_range(t.pose, t.size)[1], *t.pose[3:]))


def fit_under(out: dict[str, ObjectState], pid: str, config: BeliefGraphConfig) -> ObjectState:
    """Thin surface ``pid`` (a plate) moved in its plane under what stands on it: an object
    whose bottom is nearer the plate's top than its bottom (within ``drop`` above it) and
    whose footprint centre is within ``plate_push`` of the plate's footprint rests on the
    plate -- nothing else holds it at that height -- and the plate, hidden under it, is the
    less certain estimate.  The shift (plate frame, per axis at most ``plate_push``) is the
    smallest that puts every such centre ``plate_margin`` inside the plate's footprint (the
    middle of the conflicting bounds when none does)."""
    t = out[pid]
    bottom_t, top_t = z_range(t.pose, t.size)
    c, s = math.cos(t.pose[5]), math.sin(t.pose[5])
    rot = np.array([[c, -s], [s, c]])
    half = np.maximum(np.asarray(t.size[:2]) / 2 - config.plate_margin, 0.0)
    centres = []
    for o in out.values():
        if o.id == pid:
            continue
        bottom = z_range(o.pose, o.size)[0]
        if not ((bottom_t + top_t) / 2 < bottom <= top_t + config.drop):
            continue
        fa = footprint(o.pose, o.size)
        local = (np.array([fa.centroid.x, fa.centroid.y]) - np.asarray(t.pose[:2])) @ rot
        if np.all(np.abs(local) <= half + config.plate_push) and fa.area < 0.8 * t.size[0] * t.size[1]:
            centres.append(local)
    if not centres:
        return t
    pts = np.array(centres)
    return shifted(t, rot, (pts - half).max(axis=0), (pts + half).min(axis=0), config.plate_push)


def shifted(t: ObjectState, rot: np.ndarray, s_min: np.ndarray, s_max: np.ndarray, push: float) -> ObjectState:
    """``t`` moved in its plane by the smallest shift (its own frame ``rot``, per axis within
    [s_min, s_max], the middle of the bounds where they conflict) clipped to ``push``."""
    shift = np.where(s_min <= s_max, np.clip(0.0, s_min, s_max), (s_min + s_max) / 2)
    shift = np.clip(shift, -push, push)
    if not np.any(np.abs(shift) > 1e-9):
        return t
    dx, dy = rot @ shift
    return replace(t, pose=(t.pose[0] + dx, t.pose[1] + dy, *t.pose[2:]))


#: a thin, long object stands at most this high (m) with a footprint this many times as long
#: as wide (a knife, a fork, a remote; not a cereal box)
THIN_HEIGHT, THIN_ASPECT = 0.03, 2.5


def thin_long(b: ObjectState) -> bool:
    """Whether b's size is a thin, long object's (``THIN_HEIGHT``, ``THIN_ASPECT``: a knife,
    a fork, a remote), not a supporter class: its depth differs from the surface's by a
    centimetre or two, so its estimate is the least certain of what lies around it."""
    if b.size[2] > THIN_HEIGHT:
        return False
    lo, hi = sorted(float(v) for v in b.size[:2])
    try:
        return hi >= THIN_ASPECT * max(lo, 1e-6) and not get_catalog().is_surface(b.cls)
    except (KeyError, ValueError, LookupError):
        return False


def thin_object(b: ObjectState) -> bool:
    """Whether b is a thin, long object (:func:`thin_long`) lying flat."""
    return is_upright(b.pose) and thin_long(b)


def level(b: ObjectState, tol: float) -> ObjectState:
    """``b`` with roll and pitch within ``tol`` of a quarter turn snapped to it (as settle does)."""
    def snap(a: float) -> float:
        k = round(a / (math.pi / 2))
        return k * math.pi / 2 if abs(a - k * math.pi / 2) <= tol else a

    return replace(b, pose=(*b.pose[:3], snap(b.pose[3]), snap(b.pose[4]), b.pose[5]))


def _standing(out: dict[str, ObjectState], config: BeliefGraphConfig, skip: str) -> Iterator[ObjectState]:
    """The leveled objects of ``out`` other than ``skip`` that stand upright, are neither flat
    nor walled, and are known movable classes (no landmarks): what can stand on or in another."""
    for o in (level(v, config.snap_angle) for v in out.values()):
        if o.id == skip or not is_upright(o.pose) or flat(o) or walled(o):
            continue
        try:
            if get_catalog().get(o.cls).is_landmark:
                continue
        except (KeyError, ValueError, LookupError):
            continue
        yield o


def clear_of_standing(out: dict[str, ObjectState], tid: str, config: BeliefGraphConfig) -> ObjectState:
    """Thin object ``tid`` (a fork) moved out from under an upright object whose estimate
    stands on it or through it, or floats over it (its bottom from the fork's bottom to
    ``max_fall`` above the fork's top: it would fall onto it; their footprints overlapping;
    roll and pitch levelled as settle does; not a container: the fork may lie in it): a can
    does not stand on a fork, two bodies cannot
    share a volume, and the fork is the less certain estimate.  The shift is the least, along
    either of the fork's own axes, that clears every such footprint, at most ``thin_push``;
    none when no such shift exists (the fork is left where it is)."""
    t = out[tid]
    lt = level(t, config.snap_angle)
    if not thin_object(lt):
        return t
    t_bottom, t_top = z_range(lt.pose, lt.size)
    ft = footprint(lt.pose, lt.size)
    blockers = []
    for o in _standing(out, config, tid):
        if thin_object(o):
            continue
        o_bottom = z_range(o.pose, o.size)[0]
        if not (t_bottom - 0.003 <= o_bottom <= t_top + config.max_fall):
            continue                                 # not at the fork's height, nor over it
        fo = footprint(o.pose, o.size)
        if o.cls in CONTAINER_CLASSES:
            continue                                 # the fork may lie in it (settle's container fit)
        if ft.intersects(fo) and ft.intersection(fo).area > 1e-6:
            blockers.append(np.asarray(fo.exterior.coords)[:-1])
    if not blockers:
        return t
    c, s = math.cos(t.pose[5]), math.sin(t.pose[5])
    axes = np.array([[c, s], [-s, c]])                       # the fork's own x, y in the world
    corners = np.asarray(ft.exterior.coords)[:-1]
    best = None
    for axis in axes:
        mine = corners @ axis
        for sign in (1.0, -1.0):
            # the least shift along sign*axis that puts the fork beyond every blocker (convex)
            need = max(float((b @ axis).max() - mine.min()) if sign > 0 else float(mine.max() - (b @ axis).min())
                       for b in blockers)
            if best is None or need < best[0]:
                best = (need, sign * axis)
    need, direction = best
    if need > config.thin_push:
        return t
    dx, dy = direction * (need + 0.002)
    return replace(t, pose=(t.pose[0] + dx, t.pose[1] + dy, *t.pose[2:]))


def upright_under(out: dict[str, ObjectState], cid: str, config: BeliefGraphConfig) -> ObjectState:
    """Container ``cid`` (a bowl, a mug) estimated on its side stood upright under an
    upright object standing in its estimate's volume (footprints overlapping by
    ``stand_overlap`` of the object's; the container's footprint centre no farther from the
    object's than an upright container holding it could stand -- its inner radius less the
    object's half width -- for the rim DIGEST saw is the ring about the container's axis (round 9's
    gen_10: a mug fitted on its side 2.9 cm off a sprite's axis, 10 cm from where it stands, is
    not taken to hold it); the object's bottom within the container's height
    range, less ``sink``) whose two smaller sides fit its inner floor (a spoon leans in a mug): a bowl holding a coke is seen only at
    its rim around the coke, and DIGEST may fit it on its side beside it (round 8's gen_45);
    two bodies cannot share a volume, and the container, mostly hidden, is the less certain
    estimate -- the object stands in it (the support model).  The inner floor's centre goes
    under the object's footprint centre, the floor (``support_area(..., "in")``) at the
    object's bottom; what then rests where follows from ``settle``."""
    c = out[cid]
    if c.cls not in CONTAINER_CLASSES or is_upright(level(c, config.snap_angle).pose):
        return c
    try:
        area = get_catalog().support_area(c.cls, tuple(c.size), "in")
    except (KeyError, ValueError, LookupError):
        return c
    inner = 2.0 * (area.radius if area.radius is not None else min(area.half))
    fc = footprint(c.pose, c.size)
    c_bottom, c_top = z_range(c.pose, c.size)
    best = None
    for o in _standing(out, config, cid):
        if o.cls in CONTAINER_CLASSES:
            continue
        fo = footprint(o.pose, o.size)
        o_bottom = z_range(o.pose, o.size)[0]
        if not (c_bottom - config.sink <= o_bottom <= c_top) or sorted(o.size)[1] > inner + 1e-9:
            continue
        if fo.area <= 0 or fc.intersection(fo).area < config.stand_overlap * fo.area:
            continue
        if fo.centroid.distance(fc.centroid) > inner / 2 - min(o.size[:2]) / 2:
            continue                                 # the rim seen around it is centred where it could hold it
        if best is None or o_bottom < best[0]:
            best = (o_bottom, fo.centroid.x, fo.centroid.y)
    if best is None:
        return c
    o_bottom, ox, oy = best
    yaw = float(c.pose[5])
    cy, sy = math.cos(yaw), math.sin(yaw)
    x = ox - (cy * area.centre[0] - sy * area.centre[1])
    y = oy - (sy * area.centre[0] + cy * area.centre[1])
    return replace(c, pose=(float(x), float(y), float(o_bottom - area.height), 0.0, 0.0, yaw))


def off_rest(seen: ObjectState, out: dict[str, ObjectState], tid: str, lift: float, tilt: float) -> bool:
    """Whether DIGEST saw thin, long object ``tid`` (:func:`thin_long`; ``out``: the settled
    belief) off its rest: its estimate ``seen`` tilted more than ``tilt`` from flat, or its
    box's lowest point more than ``lift`` above its settled bottom.  Its depth is the
    surface's within 1-2 cm, so a fit that explains something else -- a tall tray rim the class
    model lacks, a can's side -- may win (round 8's gen_28, gen_35, gen_47: a knife or fork
    fitted on its edge 7-8 cm up, or leaning on a 5.5 cm rim, 6-12 cm from where it lies);
    laid flat there, its pose is still that fit's.  Not over a container (a spoon leans in a mug)."""
    t = out[tid]
    if not thin_long(t):
        return False
    centre = footprint(t.pose, t.size).centroid
    if any(b.id != tid and b.cls in CONTAINER_CLASSES and footprint(b.pose, b.size).contains(centre)
           for b in out.values()):
        return False
    from scipy.spatial.transform import Rotation

    up = abs(float(Rotation.from_euler("xyz", seen.pose[3:6]).as_matrix()[2, 2]))
    return math.acos(min(up, 1.0)) > tilt or z_range(seen.pose, seen.size)[0] - z_range(t.pose, t.size)[0] > lift
