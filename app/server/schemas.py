"""Request and response bodies of the API (pydantic), apart from the domain model.

Types, sizes and the bounds of app.engine.bounds are checked here (so they are
in /openapi.json and a request past them is refused with 422 before anything
runs); what the values mean (hinges, limits, cycles) is checked by the model,
which checks the same bounds again (files take that way), and whose sentence
the API returns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, TypeAlias, cast

from fastapi import Body
from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

from app.engine import edits
from app.engine.bounds import COORDINATE, JOINT, MAX_NAME, check_text
from app.engine.edits import LIMB_FIELDS
from app.engine.errors import ModelError
from app.engine.files import mesh_from_dict
from app.engine.inertia import Inertial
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


def limb_fields(fields: dict) -> edits.LimbChanges:
    """Limb fields from a request, pairs and rows as the model's tuples (LimbPatch
    holds only Limb fields; Assembly.create checks the values sent)."""
    return cast(edits.LimbChanges, {
        k: tuple(tuple(r) if isinstance(r, list) else r for r in v) if isinstance(v, list) else v
        for k, v in fields.items()})


Index = Annotated[int, Field(ge=0, le=1_000_000)]
# Fixed-length lists: a list of exactly n items (limb_fields makes the model's tuples).
# (Written as a list with a length, not a tuple schema: prefixItems trips OpenAPI tools,
# schemathesis among them.)
# Spelled out, not built by a function, so that type checkers take them as types.
#: [x, y, z] in metres; [primary, secondary] point indices; a 4x4 transform by rows;
#: [lower, upper] joint limits (radians or metres).
Point: TypeAlias = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Pair: TypeAlias = Annotated[list[Index], Field(min_length=2, max_length=2)]
_Row: TypeAlias = Annotated[list[Coordinate], Field(min_length=4, max_length=4)]
Matrix: TypeAlias = Annotated[list[_Row], Field(min_length=4, max_length=4)]
Limits: TypeAlias = Annotated[list[JointNumber], Field(min_length=2, max_length=2)]
#: A tool: ``LIMB`` or ``LIMB:POINT``.
Tool = Annotated[str, Field(min_length=1, max_length=MAX_NAME + 10), AfterValidator(_text)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ShapeBody(Strict):
    """A part: points (metres), lines (0-based index pairs), an optional #rrggbb colour
    and an optional ``mesh`` (docs/format.md: one item or a list; a file item names a
    mesh uploaded to the parts folder's ``meshes/``, as ``meshes/NAME.stl``)."""

    points: list[Point] = Field(min_length=1, max_length=10_000)
    lines: list[Pair] = Field(default_factory=list, max_length=20_000)
    color: str | None = Field(None, max_length=20)
    mesh: dict[str, Any] | list[dict[str, Any]] | None = Field(None, max_length=100)
    #: the part's mass (docs/format.md, "A part's physics"), checked by the model
    inertial: dict[str, Any] | None = Field(None, max_length=4)
    #: docs/format.md "collision": left out, the default geometry; [] never collides.
    collision: dict[str, Any] | list[dict[str, Any]] | None = Field(None, max_length=100)

    def to_shape(self, name: str, *, base: Path | None = None) -> Shape:
        """The shape; mesh files resolve against ``base`` (the parts folder) and must
        stay inside it (a request never names a file elsewhere on the disk)."""
        mesh = () if self.mesh is None else mesh_from_dict(name, self.mesh, base)
        collision = (None if self.collision is None else
                     mesh_from_dict(name, self.collision, base, field="collision"))
        for item in (*mesh, *(collision or ())):
            if item.kind == "file":
                inside_folder(base, item.file, f"shape '{name}': mesh file")
        inertial = (None if self.inertial is None
                    else Inertial.from_dict(self.inertial, f"shape '{name}'"))
        return Shape.create(name, self.points, self.lines, self.color, mesh, collision,
                            inertial=inertial)


def inside_folder(folder: Path | None, file: str | None, what: str) -> Path:
    """``folder / file`` when it stays inside ``folder`` (no absolute path, no ``..``
    out of it), else a ModelError naming ``what``."""
    if folder is None or not file:
        raise ModelError(f"{what} cannot be used here (there is no folder for meshes)")
    root = Path(folder).resolve()
    path = (root / file).resolve()
    if Path(file).is_absolute() or not path.is_relative_to(root):
        raise ModelError(f"{what} '{file}' must be a path inside the parts folder, "
                         "such as meshes/NAME.stl")
    return path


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
    limits: Limits | None = None
    transform: Matrix | None = None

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
    limits: Limits | None = None


#: An assembly in the file format (docs/format.md), checked by app.engine.files.assembly_from_dict.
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
