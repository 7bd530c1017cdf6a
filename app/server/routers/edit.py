"""Shapes and limbs of the assembly: add, change, remove (each one undoable step)."""

from __future__ import annotations

from fastapi import APIRouter, Path

from app.engine import edits
from app.server.deps import WORKSPACE, LibraryDep, SessionDep
from app.server.schemas import AddLimb, LimbPatch, ShapeBody, State, limb_fields

router = APIRouter(prefix="/api", tags=["edit"])
NamePath = Path(min_length=1, max_length=100)


@router.put("/shapes/{name}", response_model=State, summary="Add or replace a shape")
def put_shape(session: SessionDep, library: LibraryDep, body: ShapeBody,
              name: str = NamePath) -> State:
    """A ``mesh`` file is one uploaded to the parts folder (``meshes/NAME.stl``)."""
    shape = body.to_shape(name, base=library.folder("parts", WORKSPACE))
    return State.of(session.commit(lambda a: edits.put_shape(a, name, shape)))


@router.delete("/shapes/{name}", response_model=State, summary="Remove an unused shape")
def delete_shape(session: SessionDep, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: edits.remove_shape(a, name)))


@router.post("/limbs", response_model=State, summary="Add a limb (and its shape)")
def add_limb(session: SessionDep, library: LibraryDep, body: AddLimb) -> State:
    """Hang a limb on its parent's hinge: ``parent_points`` index the parent's shape,
    ``points`` the limb's own; ``new_shape`` adds the shape it uses in the same step."""
    shape = (body.new_shape.to_shape(body.shape, base=library.folder("parts", WORKSPACE))
             if body.new_shape is not None else None)
    new = body.to_limb()
    return State.of(session.commit(lambda a: edits.add_limb(a, new, shape)))


@router.patch("/limbs/{name}", response_model=State, summary="Change, rename or re-parent a limb")
def patch_limb(session: SessionDep, body: LimbPatch, name: str = NamePath) -> State:
    """Only the fields sent change; ``"parent": null`` makes the limb a root.
    A re-parenting that closes a chain is refused."""
    changes = limb_fields(body.model_dump(exclude_unset=True))
    return State.of(session.commit(lambda a: edits.update_limb(a, name, changes)))


@router.delete("/limbs/{name}", response_model=State, summary="Remove a limb and those hung on it")
def delete_limb(session: SessionDep, name: str = NamePath) -> State:
    return State.of(session.commit(lambda a: edits.remove_limb(a, name)))
