"""Request and response bodies of the API (pydantic), apart from the domain model.

Types and sizes are checked here; what the values mean (hinges, limits,
cycles) is checked by the model, whose sentence the API returns.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Body
from pydantic import BaseModel, ConfigDict, Field

from app.engine.edits import LIMB_FIELDS
from app.engine.model import Limb, Shape
from app.server.scene import assembly_json
from app.server.state import Change

Name = Field(min_length=1, max_length=100)
Point = tuple[float, float, float]
Pair = tuple[int, int]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ShapeBody(Strict):
    """A part: points (metres), lines (0-based index pairs), an optional #rrggbb colour."""

    points: list[Point] = Field(max_length=10_000)
    lines: list[Pair] = Field(default_factory=list, max_length=20_000)
    color: str | None = None

    def to_shape(self, name: str) -> Shape:
        return Shape.create(name, self.points, self.lines, self.color)


class LimbBody(Strict):
    """A limb as in the file format; angles in radians, lengths in metres."""

    name: str = Name
    shape: str = Name
    parent: str | None = None
    parent_points: Pair | None = None
    points: Pair | None = None
    joint: str = "revolute"
    value: float = 0.0
    datum: float = 0.0
    limits: tuple[float, float] | None = None
    transform: tuple[tuple[float, float, float, float], ...] | None = None

    def to_limb(self) -> Limb:
        return Limb(**self.model_dump(include=set(LIMB_FIELDS)))


class AddLimb(LimbBody):
    """A new limb; ``new_shape`` (optional) is added under its ``shape`` name at once."""

    new_shape: ShapeBody | None = None


class LimbPatch(Strict):
    """Fields of a limb to change; leave out what stays. ``name`` renames it."""

    name: str | None = Field(default=None, min_length=1, max_length=100)
    shape: str | None = Field(default=None, min_length=1, max_length=100)
    parent: str | None = None
    parent_points: Pair | None = None
    points: Pair | None = None
    joint: str | None = None
    value: float | None = None
    datum: float | None = None
    limits: tuple[float, float] | None = None


#: An assembly in the file format (docs/format.md), checked by app.engine.files.assembly_from_dict.
AssemblyBody = Annotated[dict[str, Any], Body(description="an assembly in the file format")]


class Values(Strict):
    """Joint values by limb name (radians or metres); one ``gesture`` id per slider drag."""

    values: dict[str, float] = Field(min_length=1, max_length=5000)
    gesture: str | None = Field(default=None, max_length=100)


class Rename(Strict):
    name: str = Name


class NewRobot(Strict):
    name: str = Field(default="untitled", min_length=1, max_length=100)


class State(BaseModel):
    """The session: its assembly (every shape it holds), file, unsaved mark, history."""

    revision: int
    file: str | None
    dirty: bool
    can_undo: bool
    can_redo: bool
    assembly: dict[str, Any]

    @classmethod
    def of(cls, change: Change) -> State:
        return cls(
            revision=change.revision,
            file=change.file,
            dirty=change.dirty,
            can_undo=change.can_undo,
            can_redo=change.can_redo,
            assembly=assembly_json(change.assembly),
        )


class Names(BaseModel):
    names: list[str]
