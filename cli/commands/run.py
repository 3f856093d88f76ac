"""``srp run SCRIPT.yaml``: a scripted demonstration-and-execute run.

The script is YAML 1.2::

    srp_script: 1
    steps:
      - teach: {scene: scenes/tabletop/goal_breakfast.yaml, task: breakfast, oracle: true}
      - do: {task: breakfast, scene: scenes/tabletop/start_breakfast_a.yaml}
      - find: {object: coke, world: scenes/building/lounge.yaml, strategy: ihs}
      - ask: "where is the coke?"
      - kb: {query: "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"}
      - "graph scenes/tabletop/goal_breakfast.yaml"     # any srp command line

Each step runs as the srp command it names, with the script's global options; the run stops
at the first failing step with its message and that step's exit code. Relative paths are
taken relative to the script's folder when they exist there (else as every command takes
them: a shipped scene's name, or a path relative to the current folder). ``srp run
--oracle`` gives every teach, do and ask step ``--oracle``. The format is in docs/cli.md.
"""

from __future__ import annotations

import contextlib
import io
import json
import shlex
from pathlib import Path
from typing import Annotated, Any

import typer

from cli.output import console, emit, error
from cli.state import AppState, state
from srp_kb.errors import InputError

STEP_KINDS = ("teach", "do", "find", "ask", "kb", "map", "plan", "graph")
#: the steps `srp run --oracle` passes --oracle on to
ORACLE_STEPS = ("teach", "do", "ask")
_POSITIONAL = {"teach": ["scene"], "do": ["task"], "find": ["object"], "plan": ["init", "goal"],
               "graph": ["scene"], "ask": ["text"]}


def _path_arg(value: str, base: Path) -> str:
    candidate = base / value
    return str(candidate) if not Path(value).is_absolute() and candidate.exists() else value


def step_argv(step: Any, base: Path, index: int) -> list[str]:
    """One script step -> an srp argv."""
    if isinstance(step, str):
        argv = shlex.split(step)
        return [_path_arg(a, base) if a.endswith((".yaml", ".yml", ".ttl")) else a for a in argv]
    if not isinstance(step, dict) or len(step) != 1:
        raise InputError(f"step {index}: a step is one command name with its options, or a command line")
    kind, body = next(iter(step.items()))
    if kind not in STEP_KINDS:
        raise InputError(f"step {index}: unknown step '{kind}'; steps are {', '.join(STEP_KINDS)}")
    if kind == "ask":
        body = {"text": body} if isinstance(body, str) else body
    if kind == "kb":
        if not isinstance(body, dict) or "query" not in body:
            raise InputError(f"step {index}: a kb step needs 'query'")
        return ["kb", "query", str(body["query"])]
    if not isinstance(body, dict):
        raise InputError(f"step {index}: '{kind}' needs a mapping of options")
    body = dict(body)
    argv = [kind]
    for key in _POSITIONAL.get(kind, []):
        if key not in body:
            raise InputError(f"step {index}: '{kind}' needs '{key}'")
        argv.append(_path_arg(str(body.pop(key)), base))
    for key, value in body.items():
        flag = "--" + str(key).replace("_", "-")
        if value is True:
            argv.append(flag)
        elif value is False or value is None:
            continue
        else:
            argv += [flag, _path_arg(str(value), base)]
    return argv


def load_script(path: Path) -> list[Any]:
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    if not path.is_file():
        raise InputError(f"{path}: no such script")
    yaml = YAML(typ="safe")
    yaml.version = (1, 2)
    try:
        data = yaml.load(path.read_text())
    except (YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    steps = data.get("steps") if isinstance(data, dict) else data
    if not isinstance(steps, list) or not steps:
        raise InputError(f"{path}: a script holds a non-empty list 'steps'")
    return steps


def _global_argv(st: AppState) -> list[str]:
    argv = ["--seed", str(st.seed)]
    if st.kb_path:
        argv += ["--kb", str(st.kb_path)]
    if st.endpoint:
        argv += ["--endpoint", st.endpoint]
    if st.update_endpoint:
        argv += ["--update-endpoint", st.update_endpoint]
    return argv


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run_script(
        ctx: typer.Context,
        script: Annotated[Path, typer.Argument(metavar="SCRIPT", help="The script (YAML) of steps; see docs/cli.md.")],
        oracle: Annotated[bool, typer.Option(
            "--oracle", help="Every teach, do and ask step with ground-truth poses instead of DIGEST.")] = False,
    ) -> None:
        """Run a scripted demonstration-and-execute session, step by step."""
        from cli.app import run as run_srp

        st = state(ctx)
        steps = load_script(script)
        argvs = [step_argv(s, script.parent, i + 1) for i, s in enumerate(steps)]
        if oracle:
            argvs = [a + ["--oracle"] if a and a[0] in ORACLE_STEPS and "--oracle" not in a else a for a in argvs]
        done: list[dict[str, Any]] = []
        for i, argv in enumerate(argvs, start=1):
            if not st.json:
                console.rule(f"step {i}/{len(argvs)}: srp {shlex.join(argv)}")
                code = run_srp(_global_argv(st) + argv)
                output = None
            else:
                buffer = io.StringIO()
                with contextlib.redirect_stdout(buffer):
                    code = run_srp(_global_argv(st) + ["--json"] + argv)
                output = _parse_json(buffer.getvalue())
            done.append({"step": i, "argv": argv, "exit": code, "output": output})
            if code != 0:
                if st.json:
                    emit(True, {"steps": done, "ok": False, "failed_step": i}, lambda c: None)
                error(f"step {i} of {len(argvs)} failed (exit {code}): srp {shlex.join(argv)}")
                raise typer.Exit(code)
        emit(st.json, {"steps": done, "ok": True}, lambda c: c.print(f"all {len(done)} steps done"))


def _parse_json(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text.strip() or None
