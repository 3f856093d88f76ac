"""Pick and place with the simulated Fetch (issue 3 section 6).

``pick``: a top-down grasp solved by IK with joint limits (torso included) and verified by
FK, an approach from above, fingers closing until both touch the object, a fixed constraint
created at contact, a lift. The object moves only through physics contact until then.
``place``: place poses sampled so that on / in / near will hold, a descent, release, settle,
and a check against the ground-truth scene graph; a few samples are retried.
Expected failures return ``PrimitiveResult(ok=False, reason)``; they never raise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from shapely.geometry import Polygon

from srp_kb.errors import InputError, UnknownNameError
from srp_kb.scene.geometry import z_range
from srp_kb.sim.arm import (
    CHAIN,
    ArmConfig,
    collides,
    move_gripper,
    move_path,
    stow,
    top_down,
    unstow,
)
from srp_kb.sim.budget import Budget, EffortConfig, ik_budget
from srp_kb.sim.carry import approach_path, joint_path_clear, rise_path
from srp_kb.sim.faults import after_primitive, should_slip
from srp_kb.sim.fetch import MAX_OPENING
from srp_kb.sim.grasps import GraspFrame, fingers_cut, grasp_candidates, grasp_frame
from srp_kb.sim.place_motion import FINGER_HANG, ik_above, line_ik, transit_z
from srp_kb.sim.place_motion import plan_place as _plan_place
from srp_kb.sim.place_poses import PlaceConfig, sample_place_poses, tight, yaw_options
from srp_kb.sim.primitive import PrimitiveResult
from srp_kb.sim.reach import reposition_base
from srp_kb.sim.release import let_go, rejoin
from srp_kb.sim.world import World

RELATIONS = ("on", "in", "near")


@dataclass(frozen=True)
class GraspConfig:
    """Grasp and place geometry (m, N) of the top-down grasp."""

    pregrasp: float = 0.12        # approach from this far above the grasp point
    lift: float = 0.15
    clearance: float = 0.035      # opening beyond the object's width
    inner_clearance: float = 0.016  # ... when the object lies in a container (fingers inside)
    tight_clearance: float = 0.008  # ... the last resort beside a rim or a neighbour
    force: float = 40.0           # finger effort while grasping
    below_top: float = 0.028      # grasp point below the object's top (pads span +-0.03)
    above_bottom: float = 0.034   # ... and at least this far above its bottom
    line_step: float = 0.04       # Cartesian waypoint spacing of approach and lift
    tilt_raise: float = 0.004     # a tilted approach's lower fingertip: grasp this much higher
    tip_clearance: float = 0.004  # fingertips above the supporting surface (flat objects' retry)
    release_drop: float = 0.012   # object bottom above the surface at release
    place_tries: int = 3
    settle_time: float = 1.0


def _fail(world: World, t0: float, reason: str) -> PrimitiveResult:
    return PrimitiveResult(False, reason, world.clock.t - t0)


def _check_object(world: World, obj_id: str) -> None:
    if obj_id not in world.bodies:
        raise UnknownNameError("object", obj_id, world.bodies)


def _run(world: World, path: list[np.ndarray]) -> bool:
    return move_path(world, path, ArmConfig())[0]


def _attach(world: World, obj_id: str) -> None:
    robot, cid, uid = world.robot, world.client.id, world.bodies[obj_id]
    st = p.getLinkState(robot.body, robot.gripper_link, physicsClientId=cid)
    obj_pos, obj_orn = p.getBasePositionAndOrientation(uid, physicsClientId=cid)
    inv_pos, inv_orn = p.invertTransform(st[0], st[1])
    rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
    c = p.createConstraint(robot.body, robot.gripper_link, uid, -1, p.JOINT_FIXED, (0, 0, 0),
                           rel_pos, (0, 0, 0), rel_orn, (0, 0, 0, 1), physicsClientId=cid)
    p.changeConstraint(c, maxForce=400, physicsClientId=cid)
    world.grasp_constraint = c
    world.held = obj_id


def _detach(world: World) -> None:
    if world.grasp_constraint is not None:
        p.removeConstraint(world.grasp_constraint, physicsClientId=world.client.id)
    world.grasp_constraint = None
    world.held = None


def _settle(world: World, seconds: float) -> None:
    steps = world.settle(max_steps=int(seconds / world.client.time_step))
    world.clock.advance(steps * world.client.time_step, "settle")


def _plan_grasp(world: World, frame: GraspFrame, z: float, cfg: GraspConfig, z_transit: float | None = None,
                obj_id: str | None = None, clearance: float | None = None,
                ) -> tuple[list[np.ndarray], np.ndarray, float] | None:
    """Joint path: above the grasp point at the transit height, then straight down to it; the
    hand must stay clear of everything but the object on the way down (checked every other
    waypoint and at the grasp), and the open fingers must not cut into the object itself."""
    cur = world.robot.joint_positions(CHAIN)
    uid = world.bodies[obj_id] if obj_id else None
    ignore = {uid} if uid is not None else set()
    z_hi = max(z + cfg.pregrasp, z_transit or 0.0)
    cands = grasp_candidates(world, obj_id, frame) if obj_id else [(frame.centre, y, w, 0.0) for y, w in frame.yaws]
    room = cfg.clearance if clearance is None else clearance
    for point, yaw, width, tilt in cands:
        opening = min(MAX_OPENING, width + room)
        quat = top_down(yaw, tilt)
        grasp = np.array([point[0], point[1], z + (cfg.tilt_raise if tilt else 0.0)])
        # straight down, or for a tilted approach along it: the pre-grasp point lies back
        # along the approach axis, the line from above it comes in on the slant
        back = -np.array([math.sin(tilt) * math.cos(yaw), math.sin(tilt) * math.sin(yaw), -math.cos(tilt)])
        pre = grasp + back * cfg.pregrasp
        found = ik_above(world, pre[:2], pre[2], max(pre[2], z_hi), quat, cur)
        if found is None:
            continue
        q_pre, z_pre = found
        down = line_ik(world, np.array([pre[0], pre[1], z_pre]), grasp, quat, q_pre, cfg.line_step)
        if down is None:
            continue
        # the fingers opened wide first; beside a rim or a neighbour, opened just enough
        for gap in dict.fromkeys(min(opening, width + c) for c in (room, cfg.inner_clearance, cfg.tight_clearance)):
            if uid is not None and fingers_cut(world, down[-1], uid, gap):
                continue
            if not any(collides(world, q, ignore, gap) for q in [*down[-1:], *down[-3::-2]]):
                return [q_pre, *down], quat, gap
    return None


def pick(world: World, obj_id: str, config: GraspConfig | None = None) -> PrimitiveResult:
    """Grasp ``obj_id`` from above and lift it (see the module docstring)."""
    _check_object(world, obj_id)
    res = _pick(world, obj_id, config or GraspConfig())
    if res.ok:
        after_primitive(world)
    return res


def _pick(world: World, obj_id: str, cfg: GraspConfig) -> PrimitiveResult:
    t0 = world.clock.t
    if world.held is not None:
        return _fail(world, t0, f"already holding '{world.held}'")
    if obj_id in world.static_ids:
        return _fail(world, t0, f"'{obj_id}' is furniture and cannot be picked")
    frame = grasp_frame(world, obj_id)
    if frame.width > MAX_OPENING - 0.002:
        return _fail(world, t0, f"'{obj_id}' is {frame.width:.3f} m across, wider than the gripper opens")
    bottom, top = z_range(world.pose_of(obj_id), world.sizes[obj_id])
    z = max(top - cfg.below_top, bottom + cfg.above_bottom)
    unstow(world)
    rejoin(world, force=True)          # the hand is away from what it let go of
    support = world.scene_graph().supporter.get(obj_id)
    inside = support is not None and support in world.classes and world.catalog.is_container(world.classes[support])
    clearance = cfg.inner_clearance if inside else cfg.clearance
    z_t = transit_z(world, FINGER_HANG, {obj_id})

    def plan_now(z_transit: float | None) -> tuple[list[np.ndarray], np.ndarray, float] | None:
        # the fingertips hang FINGER_HANG below the grasp point: for a flat object, a grasp a
        # little higher keeps them off the surface it rests on (a tray floor, the table)
        for z_grasp in dict.fromkeys((z, max(z, bottom + FINGER_HANG + cfg.tip_clearance))):
            found = _plan_grasp(world, frame, z_grasp, cfg, z_transit, obj_id, clearance)
            if found is not None:
                return found
        return None

    eff = EffortConfig()
    with ik_budget(world, eff.primitive) as budget:    # planning only: the motions are not cut short
        plan = plan_now(z_t)
        if plan is None:
            moved = reposition_base(world, frame.centre[:2], lambda: plan_now(None) is not None, eff.stands,
                                    eff.stand)
            plan = (plan_now(z_t) or plan_now(None)) if moved else None
    if plan is None:
        return _fail(world, t0, f"'{obj_id}' is out of reach (no collision-free IK solution for a grasp"
                     " from above)" + _spent(budget))
    path, quat, opening = plan
    uid = world.bodies[obj_id]
    move_gripper(world, opening)
    # to the pre-grasp pose without sweeping through the neighbours (srp_kb.sim.carry)
    if not _run(world, approach_path(world, path[0], quat, opening)) or not _run(world, path[1:]):
        _retreat(world, quat, z_t)
        return _fail(world, t0, f"arm blocked on the way to '{obj_id}'")
    touched, _ = move_gripper(world, 0.0, force=cfg.force, contact_body=uid)
    if not touched:
        move_gripper(world, opening)
        _retreat(world, quat, z_t)
        return _fail(world, t0, f"no contact: the fingers closed without touching '{obj_id}'")
    _attach(world, obj_id)
    world.grasps += 1
    z0 = world.pose_of(obj_id)[2]
    grip_z = float(world.robot.link_pose("gripper_link")[0][2])
    z_lift = max(grip_z + cfg.lift, transit_z(world, grip_z - bottom + 0.01, {obj_id}))
    lifted = _retreat(world, quat, z_lift, slip=should_slip(world), min_rise=cfg.lift)
    rise = world.pose_of(obj_id)[2] - z0
    if world.held != obj_id or not lifted or rise < 0.5 * cfg.lift:
        _detach(world)
        move_gripper(world, opening)
        _settle(world, cfg.settle_time)
        return _fail(world, t0, f"slipped: '{obj_id}' fell out of the gripper during the lift")
    return PrimitiveResult(True, f"holding '{obj_id}'", world.clock.t - t0)


def _retreat(world: World, quat: np.ndarray, z_to: float, slip: bool = False, min_rise: float = 0.05) -> bool:
    """Move the gripper straight up to height ``z_to`` (the highest reachable of ``z_to`` and
    lower, at least ``min_rise``); with ``slip`` the grasp gives way as the lift starts (after
    the first waypoint, a few centimetres up, as a real slipping grasp does)."""
    start, _ = world.robot.link_pose("gripper_link")
    cur = world.robot.joint_positions(CHAIN)
    path = None
    # at the edge of the reach a full rise may be out of IK reach: a shorter one still lifts it clear
    for z in [*np.linspace(max(z_to, start[2] + min_rise), start[2] + min_rise, 3), start[2] + 0.6 * min_rise]:
        path = line_ik(world, start, np.array([start[0], start[1], z]), quat, cur, GraspConfig().line_step)
        if path is not None:
            break
    if path is None:
        return False
    if slip and world.held is not None:  # the injected fault: the grasp gives way
        half = 1
        if not move_path(world, path[: max(half, 1)])[0]:
            return False
        _detach(world)
        move_gripper(world, MAX_OPENING, max_time=0.3)
        path = path[max(half, 1):] or path[-1:]
    return move_path(world, path)[0]


def place(world: World, obj_id: str, relation: str, target_id: str,
          config: GraspConfig | None = None, place_config: PlaceConfig | None = None,
          prefer_near: Sequence[str] = (), keep_away: Sequence[str] = (),
          spare: Sequence[str] = (), hints: Sequence[Polygon] = ()) -> PrimitiveResult:
    """Put the held ``obj_id`` ``relation`` ("on" | "in" | "near") ``target_id``; places that
    also leave it near the objects of ``prefer_near`` are tried first; with ``keep_away`` it
    is put out of the way of those objects (a move aside that clears room there); places that
    leave room beside the objects of ``spare`` (to be picked later) come first; ``hints``:
    world footprints where the demonstration had it (:mod:`srp_kb.tasks.layout`), tried first."""
    _check_object(world, obj_id)
    _check_object(world, target_id)
    if relation not in RELATIONS:
        raise InputError(f"unknown relation '{relation}'; use one of {', '.join(RELATIONS)}")
    cfg = config or GraspConfig()
    t0 = world.clock.t
    if world.held != obj_id:
        return _fail(world, t0, f"not holding '{obj_id}'" + (f" (holding '{world.held}')" if world.held else ""))
    if target_id == obj_id:
        return _fail(world, t0, f"cannot place '{obj_id}' {relation} itself")
    container = world.catalog.is_container(world.classes[target_id])
    if relation == "in" and not container:
        return _fail(world, t0, f"'{target_id}' is not a container; place on it instead")
    if relation == "on" and container:
        return _fail(world, t0, f"'{target_id}' is a container; place in it instead")
    return _place(world, obj_id, relation, target_id, cfg, place_config, prefer_near, keep_away, spare,
                  () if keep_away else hints)


def _place(world: World, obj_id: str, relation: str, target_id: str, cfg: GraspConfig,
           place_config: PlaceConfig | None, prefer_near: Sequence[str], keep_away: Sequence[str],
           spare: Sequence[str], hints: Sequence[Polygon] = ()) -> PrimitiveResult:
    """The place's tries (see :func:`place`); their planning shares one budget
    (:class:`~srp_kb.sim.budget.EffortConfig`), the motions are not cut short by it."""
    t0 = world.clock.t
    eff = EffortConfig()
    spent = 0
    for attempt in range(cfg.place_tries):
        if attempt and world.held != obj_id:
            regrasp = _pick(world, obj_id, cfg)
            if not regrasp.ok:
                return _fail(world, t0, f"'{obj_id}' did not end {relation} '{target_id}' and the regrasp failed:"
                             f" {regrasp.reason}")
        plan = None
        with ik_budget(world, eff.primitive - spent) as budget:
            # a crowded spot: the tight clearances last (PlaceConfig.tight), from here, then other stands
            for pc in (place_config, tight(place_config)):
                def plan_now(pc: PlaceConfig | None = pc) -> tuple[list[np.ndarray], np.ndarray, float] | None:
                    return _plan_place(world, obj_id, relation, target_id, cfg, pc, prefer_near, keep_away, spare,
                                       hints)

                plan = plan_now()
                if plan is None:
                    moved = reposition_base(world, _stand_near(world, obj_id, relation, target_id, pc, keep_away, hints),
                                            lambda: plan_now() is not None, eff.stands, eff.stand)
                    plan = plan_now() if moved else None
                if plan is not None or budget.exhausted:
                    break
        spent += budget.spent
        if plan is None:
            return _fail(world, t0, f"no reachable free place {relation} '{target_id}' for '{obj_id}'"
                         + _spent(budget))
        path, quat, z_t = plan
        if not _run(world, path):
            _retreat(world, quat, z_t)
            continue
        move_gripper(world, min(MAX_OPENING, _held_width(world) + cfg.clearance), max_time=0.6)
        _detach(world)
        # a pad stuck on the object would carry it up (srp_kb.sim.release)
        let_go(world, world.bodies[obj_id])
        _retreat(world, quat, transit_z(world, FINGER_HANG, set()))
        _stow(world)
        rejoin(world)
        _settle(world, cfg.settle_time)
        if world.scene_graph().holds(relation, obj_id, target_id):
            after_primitive(world)
            return PrimitiveResult(True, f"'{obj_id}' {relation} '{target_id}'", world.clock.t - t0)
    return _fail(world, t0, f"'{obj_id}' did not end {relation} '{target_id}' after {cfg.place_tries} tries")


def _spent(budget: Budget) -> str:
    return f" (planning budget of {budget.limit - budget.start} IK iterations spent)" if budget.exhausted else ""


def _stand_near(world: World, obj_id: str, relation: str, target_id: str, pc: PlaceConfig | None,
                keep_away: Sequence[str], hints: Sequence[Polygon] = ()) -> np.ndarray:
    """Where the base should stand near: the target, or for a move aside (on a table whose
    centre may lie beyond any stand's reach) the closest free spot out of the way; with
    ``hints`` on a large surface (the table), the first demonstrated spot."""
    if keep_away:
        spots = sample_place_poses(world, obj_id, relation, target_id, yaw_options(world.pose_of(obj_id)[5]), pc,
                                   keep_away=keep_away)
        if spots:
            return np.array(spots[0][:2])
    if hints and relation != "near" and target_id in world.static_ids:
        return np.array([hints[0].centroid.x, hints[0].centroid.y])
    return np.array(world.pose_of(target_id)[:2])


def _stow(world: World) -> bool:
    """Stow the arm; a hand low over the table rises straight up first when the joint move
    to :data:`~srp_kb.sim.arm.HIGH` would sweep it through something."""
    from srp_kb.sim.arm import HIGH

    if not joint_path_clear(world, [np.array(HIGH)], opening=world.robot.gripper_opening()):
        up = rise_path(world)
        if up:
            _run(world, up)
    return stow(world)


def _held_width(world: World) -> float:
    return world.robot.gripper_opening()
