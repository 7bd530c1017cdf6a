"""Request and response bodies of the API (pydantic), apart from the domain model.

Types, sizes and the bounds of app.engine.bounds are checked here (so they are
in /openapi.json and a request past them is refused with 422 before anything
runs); what the values mean (hinges, limits, cycles) is checked by the model,
which checks the same bounds again (files take that way), and whose sentence
the API returns.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Body
from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

from app.engine.bounds import COORDINATE, JOINT, MAX_NAME, check_text
from app.engine.edits import LIMB_FIELDS
from app.engine.errors import ModelError
from app.engine.model import Limb, Shape
from app.server.scene import assembly_json
from app.server.state import Change


def _text(value: str) -> str:
    if not value.strip():
        return value  # blank: the model's sentence says what needs a name
    try:
        return check_text(value, "the text")
    except ModelError as e:
        raise PydanticCustomError("text", "{sentence}", {"sentence": e.message}) from None


#: A name: 1 to MAX_NAME characters of printable Unicode (app.engine.bounds.check_text).
Text = Annotated[str, Field(min_length=1, max_length=MAX_NAME), AfterValidator(_text)]
Name = Field(min_length=1, max_length=MAX_NAME)
#: A coordinate or length in metres, finite and within app.engine.bounds.COORDINATE.
Coordinate = Annotated[float, Field(ge=COORDINATE.lo, le=COORDINATE.hi, allow_inf_nan=False)]
#: A joint value, datum or limit (radians or metres) within app.engine.bounds.JOINT.
JointNumber = Annotated[float, Field(ge=JOINT.lo, le=JOINT.hi, allow_inf_nan=False)]


def _fixed(item: object, n: int) -> object:
    """A list of exactly ``n`` items. (A list with a length, not a tuple schema:
    prefixItems trips OpenAPI tools, schemathesis among them.)"""
    return Annotated[list[item], Field(min_length=n, max_length=n)]  # type: ignore[valid-type]


def limb_fields(fields: dict) -> dict:
    """Limb fields from a request, pairs and rows as the model's tuples."""
    return {k: tuple(tuple(r) if isinstance(r, list) else r for r in v)
            if isinstance(v, list) else v for k, v in fields.items()}


Index = Annotated[int, Field(ge=0, le=1_000_000)]
#: [x, y, z] in metres; [primary, secondary] point indices; a 4x4 transform by rows.
Point = _fixed(Coordinate, 3)
Pair = _fixed(Index, 2)
Matrix = _fixed(_fixed(Coordinate, 4), 4)
#: A tool: ``LIMB`` or ``LIMB:POINT``.
Tool = Annotated[str, Field(min_length=1, max_length=MAX_NAME + 10), AfterValidator(_text)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ShapeBody(Strict):
    """A part: points (metres), lines (0-based index pairs), an optional #rrggbb colour."""

    points: list[Point] = Field(max_length=10_000)
    lines: list[Pair] = Field(default_factory=list, max_length=20_000)
    color: str | None = Field(None, max_length=20)

    def to_shape(self, name: str) -> Shape:
        return Shape.create(name, self.points, self.lines, self.color)


class LimbBody(Strict):
    """A limb as in the file format; angles in radians, lengths in metres."""

    name: Text
    shape: Text
    parent: Text | None = None
    parent_points: Pair | None = None
    points: Pair | None = None
    joint: str = Field("revolute", max_length=20)
    value: JointNumber = 0.0
    datum: JointNumber = 0.0
    limits: _fixed(JointNumber, 2) | None = None  # type: ignore[valid-type]
    transform: Matrix | None = None  # type: ignore[valid-type]

    def to_limb(self) -> Limb:
        return Limb(**limb_fields(self.model_dump(include=set(LIMB_FIELDS))))


class AddLimb(LimbBody):
    """A new limb; ``new_shape`` (optional) is added under its ``shape`` name at once."""

    new_shape: ShapeBody | None = None


class LimbPatch(Strict):
    """Fields of a limb to change; leave out what stays. ``name`` renames it."""

    name: Text | None = None
    shape: Text | None = None
    parent: Text | None = None
    parent_points: Pair | None = None
    points: Pair | None = None
    joint: str | None = Field(None, max_length=20)
    value: JointNumber | None = None
    datum: JointNumber | None = None
    limits: _fixed(JointNumber, 2) | None = None  # type: ignore[valid-type]


#: An assembly in the file format (SPEC.md), checked by app.engine.files.assembly_from_dict.
AssemblyBody = Annotated[dict[str, Any], Body(description="an assembly in the file format")]


class Values(Strict):
    """Joint values by limb name (radians or metres); one ``gesture`` id per slider drag."""

    values: dict[Text, JointNumber] = Field(min_length=1, max_length=5000)
    gesture: Text | None = None


class Rename(Strict):
    name: Text


class NewRobot(Strict):
    name: Text = "untitled"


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
