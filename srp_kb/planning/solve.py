"""Solve a posed problem with a named planner, under a time limit, and validate the plan.

Fast Downward runs as a subprocess with its own limit. pyperplan has no time limit of
its own, so its searches (including breadth-first search, the planner of seed 3.5.3)
run in a forked child process that is killed at the limit. Every plan is checked by
unified-planning's sequential plan validator before it is returned.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import resource
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import unified_planning.shortcuts as up
from unified_planning.engines import PlanGenerationResultStatus as Status
from unified_planning.plans import ActionInstance, SequentialPlan

from srp_kb.errors import PlanningError, UnknownNameError
from srp_kb.planning.domain import REPORTED_ARITY, REPORTED_NAME
from srp_kb.planning.problem import PlanningProblem

up.get_environment().credits_stream = None

#: planner name -> (UP engine name, engine params)
PLANNERS: dict[str, tuple[str, dict[str, str]]] = {
    "fast-downward": ("fast-downward", {}),
    "fast-downward-opt": ("fast-downward-opt", {}),
    "pyperplan": ("pyperplan", {}),
    "pyperplan-opt": ("pyperplan-opt", {}),
    "bfs": ("pyperplan", {"search": "bfs"}),
}
DEFAULT_PLANNER = "fast-downward"
DEFAULT_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class Action:
    """One reported step: CONTRACT name and arguments (start scene ids)."""

    name: str
    args: tuple[str, ...]
    #: every PDDL argument, bookkeeping ones included (gate, support)
    pddl_args: tuple[str, ...] = ()

    def to_json(self) -> dict[str, object]:
        return {"action": self.name, "args": list(self.args)}


@dataclass
class PlanResult:
    """``status`` is "solved", "unsolvable" (proven) or "timeout"."""

    status: str
    planner: str
    plan: list[Action] = field(default_factory=list)
    time_s: float = 0.0
    timeout_s: float | None = None
    #: CPU seconds of this process and the planner subprocesses (wall time is time_s)
    cpu_s: float = 0.0
    reason: str = ""

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "status": "solved" if self.status == "solved" else "unsolvable",
            "planner": self.planner,
            "plan": [a.to_json() for a in self.plan],
            "time_s": round(self.time_s, 4),
        }
        if self.status != "solved":
            out["proven"] = self.status == "unsolvable"
        if self.reason:
            out["reason"] = self.reason
        return out


def _cpu() -> float:
    """CPU seconds used so far by this process and its finished children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def check_planner(name: str) -> str:
    if name not in PLANNERS:
        err = UnknownNameError("planner", name, PLANNERS)
        err.lines.append(f"planners: {', '.join(PLANNERS)}")
        raise err
    return name


def fast_downward_available() -> bool:
    try:
        up.OneshotPlanner(name="fast-downward").destroy()
    except Exception:  # noqa: BLE001 - any failure to start the engine means "not here"
        return False
    return True


def _to_actions(plan: SequentialPlan) -> list[Action]:
    out = []
    for ai in plan.actions:
        name = ai.action.name
        args = tuple(str(p.object().name) for p in ai.actual_parameters)
        out.append(Action(REPORTED_NAME.get(name, name), args[: REPORTED_ARITY.get(name, len(args))], args))
    return out


def _rebuild(problem: up.Problem, steps: list[tuple[str, list[str]]]) -> SequentialPlan:
    em = problem.environment.expression_manager
    return SequentialPlan([
        ActionInstance(problem.action(n), tuple(em.ObjectExp(problem.object(a)) for a in args))
        for n, args in steps
    ])


def pddl_steps(problem: PlanningProblem, steps: list[tuple[str, tuple[str, ...]]]) -> list[tuple[str, list[str]]]:
    """CONTRACT-form steps (``place_on(cup, tray)``) -> the PDDL actions with their
    bookkeeping arguments (gate, support, load token) filled in from the problem."""
    from srp_kb.planning.domain import GROUND, UNBOUNDED
    from srp_kb.planning.symbolic import SymbolicState

    kinds = problem.kinds
    holders = {n for n, (role, mov) in kinds.items() if mov and role != "object"}
    state = SymbolicState.from_relations(problem.start, kinds, problem.held)

    def load(x: str) -> str:
        return x if x in holders else UNBOUNDED

    out: list[tuple[str, list[str]]] = []
    for name, args in steps:
        a, b = args[:2]
        if name == "pick":
            out.append(("pick" if kinds[a][0] == "object" else "pick_holder", [a, b, load(b)]))
        elif name == "place_on":
            out.append((name, [a, b, UNBOUNDED if kinds[b][0] == "surface" else b, load(b)]))
        elif name == "place_in":
            out.append((name, [a, b, load(b)]))
        elif name == "place_near":
            sup = state.support.get(b, ("on", GROUND))[1]
            out.append((name, [a, b, sup, load(sup)]))
        else:
            raise PlanningError(f"unknown action {name}")
        with contextlib.suppress(PlanningError):     # the validator says what is wrong
            state.apply(name, (a, b))
    return out


def validate_steps(problem: PlanningProblem, steps: list[tuple[str, tuple[str, ...]]]) -> tuple[bool, str]:
    """Check CONTRACT-form steps with unified-planning's sequential plan validator."""
    try:
        plan = _rebuild(problem.up, pddl_steps(problem, steps))
    except PlanningError as exc:
        return False, str(exc)
    with up.PlanValidator(name="sequential_plan_validator") as validator:
        check = validator.validate(problem.up, plan)
    return check.status.name == "VALID", str(check.reason or "")


def _child(problem: up.Problem, engine: str, params: dict[str, str], conn) -> None:  # noqa: ANN001
    import warnings

    warnings.simplefilter("ignore")
    try:
        with up.OneshotPlanner(name=engine, params=params) as planner:
            res = planner.solve(problem)
        steps = None
        if res.plan is not None:
            steps = [(ai.action.name, [str(p.object().name) for p in ai.actual_parameters])
                     for ai in res.plan.actions]
        conn.send((res.status.name, steps, ""))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("INTERNAL_ERROR", None, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _solve_forked(problem: up.Problem, engine: str, params: dict[str, str], timeout: float):  # noqa: ANN202
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(problem, engine, params, send), daemon=True)
    proc.start()
    send.close()
    try:
        if recv.poll(timeout):
            status, steps, err = recv.recv()
        else:
            status, steps, err = "TIMEOUT", None, ""
    except EOFError:
        status, steps, err = "INTERNAL_ERROR", None, "the planner process died"
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        recv.close()
    plan = _rebuild(problem, steps) if steps is not None else None
    return status, plan, err


def solve(
    problem: PlanningProblem, planner: str = DEFAULT_PLANNER, timeout: float = DEFAULT_TIMEOUT_S,
    validate: bool = True,
) -> PlanResult:
    """Plan with ``planner`` (a name of :data:`PLANNERS`) within ``timeout`` seconds.

    The default planner falls back to pyperplan when Fast Downward cannot start.
    A returned plan has passed ``PlanValidator(name="sequential_plan_validator")``.
    """
    check_planner(planner)
    used = planner
    if planner.startswith("fast-downward") and not fast_downward_available():
        used = "pyperplan"
    engine, params = PLANNERS[used]
    t0, c0 = time.perf_counter(), _cpu()
    if engine.startswith("fast-downward"):
        # Fast Downward's driver writes its translation (output.sas) into the working
        # folder: run it in a private one, or concurrent runs read each other's tasks
        with tempfile.TemporaryDirectory(prefix="srp-fd-") as work, contextlib.chdir(work), \
                up.OneshotPlanner(name=engine, params=params) as eng:
            res = eng.solve(problem.up, timeout=timeout)
        status, plan, err = res.status.name, res.plan, ""
        if res.status == Status.INTERNAL_ERROR:
            err = " ".join(str(m.message) for m in res.log_messages or [])[-300:]
    else:
        status, plan, err = _solve_forked(problem.up, engine, params, timeout)
    elapsed, cpu = time.perf_counter() - t0, _cpu() - c0
    if status in ("SOLVED_SATISFICING", "SOLVED_OPTIMALLY"):
        assert plan is not None
        if validate:
            with up.PlanValidator(name="sequential_plan_validator") as validator:
                check = validator.validate(problem.up, plan)
            if not check.status.name == "VALID":
                raise PlanningError(f"planner {used} returned a plan the validator rejects: {check.reason}")
        return PlanResult("solved", used, _to_actions(plan), elapsed, timeout, cpu_s=cpu)
    if status in ("UNSOLVABLE_PROVEN", "UNSOLVABLE_INCOMPLETELY"):
        # up-pyperplan reports every failed search as incomplete (it compares the search
        # function with names); our pyperplan searches (wastar, astar, bfs) are complete
        proven = status == "UNSOLVABLE_PROVEN" or engine.startswith("pyperplan")
        return PlanResult("unsolvable" if proven else "timeout", used, [], elapsed, timeout, cpu_s=cpu,
                          reason="no plan exists" if proven else "the search gave up without proof")
    if status == "TIMEOUT" or elapsed >= timeout:
        return PlanResult("timeout", used, [], elapsed, timeout, cpu_s=cpu, reason=f"time limit of {timeout:g} s reached")
    raise PlanningError(f"planner {used} failed ({status}): {err or 'no detail'}")


def write_pddl(problem: PlanningProblem, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``domain.pddl`` and ``problem.pddl`` (unified-planning's PDDLWriter)."""
    from unified_planning.io import PDDLWriter

    out = Path(out_dir)
    writer = PDDLWriter(problem.up)
    dom, prob = out / "domain.pddl", out / "problem.pddl"
    try:
        out.mkdir(parents=True, exist_ok=True)
        dom.write_text(writer.get_domain())
        prob.write_text(writer.get_problem())
    except OSError as exc:
        raise PlanningError(f"cannot write PDDL into {out}: {exc.strerror or exc}") from exc
    return dom, prob
