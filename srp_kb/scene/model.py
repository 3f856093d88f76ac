"""Typed scene models (pydantic v2) for the scene files of CONTRACT section 1.

After :func:`srp_kb.scene.loader.load_scene` every :class:`SceneObject` has a resolved
world ``pose`` (x y z roll pitch yaw, frame at the centre of the bottom face of the
bounding box) and ``size``; ``on`` / ``in_`` / ``at`` keep the relational placement the
file asked for (None for objects given by ``pose``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from srp_kb.errors import UnknownNameError

Pose6 = tuple[float, float, float, float, float, float]
Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, populate_by_name=True, extra="forbid")


class SceneObject(_Model):
    """One object: ``id``, ``cls`` (yaml ``class``), resolved ``pose`` and ``size``."""

    id: str
    cls: str = Field(validation_alias="class", serialization_alias="class")
    pose: Pose6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    size: Vec3 = (0.0, 0.0, 0.0)
    on: str | None = None
    in_: str | None = Field(default=None, validation_alias="in", serialization_alias="in")
    at: Vec2 | None = None

    @property
    def supporter_spec(self) -> tuple[str, str] | None:
        """``("on", id)`` or ``("in", id)`` when placed relationally, else None."""
        if self.on is not None:
            return ("on", self.on)
        if self.in_ is not None:
            return ("in", self.in_)
        return None


class Room(_Model):
    """A room of a building scene: a 2-D polygon, counter-clockwise."""

    id: str
    cls: str = Field(validation_alias="class", serialization_alias="class")
    polygon: list[Vec2]


class Wall(_Model):
    """A wall segment (yaml ``from`` / ``to``); doors are the gaps between walls."""

    start: Vec2 = Field(validation_alias="from", serialization_alias="from")
    end: Vec2 = Field(validation_alias="to", serialization_alias="to")


class Placement(_Model):
    """One entry of a hidden location distribution: probability ``p`` and a placement."""

    p: float
    on: str | None = None
    in_: str | None = Field(default=None, validation_alias="in", serialization_alias="in")
    at: Vec2 | None = None

    @property
    def relation(self) -> tuple[str, str]:
        return ("on", self.on) if self.on is not None else ("in", self.in_ or "")


class Scene(_Model):
    """A whole scene file (CONTRACT section 1)."""

    name: str
    kind: Literal["tabletop", "building"]
    objects: list[SceneObject]
    rooms: list[Room] = Field(default_factory=list)
    walls: list[Wall] = Field(default_factory=list)
    robot: Vec3 | None = None
    placements: dict[str, list[Placement]] = Field(default_factory=dict)
    source: Path | None = None

    def ids(self) -> list[str]:
        return [o.id for o in self.objects]

    def object(self, id: str) -> SceneObject:
        """The object ``id``; :class:`UnknownNameError` (did you mean) otherwise."""
        for o in self.objects:
            if o.id == id:
                return o
        raise UnknownNameError("object", id, self.ids())

    def with_poses(self, poses: dict[str, Pose6]) -> Scene:
        """A copy with the given objects at new world poses (their relational spec dropped)."""
        for key in poses:
            self.object(key)
        objects = [
            o.model_copy(update={"pose": tuple(float(v) for v in poses[o.id]), "on": None,
                                 "in_": None, "at": None})
            if o.id in poses else o
            for o in self.objects
        ]
        return self.model_copy(update={"objects": objects})

    def with_objects(self, objects: list[SceneObject]) -> Scene:
        return self.model_copy(update={"objects": list(objects)})
