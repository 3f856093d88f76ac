"""Active visual object search with SLiM (seed 5.5) and "where is X" from the belief alone.

``find`` iterates belief update (Algorithm 2) and view selection (5.5: GMMs over the target's
particles, view poses around each component, U_DS or U_HS) on the navigator's own free space
until the target is found (a target-class sighting confirmed from a second viewpoint >= 60
degrees away: :class:`models.search_confirm.Sightings`, the robot's own evidence), the 300 s
budget is spent, no reachable view has a detection probability above EPSILON, or the base
keeps failing to reach its goals. Ground truth is read only by :func:`score`, after the
search (``correct``, ``spl``). A converged belief is no reason
to stop while budget remains: its views apply negative evidence (eq. 5.2), the filter releases
an anchor that later views do not confirm, and the search moves on.

Strategies: ``uds`` (uninformed direct search: no landmarks, no eq. 5.3), ``ids`` (informed
direct search: full SLiM, U_DS), ``ihs`` (informed hybrid search: full SLiM, U_HS) and
``direct`` (the target alone, its metric prior drawn once from the remembered structure,
no landmarks during the search; 5.6.3.4).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from datetime import datetime
from typing import Any

import numpy as np
import torch

from models.gop import GopConfig
from models.search_confirm import Confirmed, Sightings
from models.search_goals import FailedGoals, LookAlikes, check_pose, fresh_view_pose, snap_goal
from models.search_views import SearchConfig
from models.slim import SlimConfig, SlimObservation
from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.model import Scene
from srp_kb.tasks.search_select import EPSILON, ViewChoice, _seen_mass, select_view  # noqa: F401 (re-exported)
from srp_kb.tasks.search_setup import (
    CONTAINER_E,
    PRIORS,
    STRATEGIES,
    SearchSetup,
    attach_free_space,
    check_choice,
    make_filter,
    oracle_path,
    prepare,
)

BUDGET_S = 300.0
LOOK_HEIGHT = 0.7  # m, where the head aims above a component mean (about table height)
MAX_MOVE_FAILURES = 8  # goals in a row the base fails to reach (each snapped once) that end a search
STOPS = ("found", "budget", "no-view", "unreachable")
#: m, how far from a target instance a confirmed find may lie and still be right (the scorer)
SCORE_RADIUS = 0.5
#: m, the farthest a check view of a sighting stands from it (inside a small object's 2.5 m
#: detection range; beyond 1.5 m the range band, and with it the detector's confusion, changes);
#: a target that may lie in an open box is checked from inside its E (CONTAINER_E), from above
CHECK_RANGE = 2.2


@dataclass
class FindResult:
    """CONTRACT ``find`` plus ``spl`` and the views taken (x, y, yaw of each)."""

    target: str
    found: bool
    object_id: str | None
    views: int
    search_time_s: float
    path_m: float
    strategy: str
    prior: str
    seed: int
    spl: float
    trace: list[tuple[float, float, float]] = field(default_factory=list)
    select_ms: list[float] = field(default_factory=list)
    env: str = "sim"
    #: why the loop ended: found | budget | no-view | unreachable (CONTRACT ``find``)
    stop: str = "budget"
    #: the target's belief when the loop ended: particles [M, 2] and weights [M] (for pictures)
    belief: tuple[Any, Any] | None = None
    #: the room the object was found in, as people name it (the human report), else None
    room: str | None = None
    #: the goals the base failed to reach (x, y)
    failed_goals: list[tuple[float, float]] = field(default_factory=list)
    #: where the robot's confirmed sighting puts the target (x, y), else None
    position: tuple[float, float] | None = None
    #: where the search started (x, y)
    start: tuple[float, float] | None = None
    #: the scorer's check (:func:`score`, ground truth, after the search): a target stands
    #: within SCORE_RADIUS of ``position``; None when not scored
    correct: bool | None = None

    @property
    def success(self) -> bool:
        """Found and, by the scorer, right (what benchmarks count)."""
        return bool(self.found and self.correct)

    def to_json(self) -> dict[str, Any]:
        belief, self.belief = self.belief, None
        try:
            out = asdict(self)
        finally:
            self.belief = belief
        for key in ("trace", "select_ms", "env", "belief", "room", "failed_goals", "position", "start", "correct"):
            out.pop(key)
        return out

    def report(self) -> list[tuple[str, str]]:
        """The human report's rows (room names, not ids)."""
        where = f"in {self.room}" if self.room else "-"
        return [("found", "yes" if self.found else "no"), ("where", where if self.found else "-"),
                ("stopped", {"found": "found it", "budget": "time budget spent",
                             "no-view": "no reachable view left that could see it",
                             "unreachable": "the base could not reach the views"}.get(self.stop, self.stop)),
                ("views", str(self.views)), ("robot time", f"{self.search_time_s:.0f} s"),
                ("path", f"{self.path_m:.1f} m")]


def ground_target(catalog: Catalog, word: str) -> str:
    """A word or class name -> the ontology class (exit 2 with did-you-mean otherwise)."""
    from srp_kb.errors import UnknownNameError

    if word in catalog.classes and not catalog.get(word).is_room:
        return word
    hits = catalog.classes_for_word(word.strip().lower())
    hits = [h for h in hits if not catalog.get(h).is_room]
    if hits:
        return hits[0]
    words = [lab for c in catalog.object_classes for lab in catalog.get(c).labels] + list(catalog.object_classes)
    raise UnknownNameError("object", word, words)


def find_in(
    setup: SearchSetup,
    env: Any,
    strategy: str,
    prior: str,
    seed: int,
    budget_s: float = BUDGET_S,
    kb_poses: Mapping[str, tuple[float, float]] | None = None,
    slim: SlimConfig | None = None,
    search: SearchConfig | None = None,
    max_views: int | None = None,
) -> FindResult:
    """Run the search loop in ``env`` (a SimSearchEnv or GeometricSearchEnv).

    View selection and the base share the env's free space (``env.grid``). A goal the base
    fails to reach is remembered (never proposed again) and snapped to the nearest reachable
    pose that still sees the aim point. The loop ends only when the target is found
    (``stop="found"``), the budget is spent (``"budget"``), no reachable view has a detection
    probability above EPSILON (``"no-view"``), or the base fails MAX_MOVE_FAILURES times in a
    row (``"unreachable"``).
    """
    from models.search_kernels import warm

    cfg = search or SearchConfig()
    setup = attach_free_space(setup, env.grid)
    warm()  # the compiled view-selection kernels, loaded before the first view is timed
    filt = make_filter(setup, strategy, prior, seed, kb_poses, slim)
    p_det = 1.0 - filt.config.p_fn
    blind = SlimObservation((0.0, 0.0), 0.0, 0.0, ())
    for _ in range(3):  # let the context potentials shape the prior before the first view
        filt.step(blind)
    if cfg.refresh:
        filt.refresh(0)
    start = env.robot_pose()
    t0 = env.t
    found, object_id = False, None
    trace: list[tuple[float, float, float]] = []
    select_ms: list[float] = []
    failed = FailedGoals()
    failures = 0
    stop = "budget"
    rng_t = setup.objects[0].range_m
    check_range = CONTAINER_E if setup.boxed else CHECK_RANGE
    lookalikes = LookAlikes(setup.target_cls, env.detector.config.confusions)
    sightings = Sightings(setup.target_cls, lookalikes.classes)
    confirmed: Confirmed | None = None
    while env.t - t0 < budget_s and (max_views is None or len(trace) < max_views):
        x, y, _ = env.robot_pose()
        tic = time.process_time()  # CPU time (a shared machine)
        field_ = setup.map.distance_field((x, y))
        second = None
        checking = False
        while second is None and (place := sightings.next_check()) is not None:
            second = fresh_view_pose(setup.map, (x, y), (place.x, place.y), place.looked, check_range, cfg.hfov,
                                     failed)
            if second is None and check_range < CHECK_RANGE:  # no fresh near bin: the far band
                second = fresh_view_pose(setup.map, (x, y), (place.x, place.y), place.looked, CHECK_RANGE,
                                         cfg.hfov, failed)
            aim_xy = (place.x, place.y)
            if second is None:
                sightings.skip(drop=True)  # no reachable pose sees it from a new viewpoint bin
            checking = second is not None
        while second is None and (sighting := lookalikes.next_check()) is not None:
            second = check_pose(setup.map, (x, y), sighting, rng_t, cfg.hfov, failed)
            aim_xy = (sighting[0], sighting[1])
        if second is not None:  # a second look at a sighting, from another viewpoint
            (sx, sy), yaw = second
            xy, aim = torch.tensor([sx, sy]), torch.tensor(aim_xy)
            select_ms.append((time.process_time() - tic) * 1000)
        else:
            choice = select_view(setup, filt, strategy, field_, cfg, failed, p_det)
            select_ms.append((time.process_time() - tic) * 1000)
            if choice is None:
                stop = "no-view"
                break
            xy, yaw, aim = choice.xy, choice.yaw, choice.aim
        d_nav = float(setup.map.lookup(field_, xy.reshape(1, 2))[0])
        moved = env.move_to(float(xy[0]), float(xy[1]), yaw, d_nav)
        if not moved:
            failed.add(xy)
            snapped = snap_goal(setup.map, env.robot_pose()[:2], (float(xy[0]), float(xy[1])),
                                (float(aim[0]), float(aim[1])), rng_t, cfg.hfov, failed)
            if snapped is not None:
                (sx, sy), yaw = snapped
                xy = torch.tensor([sx, sy])
                moved = env.move_to(sx, sy, yaw, d_nav)
                if not moved:
                    failed.add(xy)
        if not moved:
            if checking:
                sightings.skip(drop=False)  # that check is spent; another side may be tried
            failures += 1
            if failures >= MAX_MOVE_FAILURES:
                stop = "unreachable"
                break  # the base cannot reach the views the belief asks for
            continue
        failures = 0
        report = env.observe((float(aim[0]), float(aim[1]), LOOK_HEIGHT))
        trace.append((float(xy[0]), float(xy[1]), yaw))
        if env.t - t0 > budget_s:
            break  # the view ended past the budget: what it shows comes too late
        confirmed = sightings.add(report.observation)  # the raw detections: the robot's evidence
        if confirmed is not None:
            found, stop = True, "found"
            object_id = name_found(setup, (confirmed.x, confirmed.y))
            break
        filt.step(lookalikes.filter(report.observation))
        if cfg.refresh:  # the unanchored target: the prior mass drains wherever the robot looked
            filt.refresh(0)
    elapsed = min(env.t - t0, budget_s)
    belief = (filt.particles[0].detach().cpu().numpy().copy(), filt.weights[0].detach().cpu().numpy().copy())
    room = None
    if confirmed is not None:
        room = room_at(setup.scene, (confirmed.x, confirmed.y))
    return FindResult(setup.target_cls, found, object_id, len(trace), round(elapsed, 2), round(env.path_m, 2),
                      strategy, prior, seed, 0.0, trace, select_ms, stop=stop, belief=belief,
                      room=room, failed_goals=[tuple(map(float, g)) for g in failed.goals.tolist()],
                      position=(confirmed.x, confirmed.y) if confirmed is not None else None,
                      start=(float(start[0]), float(start[1])))


def name_found(setup: SearchSetup, xy: tuple[float, float]) -> str | None:
    """The scene id of a confirmed find, from what the robot is told, not where things are:
    the one instance of the class the scene lists, else the listed instance with a given
    (not hidden) pose within SCORE_RADIUS of ``xy``, else the first hidden one."""
    ids = setup.target_ids
    if len(ids) <= 1:
        return ids[0] if ids else None
    hidden = [i for i in ids if i in setup.scene.placements]
    fixed = [i for i in ids if i not in setup.scene.placements]
    for i in fixed:
        p = setup.scene.object(i).pose
        if math.hypot(p[0] - xy[0], p[1] - xy[1]) <= SCORE_RADIUS:
            return i
    return hidden[0] if hidden else None


def score(result: FindResult, setup: SearchSetup) -> FindResult:
    """The scorer (benchmarks, tests, the ``spl`` figure): reads the world's ground truth
    after the search, which never does. ``correct``: a target instance stands within
    SCORE_RADIUS of the confirmed position; ``spl`` (success weighted by path length) from
    the shortest travel to a pose seeing that instance."""
    result.correct = False
    result.spl = 0.0
    if not result.found or result.position is None:
        return result
    px, py = result.position
    near = [(math.hypot(setup.truth[i][0] - px, setup.truth[i][1] - py), i) for i in setup.target_ids]
    near = [n for n in near if n[0] <= SCORE_RADIUS]
    if not near:
        return result
    result.correct = True
    true_id = min(near)[1]
    start = result.start if result.start is not None else (px, py)
    best = oracle_path(setup, start, true_id)
    if math.isfinite(best):
        result.spl = round(best / max(result.path_m, best, 1e-9) if best > 0 else 1.0, 3)
    return result


def room_at(scene: Scene, xy: tuple[float, float]) -> str | None:
    """The room a point lies in, as people name it ("the lounge", "conference room 2")."""
    from shapely.geometry import Point, Polygon

    here = next((r for r in scene.rooms if Polygon(r.polygon).contains(Point(xy[0], xy[1]))), None)
    if here is None:
        return None
    cat = get_catalog()
    label = cat.get(here.cls).labels[0] if here.cls in cat.classes and cat.get(here.cls).labels else here.cls.lower()
    same = [r.id for r in scene.rooms if r.cls == here.cls]
    return f"the {label}" if len(same) == 1 else f"{label} {same.index(here.id) + 1}"


def find(
    kb: Any,
    scene: Scene,
    target: str,
    strategy: str = "ihs",
    prior: str = "unknown",
    seed: int = 0,
    *,
    env: str = "sim",
    budget_s: float = BUDGET_S,
    gop: GopConfig | None = None,
    now: datetime | None = None,
    catalog: Catalog | None = None,
    resolve: bool = True,
    gui: bool = False,
) -> FindResult:
    """``srp find``: sample the world's hidden placements with ``seed``, then search for ``target``.

    ``env="sim"`` runs the pybullet Fetch; ``env="geometric"`` the fast stand-in (benchmarks).
    """
    from srp_kb.scene.loader import resolve_placements

    catalog = catalog or get_catalog()
    check_choice("strategy", strategy, STRATEGIES)
    check_choice("prior", prior, PRIORS)
    target_cls = ground_target(catalog, target)
    world_scene = resolve_placements(scene, np.random.default_rng(seed)) if resolve and scene.placements else scene
    setup = prepare(world_scene, catalog, target_cls, strategy, kb, now, gop)
    kb_poses = _kb_poses(kb, setup)
    torch.manual_seed(seed)
    if env == "geometric":
        from srp_kb.tasks.search_env import GeometricSearchEnv

        environment: Any = GeometricSearchEnv(world_scene, catalog, setup.map, seed)
        setup = attach_free_space(setup, environment.grid)
    else:
        from srp_kb.sim.world import World
        from srp_kb.tasks.search_env import SimSearchEnv

        environment = SimSearchEnv(World.from_scene(world_scene, gui=gui, seed=seed), catalog, seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the tensors are small: intra-op threads only add contention
    try:
        result = find_in(setup, environment, strategy, prior, seed, budget_s, kb_poses)
    finally:
        torch.set_num_threads(threads)
        environment.close()
    result.env = env
    return score(result, setup)  # after the search: the scorer's fields (correct, spl) only


def _kb_poses(kb: Any, setup: SearchSetup) -> dict[str, tuple[float, float]]:
    """Landmark poses the KB holds (a mapped building), used as the known priors."""
    if kb is None:
        return {}
    ids = {o.id for o in setup.objects[1:]}
    try:
        return {r.id: (float(r.pose[0]), float(r.pose[1])) for r in kb.objects() if r.id in ids}
    except Exception:  # noqa: BLE001 - an unreadable KB only loses the prior
        return {}


_SCENE_REL = {"In": "in", "On": "on", "Proximity": "near"}
