"""The robot and part libraries (robots/, parts/) and import (export: routers/export.py).

File names come from the request path and go through app.engine.files.safe_path,
so they never leave their folder; saves are atomic (write_json_atomic).
"""

from __future__ import annotations

from pathlib import Path as FilePath

from fastapi import APIRouter, HTTPException, Path

from app.engine.errors import ModelError
from app.engine.files import (
    assembly_to_dict,
    library_names,
    load_shape,
    robots_broken_by,
    safe_path,
    save_assembly,
    save_shape,
)
from app.formats import assembly_from_dict, load_assembly
from app.server.deps import LibraryDep, SessionDep
from app.server.schemas import AssemblyBody, Names, ShapeBody, State

router = APIRouter(prefix="/api", tags=["library"])
CHAIN_SUFFIX = ".chain.json"
FileName = Path(min_length=1, max_length=105, description="a file name (.json optional)")


def save_name(path: FilePath) -> str | None:
    """The robots/ name a robot opened from ``path`` is saved back under (None for a
    chain, which is saved as an assembly under a new name)."""
    return None if path.name.endswith(CHAIN_SUFFIX) else path.stem


def _existing(folder: FilePath, name: str, what: str) -> FilePath:
    path = safe_path(folder, name)
    if not path.is_file():
        raise HTTPException(404, f"there is no {what} '{path.stem}' in {folder.name}/")
    return path


@router.get("/robots", response_model=Names, summary="List the robots in robots/")
def list_robots(library: LibraryDep) -> Names:
    return Names(names=library_names(library.robots))


@router.get("/robots/{name}", summary="Read a robot file (without opening it)")
def read_robot(library: LibraryDep, name: str = FileName) -> dict:
    path = _existing(library.robots, name, "robot")
    return assembly_to_dict(load_assembly(path, library=library.parts))


@router.post("/robots/{name}/open", response_model=State, summary="Open a robot for editing")
def open_robot(session: SessionDep, library: LibraryDep, name: str = FileName) -> State:
    """Starts a fresh undo history; the page asks first when there are unsaved changes."""
    path = _existing(library.robots, name, "robot")
    assembly = load_assembly(path, library=library.parts)  # a chain opens as its stick figure
    change = session.commit(lambda _: assembly, file=save_name(path), history=False,
                            origin="open")
    return State.of(change)


@router.put("/robots/{name}", response_model=State, summary="Save the assembly as robots/NAME.json")
def save_robot(session: SessionDep, library: LibraryDep, name: str = FileName) -> State:
    """Save and Save as: atomic, self-contained (every shape embedded); chain files
    (``*.chain.json``) are never overwritten."""
    path = safe_path(library.robots, name)
    if path.name.endswith(CHAIN_SUFFIX):
        raise ModelError(f"'{path.stem}' names a chain file; save the assembly under another name")
    library.robots.mkdir(parents=True, exist_ok=True)
    with session.lock:
        save_assembly(session.assembly, path)
        return State.of(session.mark_saved(path.stem))


@router.get("/parts", response_model=Names, summary="List the parts in parts/")
def list_parts(library: LibraryDep) -> Names:
    return Names(names=library_names(library.parts))


@router.get("/parts/{name}", response_model=ShapeBody, summary="Read a part")
def read_part(library: LibraryDep, name: str = FileName) -> ShapeBody:
    return ShapeBody(**load_shape(_existing(library.parts, name, "part")).to_dict())


@router.put("/parts/{name}", response_model=ShapeBody, summary="Save a part as parts/NAME.json")
def save_part(library: LibraryDep, body: ShapeBody, name: str = FileName) -> ShapeBody:
    """Refused when the new part would break a robot of robots/ that uses it (a hinge
    point it hangs on gone): save it under a new name then."""
    path = safe_path(library.parts, name)
    shape = body.to_shape(path.stem, base=library.parts)
    broken = robots_broken_by(library.robots, library.parts, path.stem, shape)
    if broken:
        raise ModelError(
            f"part '{path.stem}' is used by {', '.join(broken)}, which would no longer load "
            "with it; save it under a new name"
        )
    library.parts.mkdir(parents=True, exist_ok=True)
    save_shape(shape, path)
    return ShapeBody(**shape.to_dict())


@router.post("/import", response_model=State, summary="Import an assembly (undoable)")
def import_(session: SessionDep, library: LibraryDep, body: AssemblyBody) -> State:
    """Body: an assembly file's JSON; it becomes the edited robot, not yet saved."""
    new = assembly_from_dict(body, library=library.parts)
    return State.of(session.commit(lambda _: new, file=None, origin="import"))
