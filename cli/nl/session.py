"""A language session: parse, ground, then act through srp_kb.tasks, answering in sentences.

``srp ask`` makes one Session per request; ``srp shell`` keeps one open, so the KB and the
worlds stay loaded between requests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli.nl.ground import GroundedRequest, ground_request
from cli.nl.parse import parse_request
from cli.nl.replies import HELP_TEXT, describe_places, join_names, label_of, landmark_phrases
from srp_kb.errors import InputError, UnknownNameError
from srp_kb.paths import scenes_dir

if TYPE_CHECKING:
    from cli.state import AppState
    from srp_kb.kb import KnowledgeBase

DEFAULT_WORLD = "building/lounge.yaml"


@dataclass
class Answer:
    """What a request produced: CONTRACT's ``ask`` JSON plus the exit code."""

    intent: str
    args: dict[str, Any]
    reply: str
    exit_code: int = 0
    detail: dict[str, Any] = field(default_factory=dict)

    def payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {"intent": self.intent, "args": self.args, "reply": self.reply}
        if self.detail:
            out["result"] = self.detail
        return out


class Session:
    """Holds the options, the KB and the chosen worlds across requests."""

    def __init__(self, st: AppState, world: Path | None = None, scene: Path | None = None,
                 persistent: bool = False, oracle: bool = False) -> None:
        """``persistent``: keep one simulated building open across requests (the shell), so the
        robot goes on from where the last request left it. ``oracle``: teach and do perceive
        with ground-truth poses instead of DIGEST (``--oracle``)."""
        self.state = st
        self.persistent = persistent
        self.oracle = oracle
        self._env: Any = None
        self.world_path = Path(world) if world else scenes_dir() / DEFAULT_WORLD
        self.scene_path = Path(scene) if scene else None
        self._kb: KnowledgeBase | None = None
        self._scene: Any = None

    # -- resources -------------------------------------------------------------------------
    @property
    def kb(self) -> KnowledgeBase:
        if self._kb is None:
            self._kb = self.state.open_kb()
        return self._kb

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None
        if self._kb is not None:
            self._kb.close()
            self._kb = None

    def _world_scene(self):  # noqa: ANN202 - Scene
        """The building world, loaded once per session."""
        from srp_kb.scene.loader import load_scene

        if self._scene is None:
            self._scene = load_scene(self.world_path)
        return self._scene

    def _open_env(self) -> Any:
        """The open building world of a persistent session (None for one-shot requests)."""
        if not self.persistent:
            return None
        if self._env is None:
            from srp_kb.tasks.bring import open_world

            self._env = open_world(self._world_scene(), self.state.seed)
        return self._env

    def _need_scene(self, intent: str) -> Path:
        if self.scene_path is None:
            raise InputError(f"'{intent}' needs a tabletop scene: give --scene SCENE.yaml")
        return self.scene_path

    # -- requests --------------------------------------------------------------------------
    def understand(self, text: str) -> GroundedRequest:
        return ground_request(parse_request(text))

    def handle(self, text: str, *, dry_run: bool = False) -> Answer:
        request = self.understand(text)
        if dry_run:
            return Answer(request.intent, request.args, self._dry_reply(request))
        return self.act(request)

    def act(self, request: GroundedRequest) -> Answer:
        """Carry out a grounded request (an arg may also be an instance id)."""
        handler = getattr(self, f"_do_{request.intent}")
        return handler(request)

    def _dry_reply(self, req: GroundedRequest) -> str:
        a = req.args
        match req.intent:
            case "find":
                return f"I would search for the {label_of(a['object'])}."
            case "where":
                return f"I would tell you where the {label_of(a['object'])} most likely is."
            case "what":
                return f"I would list what is {a['relation']} the {label_of(a['target'])}."
            case "put":
                rel = "next to" if a["relation"] == "near" else a["relation"]
                return f"I would put the {label_of(a['object'])} {rel} the {label_of(a['target'])}."
            case "bring":
                to = f"the {label_of(a['target'])}" if a.get("target") else "you"
                return f"I would find the {label_of(a['object'])} and bring it to {to}."
            case "teach":
                return f"I would watch the scene and remember it as task '{a['task']}'."
            case "do":
                return f"I would set up task '{a['task']}'."
            case "explore":
                return f"I would explore the {label_of(a['room'])} and map what is there."
        return HELP_TEXT

    def _do_help(self, req: GroundedRequest) -> Answer:
        return Answer("help", {}, HELP_TEXT)

    def _do_find(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.search import find

        cls = req.args["object"]
        env = self._open_env()
        if env is None:
            res = find(self.kb, self._world_scene(), cls, strategy="ihs", prior="unknown", seed=self.state.seed)
        else:
            from srp_kb.scene.catalog import get_catalog
            from srp_kb.tasks.search import find_in
            from srp_kb.tasks.search_setup import prepare

            setup = prepare(env.world.scene, get_catalog(), cls, "ihs", self.kb)
            env.path_m = 0.0
            res = find_in(setup, env, "ihs", "unknown", self.state.seed)
        data = res.to_json()
        if data.get("found"):
            reply = (
                f"Found the {label_of(cls)} ({data['object_id']}) after {data['views']} views, "
                f"{data['search_time_s']:.0f} s and {data['path_m']:.1f} m."
            )
            return Answer("find", req.args, reply, 0, data)
        reply = f"I could not find the {label_of(cls)} ({data['views']} views, {data['search_time_s']:.0f} s)."
        return Answer("find", req.args, reply, 1, data)

    def _do_where(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.search import where

        cls = req.args["object"]
        scene = self._world_scene()
        places = where(self.kb, scene, cls)
        reply = describe_places(cls, places, landmark_phrases(scene))
        return Answer("where", req.args, reply, 0, {"places": [list(p) for p in places]})

    def _do_what(self, req: GroundedRequest) -> Answer:
        rel, target_cls = req.args["relation"], req.args["target"]
        found = self._related(rel, target_cls)
        where_word = "next to" if rel == "near" else rel
        if not found:
            return Answer("what", req.args, f"I know of nothing {where_word} the {label_of(target_cls)}.")
        reply = f"{where_word.capitalize()} the {label_of(target_cls)}: {join_names(found)}."
        return Answer("what", req.args, reply, 0, {"objects": found})

    def _related(self, rel: str, target_cls: str) -> list[str]:
        """Object ids the KB's latest map has ``rel`` to an instance of ``target_cls``."""
        from srp_kb.scene.graph import ObjectState, compute_scene_graph

        records = self.kb.objects()
        if not any(r.cls == target_cls for r in records):
            raise UnknownNameError(
                "object", label_of(target_cls), [label_of(r.cls) for r in records] or ["(the KB is empty)"]
            )
        states = [ObjectState(r.id, r.cls, tuple(r.pose), tuple(r.size)) for r in records]
        graph = compute_scene_graph(states, "building")
        targets = {r.id for r in records if r.cls == target_cls}
        return sorted(
            a for (r, a, b) in graph.relations if r == rel and b in targets
        ) + sorted(b for (r, a, b) in graph.relations if rel == "near" and r == "near" and a in targets)

    def _do_put(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.arrange import put

        scene = self._need_scene("put")
        a = req.args
        res = put(self.kb, scene, a["object"], a["relation"], a["target"], seed=self.state.seed,
                  oracle=self.oracle)
        ok = bool(res.get("success"))
        rel = "next to" if a["relation"] == "near" else a["relation"]
        what = f"the {label_of(a['object'])} {rel} the {label_of(a['target'])}"
        reply = f"Done: {what} ({res.get('executed', 0)} actions)." if ok else f"I could not put {what}."
        return Answer("put", a, reply, 0 if ok else 1, res)

    def _do_bring(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.bring import bring

        a = req.args
        res = bring(self.kb, self._world_scene(), a["object"], a.get("target"), seed=self.state.seed,
                    env=self._open_env())
        ok = bool(res.get("success"))
        to = f"the {label_of(a['target'])}" if a.get("target") else "you"
        if ok:
            reply = f"Here is the {label_of(a['object'])}: brought to {to} in {res.get('time_s', 0):.0f} s."
        else:
            reply = f"I could not bring the {label_of(a['object'])}: {res.get('reason', 'failed')}."
        return Answer("bring", a, reply, 0 if ok else 1, res)

    def _do_teach(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.srp import teach

        name = req.args["task"]
        if name in self.kb.tasks():     # KB safety: a taught task is only replaced on purpose
            raise InputError(f"task '{name}' exists already; to replace it, "
                             f"`srp teach SCENE --task {name} --replace`, or say another name")
        res = teach(self.kb, self._need_scene("teach"), req.args["task"], oracle=self.oracle,
                    seed=self.state.seed)
        n = len(res["goal"])
        return Answer("teach", req.args, f"Learnt task '{req.args['task']}' with {n} goal relations.", 0, res)

    def _do_do(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.srp import do

        res = do(self.kb, req.args["task"], self._need_scene("do"), oracle=self.oracle, seed=self.state.seed)
        ok = bool(res["success"])
        if ok:
            reply = f"Task '{req.args['task']}' done in {res['executed']} actions ({res['sim_time_s']:.0f} s)."
        else:
            reply = f"Task '{req.args['task']}' failed; still violated: {res['violated']}."
        return Answer("do", req.args, reply, 0 if ok else 1, res)

    def _do_explore(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.mapping import map_world

        room_cls = req.args["room"]
        scene = self._world_scene()
        rooms = [r.id for r in scene.rooms if r.cls == room_cls]
        if not rooms:
            raise UnknownNameError("room", label_of(room_cls), [label_of(r.cls) for r in scene.rooms])
        res = map_world(self.kb, scene, visits=1, seed=self.state.seed)   # the route covers the world
        data = res.to_json()
        names = _in_rooms(data.get("objects", []), [r for r in scene.rooms if r.id in rooms])
        reply = f"Explored the {label_of(room_cls)}: I saw {join_names(names) or 'nothing'}."
        return Answer("explore", req.args, reply, 0, data)


def _in_rooms(objects: list[dict[str, Any]], rooms: list[Any]) -> list[str]:
    """Ids of the mapped objects whose position lies in one of ``rooms`` (CONTRACT 2: room(a))."""
    from shapely.geometry import Point, Polygon

    shapes = [Polygon(r.polygon) for r in rooms]
    return [o["id"] for o in objects if any(p.covers(Point(o["pose"][0], o["pose"][1])) for p in shapes)]
