"""Semantic Robot Programming at the table: teach a goal by demonstration, do it from any
start (seed 3.3, 3.4.2, 3.5.3, 3.6.2), closed loop.

``teach``: perceive the goal scene, derive its scene graph (3.4.2), store the goal
relations as a task in the KB. ``do``: perceive the start, plan with PDDL (3.5.3),
execute each action with the Fetch primitives, re-observe after every action and replan
when the remaining plan no longer reaches the goal from what is seen (a slipped grasp, a
knocked-off object), then verify the goal against the simulator's ground truth. Every
observation step goes into the KB in one transaction (objects and relation observations,
the memories of GOP). Without ``oracle`` the robot perceives with DIGEST through a belief
tracker (``srp_kb.tasks.tracking``): a full perception at the start and after a failure,
cheap updates after its own successful actions; the perceived and the ground-truth scene
graphs of each step both go into the KB, the perceived one with its likelihood.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from srp_kb.errors import InputError, PlanningError
from srp_kb.kb import KnowledgeBase, ObjectRecord, RelationObservation, TaskRecord
from srp_kb.planning import DEFAULT_PLANNER, Action, PlanResult, build_problem, check_planner, solve
from srp_kb.planning.problem import PlanningProblem
from srp_kb.planning.problem import catalog_kind as kind_of
from srp_kb.planning.symbolic import SymbolicState
from srp_kb.scene import load_scene
from srp_kb.scene.graph import ObjectState, SceneGraph, compute_scene_graph
from srp_kb.sim import manipulation
from srp_kb.sim.arm import ik_of
from srp_kb.sim.binding import bind, is_unbound
from srp_kb.sim.faults import FaultInjection
from srp_kb.sim.world import World
from srp_kb.tasks.clearing import NO_ROOM, clear_after
from srp_kb.tasks.identity import goal_check
from srp_kb.tasks.layout import layout_hints
from srp_kb.tasks.perception import Perception, digest_available, perceive
from srp_kb.tasks.relayout import make_room, slot_hint
from srp_kb.tasks.replan import (
    Failures,
    clear_before_fill,
    defer,
    hasten,
    kinds_of,
    left_apart,
    still_works,
    surprises,
    too_wide,
)
from srp_kb.tasks.tracking import BeliefTracker

if TYPE_CHECKING:
    from shapely.geometry import Polygon

#: one progress line per event (the CLI prints them)
Log = Callable[[str], None]
GOP_PAIRS = {"on": ("On", "Support"), "in": ("In", "Contain"), "near": ("Proximity", "Proximity")}
PLACE_RELATION = {"place_on": "on", "place_in": "in", "place_near": "near"}
#: clearings of room (moves aside) one do may make
CLEARINGS = 4


@dataclass(frozen=True)
class DoConfig:
    """Closed-loop settings: replans allowed, planner and its limit, action budget."""

    max_replans: int = 5
    planner: str = DEFAULT_PLANNER
    plan_timeout_s: float = 30.0
    max_actions: int = 60
    #: problems with at most this many movable objects try the optimal search first
    optimal_up_to: int = 10
    optimal_timeout_s: float = 10.0
    #: IK iterations (about 2 ms each, srp_kb.sim.budget) the do's motion planning may spend in
    #: all; past it no further action starts and the do ends, reported as not reached
    max_ik_work: int = 120_000


@dataclass
class Observation:
    """One observation step: what was perceived and its scene graph."""

    perception: Perception
    graph: SceneGraph
    classes: dict[str, str] = field(default_factory=dict)


def _no_log(line: str) -> None:
    return None


def _now() -> datetime:
    return datetime.now(UTC)


def _records(p: Perception, room: dict[str, str] | None = None) -> list[ObjectRecord]:
    beliefs = getattr(p, "class_belief", {}) or {}
    return [ObjectRecord(o.id, o.cls, tuple(o.pose), tuple(o.size), dict(beliefs.get(o.id) or {o.cls: 1.0}),
                         (room or {}).get(o.id), p.source, p.likelihood) for o in p.objects]


def _graph_lines(graph: SceneGraph, objects: list[ObjectState], scene: str, visit: str, which: str,
                 likelihood: float | None) -> list[str]:
    """N-Triples of one observation's scene graph under kb:perception/<visit>/<which>/
    (``perceived`` with its likelihood, or ``truth``), linked to the visit."""
    from srp_kb.kb import terms as T
    from srp_kb.scene.rdf import scene_graph_to_rdf

    base = f"{T.KB_IRI}perception/{visit}/{which}/"
    g = scene_graph_to_rdf(graph, objects, scene, base=base)
    lines = [line for line in g.serialize(format="nt").splitlines() if line.strip()]
    root = T.nt(base)
    lines.append(f"{root} {T.nt(T.srp_term('source'))} {T.lit('digest' if which == 'perceived' else 'oracle')} .")
    lines.append(f"{root} <http://www.w3.org/ns/prov#wasGeneratedBy> {T.nt(T.visit_iri(visit))} .")
    if likelihood is not None and which == "perceived":
        lines.append(f"{root} {T.nt(T.srp_term('likelihood'))} {T.lit_double(float(likelihood))} .")
    return lines


def relation_observations(graph: SceneGraph, when: datetime, visit: str, source: str) -> list[RelationObservation]:
    """Both directions of each on/in/near relation, in GOP names (On/Support, In/Contain, Proximity)."""
    out = []
    for rel, a, b in graph.relations:
        if rel in GOP_PAIRS:
            fwd, inv = GOP_PAIRS[rel]
            out.append(RelationObservation(a, b, fwd, when, visit, source))
            out.append(RelationObservation(b, a, inv, when, visit, source))
    return out


def observe(kb: KnowledgeBase | None, world: World, oracle: bool, seed: int, visit: str,
            tracker: BeliefTracker | None = None, step: tuple[str, tuple[str, ...], bool] | None = None,
            ) -> Observation:
    """Perceive, derive the scene graph, and record both in the KB in one transaction.

    With a ``tracker`` (DIGEST perception) the belief is updated after the robot's action
    ``step`` = (name, args, ok) -- a full DIGEST perception when ``step`` is None -- and its
    graph has hysteresis; the perceived and the ground-truth scene graphs both go into the
    KB, the perceived one with its likelihood."""
    if tracker is not None:
        p: Perception = tracker.full() if step is None else tracker.update(*step)
        graph = tracker.graph(p)
        # the world's side of the seam: the bodies the gripper acts on (srp_kb.sim.binding)
        p.to_world = bind(world, p.objects, held=tracker.held)
    else:
        p = perceive(world, oracle, seed)
        graph = compute_scene_graph(p.objects, world.scene.kind, world.scene.rooms)
    if kb is not None:
        with kb.transaction() as txn:
            kb.put_objects(_records(p, graph.rooms), txn=txn)
            kb.add_observations(relation_observations(graph, _now(), visit, p.source), txn=txn)
            truth = getattr(p, "ground_truth", None)
            if p.source == "digest" and truth:
                txn.add(_graph_lines(graph, list(p.objects), world.scene.name, visit, "perceived", p.likelihood))
                txn.add(_graph_lines(compute_scene_graph(truth, world.scene.kind, world.scene.rooms), list(truth),
                                     world.scene.name, visit, "truth", None))
    return Observation(p, graph, {o.id: o.cls for o in p.objects})


def _tracker(world: World, oracle: bool, seed: int) -> BeliefTracker | None:
    """DIGEST belief tracking unless oracle (or when DIGEST is not installed); the objects the
    robot expects are the scene's manifest (``perception_digest.manifest_of``)."""
    if oracle or not digest_available():
        return None
    return BeliefTracker(world, seed)


def _visit(kind: str, task: str) -> str:
    return f"{kind}_{task}_{_now().strftime('%Y%m%dT%H%M%S%f')}"


def _check_task_name(task: str) -> str:
    import re

    if not re.fullmatch(r"[a-z][a-z0-9_]*", task or ""):
        raise InputError(f"task name '{task}' must be lower-case letters, digits and _ (starting with a letter)")
    return task


def teach(kb: KnowledgeBase, scene_path: str | Path, task: str, oracle: bool = True, seed: int = 0,
          log: Log = _no_log, accept_settled: bool = False) -> dict[str, Any]:
    """Observe the goal scene and store its scene graph as task ``task``; CONTRACT ``teach`` JSON.

    A goal scene whose settled world has other relations than the file's graph is refused
    (:class:`InputError`, nothing stored) unless ``accept_settled``; the settling's warnings
    (objects moved, relations changed) and a goal with fewer relations than the settled
    world's are reported under ``warnings``."""
    _check_task_name(task)
    scene = load_scene(scene_path)
    with World.from_scene(scene, seed=seed) as world:
        warnings = list(world.settle_warnings)
        if world.settled_differs() and not accept_settled:
            changed = [w for w in warnings if w.startswith("after settling")]
            raise InputError([f"{scene_path}: the scene does not rest as written: {w}" for w in changed]
                             + [f"{scene_path}: fix the file, or pass --accept-settled to teach the settled scene"])
        obs = observe(kb, world, oracle, seed, _visit("teach", task), _tracker(world, oracle, seed))
        settled = [r for r in world.scene_graph().relations if r[0] in GOP_PAIRS]
    goal = [tuple(r) for r in obs.graph.relations if r[0] in GOP_PAIRS]
    if len(goal) < len(settled):
        warnings.append(f"the taught goal has {len(goal)} relations, the settled world {len(settled)}")
    for w in warnings:
        log(f"warning: {w}")
    objects = _records(obs.perception, obs.graph.rooms)
    record = TaskRecord(task, goal, objects, _now(), obs.perception.source, scene.name)
    kb.save_task(record)
    log(f"taught '{task}' from {scene.name}: {len(goal)} relations, {len(objects)} objects "
        f"({obs.perception.source} perception)")
    out = {"task": task, "goal": [list(g) for g in goal],
           "objects": [{"id": o.id, "class": o.cls, "pose": list(o.pose)} for o in objects],
           "perception": obs.perception.source, "warnings": warnings}
    if getattr(obs.perception, "comparison", None):
        out["comparison"] = _comparison_json(obs.perception.comparison)
    return out


def _comparison_json(c: dict[str, Any]) -> dict[str, Any]:
    return {k: ([list(r) for r in v] if k in ("matched", "extra", "missing") else v) for k, v in c.items()}


def _plan(obs: Observation, record: TaskRecord, held: str | None, cfg: DoConfig,
          prefer: list[tuple[str, str, str]] = (), failed: Failures | None = None,
          ) -> tuple[PlanningProblem, PlanResult]:
    """Plan from what is seen; objects seen wider than the gripper opens are planned as
    immovable first, and movable again where that leaves no plan (a tray tipped onto the
    plate: only moving it helps, and a tilted tray may be taken by its edge)."""
    failed = failed or Failures()
    wide = too_wide(obs.perception.objects) - failed.fixed
    # the near directions avoided after failed picks and places left apart are a preference:
    # where they leave no plan, only the failed place_near directions are avoided
    avoids = [failed.near_avoided(obs.classes), failed.near]
    for avoid in (avoids if avoids[0] != avoids[1] else avoids[:1]):
        for extra in ([wide, set()] if wide else [set()]):
            problem, result = _plan_fixed(obs, record, held, cfg, prefer, failed, failed.fixed | extra, avoid)
            if result.status == "solved":
                return problem, result
    return problem, result


def _plan_fixed(obs: Observation, record: TaskRecord, held: str | None, cfg: DoConfig,
                prefer: list[tuple[str, str, str]], failed: Failures, immovable: set[str],
                avoid: Collection[tuple[str, str]] = ()) -> tuple[PlanningProblem, PlanResult]:
    goal_classes = {o.id: o.cls for o in record.objects}
    classes = dict(obs.classes)
    fixed = {o: (kind_of(classes[o])[0], False) for o in immovable if o in classes}
    problem = build_problem(obs.graph, record.goal, classes, goal_classes, held=held, prefer_near=prefer,
                            avoid_near=avoid, avoid_place=failed.places, kinds=fixed)
    movable = sum(1 for _, mov in problem.kinds.values() if mov)
    if cfg.planner == DEFAULT_PLANNER and movable <= cfg.optimal_up_to:
        # few objects: Fast Downward's optimal search gives the fewest pick-and-places
        # (fewer chances to fail), the satisficing search is the fallback
        result = solve(problem, "fast-downward-opt", timeout=cfg.optimal_timeout_s)
        if result.status in ("solved", "unsolvable"):
            return problem, result
    return problem, solve(problem, cfg.planner, timeout=cfg.plan_timeout_s)


def _perceived_id(p: Perception, world_id: str | None) -> str | None:
    """The perceived id of a world body (the robot knows what its hand holds)."""
    if world_id is None:
        return None
    back = {w: q for q, w in p.to_world.items()}
    return back.get(world_id, world_id)


def _execute(world: World, step: Action, to_world: Callable[[str], str],
             goal: list[tuple[str, str, str]] = (), later: list[Action] = (),
             hints: Sequence[Polygon] = ()) -> tuple[bool, str]:
    """Run one plan step; a place prefers spots that also make the object's other near
    goals hold (a cycle of near goals is planned edge by edge, seed 3.5.3), then where the
    demonstration had it (``hints``, :mod:`srp_kb.tasks.layout`), and that leave room beside
    the objects the rest of the plan (``later``) still picks."""
    obj = to_world(step.args[0])
    for arg in step.args[:2]:
        if is_unbound(to_world(arg)):   # the gripper closes on nothing there (a failed action)
            return False, f"nothing at the perceived pose of '{arg}'"
    if step.name == "pick":
        res = manipulation.pick(world, obj)
    else:
        # (a near partner the rest of the plan picks will move: a spot beside where it is now
        # helps no goal and hems in its pick; it is spared room instead)
        moving = list(dict.fromkeys(a.args[0] for a in later if a.name == "pick"))
        partners = [to_world(b if a == step.args[0] else a) for r, a, b in goal
                    if r == "near" and step.args[0] in (a, b) and (b if a == step.args[0] else a) not in moving]
        res = manipulation.place(world, obj, PLACE_RELATION[step.name], to_world(step.args[1]),
                                 prefer_near=partners, spare=[to_world(o) for o in moving], hints=hints)
    return res.ok, res.reason


def do(kb: KnowledgeBase, task: str, scene_path: str | Path, oracle: bool = True, seed: int = 0,
       faults: FaultInjection | None = None, log: Log = _no_log, config: DoConfig | None = None) -> dict[str, Any]:
    """Do task ``task`` from the start scene; CONTRACT ``do`` JSON (success verified on ground truth)."""
    cfg = config or DoConfig()
    check_planner(cfg.planner)
    record = kb.task(task)
    scene = load_scene(scene_path)
    executed = replans = clearings = 0
    moves: list[tuple[Action, bool, str]] = []
    first: str | None = None      # a pick whose neighbours were moved away: first after a replan
    failed = Failures()
    first_plan: list[Action] = []
    history: list[dict[str, Any]] = []
    with World.from_scene(scene, seed=seed, faults=faults) as world:
        warnings = list(world.settle_warnings)
        for w in warnings:
            log(f"warning: {w}")
        tracker = _tracker(world, oracle, seed)
        obs = observe(kb, world, oracle, seed, _visit("do", task), tracker)
        start_comparison = getattr(obs.perception, "comparison", None)
        try:
            problem, result = _plan(obs, record, None, cfg)
        except PlanningError as exc:
            if tracker is None:
                raise
            log(f"perceiving again ({exc})")   # a missed or mislabelled object: look once more
            obs = observe(kb, world, oracle, seed, _visit("do", task), tracker)
            problem, result = _plan(obs, record, None, cfg)
        full_goal = _full_goal(problem, record)
        start_satisfied = all(obs.graph.holds(*g) for g in full_goal)
        first_plan = list(result.plan)
        log(f"plan ({result.planner}, {result.time_s:.2f} s): {len(result.plan)} actions" if result.status == "solved"
            else f"no plan: {result.reason}")
        queue = clear_before_fill(list(result.plan), obs, problem, None) if result.status == "solved" else []
        queue, relaid = make_room(queue, obs, problem, None, record, world.catalog, seed, failed, log)
        first_plan = list(queue)
        solved = result.status == "solved"
        expected = SymbolicState.from_relations(obs.graph.relations, kinds_of(obs, problem), None)
        while solved and executed < cfg.max_actions:
            if ik_of(world).work >= cfg.max_ik_work:
                log(f"planning budget spent ({ik_of(world).work} IK iterations): stopping")
                break
            if not queue:
                truth_unmet = [g for g in full_goal if not obs.graph.holds(*g)]
                if not truth_unmet or replans >= cfg.max_replans:
                    break
                queue = None  # the goal is not reached: replan below
                ok, reason = True, f"goal not yet reached: {_fmt(truth_unmet)}"
            else:
                step = queue.pop(0)
                ok, reason = _execute(world, step, obs.perception.world_id, full_goal, queue,
                                      slot_hint(relaid, step, obs.graph.supporter)
                                      + layout_hints(record, problem.matching, obs.perception.objects,
                                                     obs.graph.supporter, world.catalog, step, seed + executed,
                                                     moving=[a.args[0] for a in queue if a.name == "pick"]))
                executed += 1
                if ok:
                    with contextlib.suppress(PlanningError):
                        expected.apply(step.name, step.args)
                stood = [round(float(v), 3) for v in world.robot.base_pose()]
                history.append({"action": step.name, "args": list(step.args), "ok": ok, "reason": reason,
                                "base": stood})
                log(f"{'ok  ' if ok else 'FAIL'} {step.name}({', '.join(step.args)})" + ("" if ok else f": {reason}"))
                moves = []
                if not ok and clearings < CLEARINGS and (
                        (step.name != "pick" and reason.startswith(NO_ROOM)
                         and world.held == obs.perception.world_id(step.args[0]))
                        or (step.name == "pick" and "out of reach" in reason and world.held is None)):
                    clearings += 1
                    moves = clear_after(world, step, obs, full_goal, log)
                    for act, ok_m, why in moves:
                        executed += 1
                        history.append({"action": act.name, "args": list(act.args), "ok": ok_m, "reason": why,
                                        "base": [round(float(v), 3) for v in world.robot.base_pose()]})
                if moves and all(m[1] for m in moves):
                    queue.insert(0, step)        # room made: the step again, then the rest
                    ok = True
                    first = step.args[0] if step.name == "pick" else None
                elif not ok:
                    failed.add(step, reason)
            obs = observe(kb, world, oracle, seed + executed, _visit("do", task), tracker,
                          None if queue is None or moves else (step.name, tuple(step.args), ok))
            if tracker is not None:
                log(f"     perception: {obs.perception.event}")
            if queue is not None and ok and not moves:
                failed.apart |= left_apart(obs, step, full_goal, queue)
            held = _perceived_id(obs.perception, world.held)
            if queue is not None and moves:    # the moves aside: expected is what is seen now
                expected = SymbolicState.from_relations(obs.graph.relations, kinds_of(obs, problem), held)
            if queue is not None and ok and still_works(obs, problem, held, queue, problem.goal):
                continue
            if queue is not None and ok:
                reason = surprises(expected, obs, held) or "the rest of the plan no longer reaches the goal"
            if replans >= cfg.max_replans:
                log(f"replan limit ({cfg.max_replans}) reached")
                break
            replans += 1
            violated_now = [g for g in full_goal if not obs.graph.holds(*g)]
            try:
                problem, result = _plan(obs, record, held, cfg, prefer=violated_now, failed=failed)
            except PlanningError as exc:
                if tracker is None:
                    raise
                log(f"perceiving again ({exc})")
                obs = observe(kb, world, oracle, seed + executed, _visit("do", task), tracker)
                problem, result = _plan(obs, record, held, cfg, prefer=violated_now, failed=failed)
            full_goal = _full_goal(problem, record)
            solved = result.status == "solved"
            queue = defer(clear_before_fill(list(result.plan), obs, problem, held), failed.picks, obs,
                           problem, held) if solved else []
            queue, first = hasten(queue, first, obs, problem, held), None
            queue, relaid = make_room(queue, obs, problem, held, record, world.catalog, seed + executed, failed, log)
            expected = SymbolicState.from_relations(obs.graph.relations, kinds_of(obs, problem), held)
            log(f"replan {replans}" + (f" ({reason})" if reason else "") + ": " +
                (f"{len(queue)} actions" if solved else result.reason))
        # verified on ground truth up to a same-class permutation of ids (srp_kb.tasks.identity)
        sat, vio, _ = goal_check(full_goal, {o.id: o.cls for o in scene.objects}, world.scene_graph())
        satisfied, violated = [list(g) for g in sat], [list(g) for g in vio]
        sim_time = world.clock.t
        hand_empty = world.held is None
    # a success without an action only where the robot saw the goal already holding at the start
    success = not violated and hand_empty and (executed > 0 or start_satisfied)
    extra: dict[str, Any] = {}
    if tracker is not None:
        extra = {"perception_check": {"start": _comparison_json(start_comparison or {}),
                                      "end": _comparison_json(obs.perception.comparison)},
                 "full_perceptions": tracker.full_perceptions}
    return {**extra, "task": task, "success": success, "goal": [list(g) for g in full_goal], "satisfied": satisfied,
            "violated": violated, "plan": [a.to_json() for a in first_plan], "executed": executed,
            "replans": replans, "perception": obs.perception.source, "sim_time_s": round(sim_time, 3),
            "actions": history, "matching": problem.matching, "warnings": warnings}


def _full_goal(problem: PlanningProblem, record: TaskRecord) -> list[tuple[str, str, str]]:
    """The taught goal over start ids: the planned goal plus the near relations that
    closed a cycle (verified, though planned only through their neighbours)."""
    del record
    return sorted(set(problem.goal) | set(problem.dropped))


def _fmt(rels: list[tuple[str, str, str]]) -> str:
    return ", ".join(f"{r}({a}, {b})" for r, a, b in rels)
