"""Collision-free arm transit over a set table (seed 3.5.3: pick and place need a
collision-free arm trajectory, not only a collision-free grasp or place pose).

Two kinds of motion leave the hand's neighbourhood:

- **joint-space moves** of the empty hand (to the pre-grasp pose, to the stowed pose): the
  straight line in joint space is checked at samples every ``joint_step`` rad
  (:func:`joint_path_clear`, the hand and forearm against every body); when it would
  touch something the hand first rises straight up and comes over at a height above
  everything (:func:`approach_path`, :func:`rise_path`);
- **carrying** the held object across at the transit height, a pure translation: the
  object's footprint F sweeps the convex hull of F at both ends of each straight segment.
  Any object whose top reaches above the carried bottom is an obstacle; the gripper's
  reference point must stay out of the configuration-space obstacles, the Minkowski sums
  O (+) (-F) (convex: the hull of all vertex differences). :func:`carry_route` returns the
  straight line when it is free, else the shortest path of the visibility graph over the
  obstacles' vertices (Lozano-Perez and Wesley's planner, vectorised over all segments).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Point, Polygon

from srp_kb.scene.geometry import footprint, z_range

if TYPE_CHECKING:
    from srp_kb.sim.world import World


@dataclass(frozen=True)
class CarryConfig:
    """Clearances (m) of a carried object, the check spacing of joint moves (rad), the
    gripper heights (world z, highest first) tried to pass above everything, and the
    horizontal reach band (distance from the base centre) where route waypoints may lie."""

    margin: float = 0.012
    z_margin: float = 0.015
    joint_step: float = 0.12
    high: tuple[float, ...] = (1.32, 1.27, 1.22, 1.17)
    reach: tuple[float, float] = (0.30, 0.85)
    #: the vertices of the configuration-space obstacles are taken this far outside them
    vertex_out: float = 0.004


def obstacles(world: World, bottom_z: float, exclude: set[str], cfg: CarryConfig | None = None) -> list[Polygon]:
    """Footprints (grown by ``cfg.margin``) of the objects whose top reaches above
    ``bottom_z - cfg.z_margin``, other than the held one and those in ``exclude``."""
    cfg = cfg or CarryConfig()
    out = []
    for s in world.object_states():
        if s.id in exclude or s.id == world.held:
            continue
        if z_range(s.pose, s.size)[1] > bottom_z - cfg.z_margin:
            out.append(footprint(s.pose, s.size).buffer(cfg.margin, join_style="mitre"))
    return out


def c_obstacles(obs: list[Polygon], held_rel: np.ndarray) -> list[Polygon]:
    """Configuration-space obstacles of a translating footprint: for each (convex) obstacle
    O, the points r where ``held_rel + r`` meets O, i.e. the hull of o - h over all vertices.

    :param held_rel: [M, 2] the carried footprint's vertices relative to the gripper point.
    """
    out = []
    for o in obs:
        ov = np.asarray(o.exterior.coords)[:-1]                        # [K, 2]
        pts = (ov[:, None, :] - held_rel[None, :, :]).reshape(-1, 2)  # [K * M, 2]
        out.append(MultiPoint(pts).convex_hull)
    return out


def segments_clear(a: np.ndarray, b: np.ndarray, cobs: list[Polygon]) -> np.ndarray:
    """[E] whether each segment a[i] -> b[i] (arrays [E, 2]) misses every obstacle."""
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    ok = np.ones(len(a), dtype=bool)
    for c in cobs:
        ok &= ~shapely.intersects(segs, c)
    return ok


def carry_route(start: np.ndarray, goal: np.ndarray, held_rel: np.ndarray, obs: list[Polygon],
                base_xy: np.ndarray | None = None, cfg: CarryConfig | None = None) -> list[np.ndarray] | None:
    """Gripper xy waypoints from ``start`` to ``goal`` (the goal last, the start left out)
    along which the footprint ``held_rel`` (relative to the gripper, [M, 2]) keeps clear of
    the obstacle footprints ``obs``; None when no route exists. Obstacles the footprint
    already overlaps at the start or the goal (the support it is lifted from or put by) are
    left out. Waypoints stay within ``cfg.reach`` of ``base_xy`` when given."""
    cfg = cfg or CarryConfig()
    start, goal = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    cobs = [c for c in c_obstacles(obs, held_rel)
            if not c.contains(Point(*start)) and not c.contains(Point(*goal))]
    if segments_clear(start[None], goal[None], cobs)[0]:
        return [goal]
    verts = [np.asarray(c.buffer(cfg.vertex_out, join_style="mitre").exterior.coords)[:-1] for c in cobs]
    nodes = np.concatenate([start[None], goal[None], *verts])          # [N, 2]
    keep = np.ones(len(nodes), dtype=bool)
    inside = np.zeros(len(nodes), dtype=bool)
    for c in cobs:
        inside |= shapely.contains_xy(c, nodes[:, 0], nodes[:, 1])
    keep[2:] = ~inside[2:]
    if base_xy is not None:
        d = np.hypot(nodes[:, 0] - base_xy[0], nodes[:, 1] - base_xy[1])
        keep[2:] &= (d[2:] >= cfg.reach[0]) & (d[2:] <= cfg.reach[1])
    nodes = nodes[keep]
    n = len(nodes)
    i, j = np.triu_indices(n, k=1)
    ok = segments_clear(nodes[i], nodes[j], cobs)
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    w = np.hypot(*(nodes[i[ok]] - nodes[j[ok]]).T)
    graph = csr_matrix((np.concatenate([w, w]), (np.concatenate([i[ok], j[ok]]), np.concatenate([j[ok], i[ok]]))),
                       shape=(n, n))
    dist, pred = shortest_path(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    out, k = [], 1
    while k != 0:
        out.append(nodes[k].copy())
        k = int(pred[k])
    return out[::-1]


def held_rel_at(pose: tuple[float, ...], size: tuple[float, float, float], grip_xy: np.ndarray) -> np.ndarray:
    """[4, 2] the footprint corners of an object at ``pose`` relative to the gripper xy."""
    return np.asarray(footprint(pose, size).exterior.coords)[:-1] - np.asarray(grip_xy, dtype=float)[:2]


# -- joint-space moves of the empty hand ---------------------------------------------------------

def joint_path_clear(world: World, waypoints: list[np.ndarray], ignore: set[int] | None = None,
                     opening: float | None = None, cfg: CarryConfig | None = None,
                     links: tuple[str, ...] | None = None) -> bool:
    """Whether the hand and forearm (or the named ``links``) stay clear of every body (but
    ``ignore``) along the joint-space path from the current configuration through
    ``waypoints`` (as :func:`srp_kb.sim.arm.move_path` runs it), checked every
    ``cfg.joint_step`` rad."""
    from srp_kb.sim.arm import CHAIN, HAND_LINKS, _unwrap, collides

    cfg = cfg or CarryConfig()
    q = world.robot.joint_positions(CHAIN)
    for w in waypoints:
        w = _unwrap(np.asarray(w, dtype=float), q, world.robot)
        n = max(1, math.ceil(float(np.abs(w - q).max()) / cfg.joint_step))
        for k in range(1, n + 1):
            if collides(world, q + (w - q) * k / n, ignore or set(), opening, links=links or HAND_LINKS):
                return False
        q = w
    return True


def _line_up(world: World, quat: np.ndarray, cfg: CarryConfig) -> list[np.ndarray]:
    """IK waypoints straight up from the gripper's position to the highest of ``cfg.high``
    reachable with orientation ``quat`` (empty when it is already that high or none is)."""
    from srp_kb.sim.arm import CHAIN, ik_of

    pos, _ = world.robot.link_pose("gripper_link")
    ik = ik_of(world)
    for z in cfg.high:
        if z <= pos[2] + 0.02:
            return []
        n = max(1, math.ceil((z - float(pos[2])) / 0.05))
        q, out = world.robot.joint_positions(CHAIN), []
        for k in range(1, n + 1):
            q = ik.solve(np.array([pos[0], pos[1], pos[2] + (z - pos[2]) * k / n]), quat, current=q)
            if q is None:
                break
            out.append(q)
        else:
            return out
    return []


def rise_path(world: World, cfg: CarryConfig | None = None) -> list[np.ndarray]:
    """Waypoints that lift the hand straight up (its orientation kept) above everything,
    for a hand that is low over the table before a joint-space move."""
    cfg = cfg or CarryConfig()
    _, quat = world.robot.link_pose("gripper_link")
    return _line_up(world, np.asarray(quat), cfg)


def approach_path(world: World, q_pre: np.ndarray, quat: np.ndarray, opening: float | None = None,
                  ignore: set[int] | None = None, cfg: CarryConfig | None = None) -> list[np.ndarray]:
    """Joint waypoints from the current configuration to ``q_pre`` (a top-down pose with
    orientation ``quat`` above a grasp): the direct joint move when it is clear, else up
    from where the hand is, over to a high pose above the target, and straight down."""
    from srp_kb.sim.arm import ik_of

    cfg = cfg or CarryConfig()
    if joint_path_clear(world, [q_pre], ignore, opening, cfg):
        return [q_pre]
    up = rise_path(world, cfg)
    ik = ik_of(world)
    pos = np.asarray(ik.fk(np.asarray(q_pre), world.robot.base_pose())[0])
    best: list[np.ndarray] | None = None
    for z in cfg.high:
        if z <= pos[2] + 0.02:
            break
        q_hi = ik.solve(np.array([pos[0], pos[1], z]), quat, current=up[-1] if up else q_pre)
        if q_hi is None:
            continue
        down, q = [], q_hi
        n = max(1, math.ceil((z - float(pos[2])) / 0.05))
        for k in range(1, n + 1):
            q = ik.solve(np.array([pos[0], pos[1], z + (pos[2] - z) * k / n]), quat, current=q)
            if q is None:
                break
            down.append(q)
        else:
            route = [*up, q_hi, *down[:-1], q_pre]
            if best is None:
                best = route
            if _clear_from(world, up, [q_hi], ignore, opening, cfg):
                return route
    return best or [*up, q_pre]


def _clear_from(world: World, up: list[np.ndarray], rest: list[np.ndarray], ignore: set[int] | None,
                opening: float | None, cfg: CarryConfig) -> bool:
    """Whether the joint move from the end of ``up`` (or from now) through ``rest`` is clear."""
    from srp_kb.sim.arm import CHAIN

    if not up:
        return joint_path_clear(world, rest, ignore, opening, cfg)
    robot, cid = world.robot, world.client.id
    import pybullet as p

    idx = [robot.joints[n].index for n in CHAIN]
    saved = p.getJointStates(robot.body, idx, physicsClientId=cid)
    for i, v in zip(idx, up[-1], strict=True):
        p.resetJointState(robot.body, i, float(v), physicsClientId=cid)
    try:
        return joint_path_clear(world, rest, ignore, opening, cfg)
    finally:
        for i, st in zip(idx, saved, strict=True):
            p.resetJointState(robot.body, i, st[0], st[1], physicsClientId=cid)


#: stow routes (:mod:`srp_kb.sim.arm` poses), preferred first: down beside the left, beside
#: the right, raised at either side
STOW_ROUTES: tuple[tuple[str, ...], ...] = (
    ("HIGH", "HIGH_SIDE", "SIDE"), ("HIGH", "HIGH_SIDE_RIGHT", "SIDE_RIGHT"), ("HIGH", "HIGH_SIDE"),
    ("HIGH", "HIGH_SIDE_RIGHT"))


def clear_stow(world: World, cfg: CarryConfig | None = None) -> list[np.ndarray]:
    """The joint waypoints of the first route of :data:`STOW_ROUTES` along which no arm link
    touches a body (:func:`joint_path_clear` with :data:`srp_kb.sim.arm.ARM_LINKS`): an
    object just put down beside the base, where the lowered elbow passes, is swept off the
    table otherwise (gen_14); ``[HIGH]`` alone where every route touches something."""
    from srp_kb.sim import arm

    for route in STOW_ROUTES:
        path = [np.array(getattr(arm, name)) for name in route]
        if joint_path_clear(world, path, cfg=cfg, links=arm.ARM_LINKS):
            return path
    return [np.array(arm.HIGH)]
