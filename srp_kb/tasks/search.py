"""Active visual object search with SLiM (seed 5.5) and "where is X" from the belief alone.

``find`` iterates belief update (Algorithm 2) and view selection (5.5: GMMs over the target's
particles, view poses around each component, U_DS or U_HS) until the target is detected (and
the detection really came from it: ``Detection.truth``), the belief has converged (six views
in a row at the same spot without a detection), no view is feasible, or 300 s of simulated
time have passed.

Strategies: ``uds`` (uninformed direct search: no landmarks, no eq. 5.3), ``ids`` (informed
direct search: full SLiM, U_DS), ``ihs`` (informed hybrid search: full SLiM, U_HS) and
``direct`` (the target alone, its metric prior drawn once from the remembered structure,
no landmarks during the search; 5.6.3.4).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from datetime import datetime
from typing import Any

import numpy as np
import torch

from models.gop import RELATIONS, GopConfig
from models.search_views import (
    SearchConfig,
    fit_gmms,
    utilities,
    view_candidates,
    view_mass,
    visible_pairs,
    with_omega,
)
from models.slim import SlimConfig, SlimObservation
from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.model import Scene
from srp_kb.tasks.search_setup import (
    PRIORS,
    STRATEGIES,
    SearchSetup,
    check_choice,
    make_filter,
    oracle_path,
    prepare,
)

BUDGET_S = 300.0
LOOK_HEIGHT = 0.7  # m, where the head aims above a component mean (about table height)
MAX_MOVE_FAILURES = 5  # navigation failures in a row that end a search
CONVERGED_VIEWS = 6  # views in a row at one spot, with a compact belief and no detection: converged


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
    #: why the loop ended: found | timeout | converged | no-view | unreachable
    stop: str = "timeout"
    #: the target's belief when the loop ended: particles [M, 2] and weights [M] (for pictures)
    belief: tuple[Any, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        belief, self.belief = self.belief, None
        try:
            out = asdict(self)
        finally:
            self.belief = belief
        for key in ("trace", "select_ms", "env", "stop", "belief"):
            out.pop(key)
        return out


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


def select_view(setup: SearchSetup, filt: Any, strategy: str, dist_field: torch.Tensor, cfg: SearchConfig) -> tuple:
    """The best view (xy, yaw, aim point) by U_DS / U_HS; None when nothing is feasible."""
    hybrid = strategy == "ihs" and len(setup.objects) > 1
    mix = fit_gmms(filt.particles[:1], filt.weights[:1], cfg.k_max, cfg.em_iterations, cfg.max_std)
    views = view_candidates(setup.map, mix, 0, setup.objects[0].range_m, dist_field, cfg)
    if views.xy.shape[0] == 0:
        return None
    if cfg.omega == "mass":
        views = with_omega(views, view_mass(setup.map, views, filt.particles[0], filt.weights[0],
                                            setup.objects[0].range_m, cfg.hfov))
    if hybrid and cfg.omega == "mass":
        u = utilities(views, cfg)
        top = torch.topk(u, min(cfg.hybrid_candidates, u.shape[0])).indices
        reps = filt.representatives(cfg.hybrid_points)[1:]  # [L, C, 2]
        n_l, c, _ = reps.shape
        ranges = filt.range[1:].repeat_interleave(c)
        seen = visible_pairs(setup.map, views.xy[top], views.yaw[top], cfg.hfov, reps.reshape(-1, 2), ranges)
        mass = seen.reshape(top.shape[0], n_l, c).float().mean(-1)  # [C', L]: landmark j's mass in view
        # a landmark already localised has nothing left to explore: weight by its spread (<= 1 m)
        mean = (filt.particles[1:] * filt.weights[1:].unsqueeze(-1)).sum(1, keepdim=True)
        spread = (((filt.particles[1:] - mean) ** 2).sum(-1) * filt.weights[1:]).sum(1).sqrt()
        co = filt.cooccur[0, 1:] * spread.clamp_max(1.0)
        bonus = (co.unsqueeze(0) * mass).max(1).values
        u = torch.full_like(u, -1e9).index_put_((top,), u[top] + cfg.beta * bonus)
    elif hybrid:
        co = filt.cooccur[0, 1:]
        lm = fit_gmms(filt.particles[1:], filt.weights[1:], cfg.k_max_landmarks, cfg.em_iterations, cfg.max_std)
        u = utilities(views, cfg, True, setup.map, lm.means, lm.weights, filt.range[1:], co)
    else:
        u = utilities(views, cfg)
    k = int(u.argmax())
    return views.xy[k], float(views.yaw[k]), views.target[k]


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
    """Run the search loop in ``env`` (a SimSearchEnv or GeometricSearchEnv)."""
    cfg = search or SearchConfig()
    filt = make_filter(setup, strategy, prior, seed, kb_poses, slim)
    blind = SlimObservation((0.0, 0.0), 0.0, 0.0, ())
    for _ in range(3):  # let the context potentials shape the prior before the first view
        filt.step(blind)
    start = env.robot_pose()
    t0 = env.t
    found, object_id = False, None
    trace: list[tuple[float, float, float]] = []
    select_ms: list[float] = []
    recent: list[torch.Tensor] = []
    failures = 0
    stop = "timeout"
    while env.t - t0 < budget_s and (max_views is None or len(trace) < max_views):
        x, y, _ = env.robot_pose()
        tic = time.process_time()  # CPU time (a shared machine)
        field_ = setup.map.distance_field((x, y))
        choice = select_view(setup, filt, strategy, field_, cfg)
        select_ms.append((time.process_time() - tic) * 1000)
        if choice is None:
            stop = "no-view"
            break
        xy, yaw, aim = choice
        d_nav = float(setup.map.lookup(field_, xy.reshape(1, 2))[0])
        if not env.move_to(float(xy[0]), float(xy[1]), yaw, d_nav):
            failures += 1
            if failures >= MAX_MOVE_FAILURES:
                stop = "unreachable"
                break  # the base cannot reach the views the belief asks for
            filt.step(blind)
            continue
        failures = 0
        report = env.observe((float(aim[0]), float(aim[1]), LOOK_HEIGHT))
        trace.append((float(xy[0]), float(xy[1]), yaw))
        hit = [d for d in report.detections if d.label == setup.target_cls and d.truth in setup.target_ids]
        if hit:
            found, object_id, stop = True, hit[0].truth, "found"
            break
        filt.step(report.observation)
        recent = (recent + [aim])[-CONVERGED_VIEWS:]
        if len(recent) == CONVERGED_VIEWS and float(torch.stack(recent).std(0).norm()) < 0.3 and _spread(filt) < 0.5:
            stop = "converged"
            break  # converged: a compact belief keeps pointing at a spot that shows nothing
    elapsed = min(env.t - t0, budget_s)
    spl = 0.0
    if found and object_id is not None:
        best = oracle_path(setup, (start[0], start[1]), object_id)
        if math.isfinite(best):
            spl = best / max(env.path_m, best, 1e-9) if best > 0 else 1.0
    belief = (filt.particles[0].detach().cpu().numpy().copy(), filt.weights[0].detach().cpu().numpy().copy())
    return FindResult(setup.target_cls, found, object_id, len(trace), round(elapsed, 2), round(env.path_m, 2),
                      strategy, prior, seed, round(spl, 3), trace, select_ms, stop=stop, belief=belief)


def _spread(filt: Any) -> float:
    """Weighted standard deviation (m) of the target's particles."""
    mean = filt.mean(0)
    var = (((filt.particles[0] - mean) ** 2).sum(1) * filt.weights[0]).sum()
    return float(var.sqrt())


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
    return result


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


def where(
    kb: Any,
    scene: Scene,
    target: str,
    *,
    now: datetime | None = None,
    gop: GopConfig | None = None,
    catalog: Catalog | None = None,
    top: int = 3,
) -> list[tuple[str, str, float]]:
    """The most likely places of ``target`` as (relation, landmark id, p), from the belief alone.

    p is B(R_target,j = r) of the GOP marginals for r in in / on (near as a fallback),
    renormalised over the candidate places; the landmarks are the world's (``scene``).
    """
    catalog = catalog or get_catalog()
    target_cls = ground_target(catalog, target)
    setup = prepare(scene, catalog, target_cls, "ids", kb, now, gop)
    if setup.beliefs is None:
        return []
    tid = setup.objects[0].id
    cands: list[tuple[str, str, float]] = []
    for o in setup.objects[1:]:
        b = setup.beliefs.of(tid, o.id)
        for r in ("In", "On", "Proximity"):
            p = float(b[RELATIONS.index(r)])
            if r == "Proximity":
                p *= 0.25  # "near" places are vaguer than "in" / "on": ranked after them
            cands.append((_SCENE_REL[r], o.id, p))
    total = sum(p for *_, p in cands)
    if total <= 0:
        return []
    cands.sort(key=lambda c: -c[2])
    return [(r, j, round(p / total, 3)) for r, j, p in cands[:top]]


Progress = Callable[[str, int, int], None]
