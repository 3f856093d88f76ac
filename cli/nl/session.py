"""A language session: parse, ground, then act through srp_kb.tasks, answering in sentences.

``srp ask`` makes one Session per request; ``srp shell`` keeps one open, so the KB and the
worlds stay loaded between requests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli.nl.ground import GroundedRequest
from cli.nl.readings import Reading
from cli.nl.replies import (
    HELP_TEXT,
    describe_what,
    describe_where,
    join_names,
    label_of,
    landmark_phrases,
    robot_time,
    world_name,
)
from cli.nl.understand import decide, understand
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
    #: how sure the front end was of the reading acted on (1.0 for a reading chosen by the user)
    confidence: float = 1.0

    def payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {"intent": self.intent, "args": self.args, "reply": self.reply,
                               "confidence": round(self.confidence, 3)}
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
        self.world_given = world is not None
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
    def reading(self, text: str, *, ground_tasks: bool = True) -> Reading:
        """The reading to act on; :class:`cli.nl.understand.NotSure` (exit 2) below the threshold.
        A `do` is grounded in the KB's task names ("set up breakfst" asks back "set up breakfast")."""
        u = understand(text)
        if ground_tasks and any(r.intent == "do" for r in u.readings):
            u = understand(text, self.kb.tasks())
        return sensible(decide(u))

    def understand(self, text: str) -> GroundedRequest:
        r = self.reading(text)
        return GroundedRequest(r.intent, dict(r.args))

    def handle(self, text: str, *, dry_run: bool = False) -> Answer:
        reading = self.reading(text, ground_tasks=not dry_run)
        request = GroundedRequest(reading.intent, dict(reading.args))
        if dry_run:
            return Answer(request.intent, request.args, self._dry_reply(reading), 0, {}, reading.confidence)
        answer = self.act(request, reading)
        answer.confidence = reading.confidence
        return answer

    def act(self, request: GroundedRequest, reading: Reading | None = None) -> Answer:
        """Carry out a grounded request (an arg may also be an instance id). The reply starts
        with the reading taken ("Finding the popcorn: ...") for requests that act."""
        reading = reading or Reading(request.intent, request.args, 1.0)
        self._use_world(request.args.get("world"))
        answer = getattr(self, f"_do_{request.intent}")(request)
        if request.intent in ("find", "put", "bring", "teach", "do", "explore"):
            said = reading.gerund()
            answer.reply = f"{said[0].upper()}{said[1:]}: {answer.reply}"
        return answer

    def _use_world(self, name: str | None) -> None:
        """A world named in the request ("in the apartment"): the shipped world of that name."""
        if not name or world_name(self.world_path) == name:
            return
        if self.world_given or self._env is not None:
            raise InputError(f"you asked about the {name}, but this session's world is "
                             f"{world_name(self.world_path)}; give --world {name}")
        self.world_path = scenes_dir() / "building" / f"{name}.yaml"
        self._scene = None

    def _dry_reply(self, reading: Reading) -> str:
        if reading.intent == "help":
            return HELP_TEXT
        return f"I would be {reading.gerund()} (confidence {reading.confidence:.2f})."

    def _do_help(self, req: GroundedRequest) -> Answer:
        return Answer("help", {}, HELP_TEXT)

    def _do_find(self, req: GroundedRequest) -> Answer:
        cls, room = req.args["object"], req.args.get("room")
        data = self._search(cls, room).to_json()
        views, t = data["views"], robot_time(data["search_time_s"])
        if data.get("found"):
            reply = f"found the {label_of(cls)} ({data['object_id']}) after {views} views, {t} and {data['path_m']:.1f} m."
            return Answer("find", req.args, reply, 0, data)
        return Answer("find", req.args, f"I could not find the {label_of(cls)} ({views} views, {t}).", 1, data)

    def _search(self, cls: str, room: str | None) -> Any:
        """SLiM search (srp_kb.tasks.search); a room named in the request weights the target's
        room prior towards that room (:func:`srp_kb.tasks.search_setup.hint_room`: a hint, the rest keeps
        ``ROOM_HINT_ELSEWHERE`` of its mass)."""
        import numpy as np
        import torch

        from srp_kb.scene.catalog import get_catalog
        from srp_kb.scene.loader import resolve_placements
        from srp_kb.tasks.search import find, find_in
        from srp_kb.tasks.search_setup import hint_room, prepare

        env = self._open_env()
        seed = self.state.seed
        if env is None and room is None:
            return find(self.kb, self._world_scene(), cls, strategy="ihs", prior="unknown", seed=seed)
        close = env is None
        if env is None:
            from srp_kb.sim.world import World
            from srp_kb.tasks.search_env import SimSearchEnv

            scene = self._world_scene()
            world = resolve_placements(scene, np.random.default_rng(seed)) if scene.placements else scene
            env = SimSearchEnv(World.from_scene(world, seed=seed), get_catalog(), seed)
        try:
            setup = prepare(env.world.scene, get_catalog(), cls, "ihs", self.kb)
            if room is not None:
                if not any(r.cls == room for r in setup.map.rooms):
                    raise UnknownNameError("room", label_of(room), [label_of(r.cls) for r in setup.map.rooms])
                hint_room(setup, room)
            env.path_m = 0.0
            torch.manual_seed(seed)
            return find_in(setup, env, "ihs", "unknown", seed)
        finally:
            if close:
                env.close()

    def _do_where(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.answers import room_names, where

        cls, room = req.args["object"], req.args.get("room")
        scene = self._world_scene()
        answer = where(self.kb, scene, cls, room=room)
        reply = describe_where(answer, landmark_phrases(scene, room_names(scene)), room)
        return Answer("where", req.args, reply, 0, answer.to_json())

    def _do_what(self, req: GroundedRequest) -> Answer:
        from srp_kb.scene.loader import load_scene
        from srp_kb.tasks.answers import room_names, what_is

        rel, target_cls, obj = req.args["relation"], req.args["target"], req.args.get("object")
        scene = load_scene(self.scene_path) if self.scene_path is not None else None
        world = self._world_scene()
        answer = what_is(self.kb, rel, target_cls, scene=scene, world=world)
        phrases = landmark_phrases(scene if scene is not None else world,
                                   room_names(world) if scene is None else {})
        reply = describe_what(answer, phrases, obj)
        return Answer("what", req.args, reply, 0, answer.to_json())

    def _do_put(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.arrange import put

        scene = self._need_scene("put")
        a = req.args
        res = put(self.kb, scene, a["object"], a["relation"], a["target"], seed=self.state.seed,
                  oracle=self.oracle)
        ok = bool(res.get("success"))
        rel = "next to" if a["relation"] == "near" else a["relation"]
        what = f"the {label_of(a['object'])} {rel} the {label_of(a['target'])}"
        reply = f"done in {res.get('executed', 0)} actions." if ok else f"I could not put {what}."
        return Answer("put", a, reply, 0 if ok else 1, res)

    def _do_bring(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.bring import bring

        a = req.args
        res = bring(self.kb, self._world_scene(), a["object"], a.get("target"), seed=self.state.seed,
                    env=self._open_env(), room=a.get("room"))
        ok = bool(res.get("success"))
        to = f"the {label_of(a['target'])}" if a.get("target") else "you"
        if ok:
            reply = f"here is the {label_of(a['object'])}, brought to {to} in {robot_time(res.get('time_s', 0))}."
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
        return Answer("teach", req.args, f"learnt task '{req.args['task']}' with {n} goal relations.", 0, res)

    def _do_do(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.srp import do

        res = do(self.kb, req.args["task"], self._need_scene("do"), oracle=self.oracle, seed=self.state.seed)
        ok = bool(res["success"])
        if ok:
            reply = f"done in {res['executed']} actions ({robot_time(res['sim_time_s'])})."
        else:
            reply = f"task '{req.args['task']}' failed; still violated: {res['violated']}."
        return Answer("do", req.args, reply, 0 if ok else 1, res)

    def _do_explore(self, req: GroundedRequest) -> Answer:
        from srp_kb.tasks.mapping import map_world

        room_cls = req.args["room"]
        scene = self._world_scene()
        rooms = [r.id for r in scene.rooms if r.cls == room_cls]
        if not rooms:
            raise UnknownNameError("room", label_of(room_cls), [label_of(r.cls) for r in scene.rooms])
        res = map_world(self.kb, scene, visits=1, seed=self.state.seed, rooms=rooms)   # the route covers those rooms
        data = res.to_json()
        seen = [r for r in scene.rooms if r.id in rooms]
        names = sorted({f"the {label_of(o['class'])}" for o in data.get("objects", []) if o["id"] in _in_rooms([o], seen)})
        reply = f"I saw {join_names(names) or 'nothing'} there."
        return Answer("explore", req.args, reply, 0, data)


def _in_rooms(objects: list[dict[str, Any]], rooms: list[Any]) -> list[str]:
    """Ids of the mapped objects whose position lies in one of ``rooms`` (CONTRACT 2: room(a))."""
    from shapely.geometry import Point, Polygon

    shapes = [Polygon(r.polygon) for r in rooms]
    return [o["id"] for o in objects if any(p.covers(Point(o["pose"][0], o["pose"][1])) for p in shapes)]


def sensible(reading: Reading) -> Reading:
    """``reading`` with a put's relation as the scene graph says it ("in the tray" is on the
    tray), or :class:`InputError` (exit 2, nothing done) for what the robot cannot do: move
    furniture, put something on what is neither a surface nor a container
    (:func:`srp_kb.tasks.arrange.put_relation`)."""
    from srp_kb.tasks.arrange import put_relation

    a = reading.args
    if reading.intent == "bring" and a.get("object"):
        put_relation(a["object"], "near", a["object"], label=label_of)
    if reading.intent != "put" or not a.get("object") or not a.get("target"):
        return reading
    relation = put_relation(a["object"], a.get("relation", "on"), a["target"], label=label_of)
    if relation == a.get("relation"):
        return reading
    return Reading(reading.intent, {**a, "relation": relation}, reading.confidence, reading.source, reading.doubt)
