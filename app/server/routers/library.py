"""The robot and part libraries and import (export: routers/export.py).

Two places hold files: the user's **workspace** (``workspace/robots``,
``workspace/parts``; where the page saves) and the **library** shipped in the
repository (``robots/``, ``parts/``; read-only unless the server was started with
``--edit-library``). Every file route takes ``?where=workspace|library``; reading
without it looks in the workspace first. The session's ``file`` is ``where/name``
("library/puma", "workspace/my arm"). Saving over an existing file is refused
(409) unless ``overwrite=true``: the page asks first.

File names come from the request path and go through app.engine.files.safe_path,
so they never leave their folder (a name with a slash is refused with a sentence,
not a 405); saves and renames are atomic (write_json_atomic, os.replace).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path as FilePath
from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, HTTPException, Path, Query, UploadFile
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from app.engine.errors import ModelError
from app.engine.files import (
    assembly_to_dict,
    check_meshes_inside,
    library_names,
    load_shape,
    robots_broken_by,
    safe_path,
    save_assembly,
    save_shape,
)
from app.engine.model import Assembly
from app.formats import assembly_from_dict, load_assembly
from app.formats.bundle import Ambiguous, import_bundle
from app.formats.xacro_import import xacro_form_args
from app.server.deps import LIBRARY, WORKSPACE, Library, LibraryDep, SessionDep
from app.server.schemas import AssemblyBody, Rename, ShapeBody, State

router = APIRouter(prefix="/api", tags=["library"])
CHAIN_SUFFIX = ".chain.json"
FileName = Path(min_length=1, max_length=105, description="a file name (.json optional)")
Where = Literal["workspace", "library"]
WhereQuery = Query(None, description="workspace or library (reading: workspace first)")
SaveWhere = Query("workspace", description="workspace, or library with --edit-library")
Overwrite = Query(False, description="replace a file of that name (the page asks first)")
WHAT = {"robots": "robot", "parts": "part"}


class Listing(BaseModel):
    """Every name (workspace and library, sorted, once each) and each place's own list."""

    names: list[str]
    workspace: list[str]
    library: list[str]
    edit_library: bool
    workspace_dir: str


def save_name(path: FilePath) -> str | None:
    """The name a robot opened from ``path`` is saved back under (None for a chain,
    which is saved as an assembly under a new name)."""
    return None if path.name.endswith(CHAIN_SUFFIX) else path.stem


def file_label(where: str, path: FilePath) -> str | None:
    """The session's ``file`` for a robot opened from ``path`` in ``where``."""
    name = save_name(path)
    return None if name is None else f"{where}/{name}"


def _listing(library: Library, kind: str) -> Listing:
    ws = library_names(library.folder(kind, WORKSPACE))
    lib = library_names(library.folder(kind, LIBRARY))
    return Listing(names=sorted(set(ws) | set(lib)), workspace=ws, library=lib,
                   edit_library=library.edit_library, workspace_dir=str(library.workspace))


def _find(library: Library, kind: str, name: str, where: str | None) -> tuple[str, FilePath]:
    """(place, path) of an existing file; 404 with a sentence when there is none."""
    places = [where] if where else [WORKSPACE, LIBRARY]
    for place in places:
        path = safe_path(library.folder(kind, place), name)
        if path.is_file():
            return place, path
    stem = safe_path(library.folder(kind, places[0]), name).stem
    shown = f"{kind}/" if where is None else f"the {where}'s {kind}/"
    raise HTTPException(404, f"there is no {WHAT[kind]} '{stem}' in {shown}")


def _writable(library: Library, kind: str, name: str, where: str) -> FilePath:
    if not library.writable(where):
        raise HTTPException(
            403, f"the shipped {kind}/ are read-only here: save into your workspace, "
            "or start the server with --edit-library"
        )
    return safe_path(library.folder(kind, where), name)


def _check_overwrite(path: FilePath, where: str, kind: str, overwrite: bool) -> None:
    if path.exists() and not overwrite:
        raise HTTPException(
            409, f"there is already a {WHAT[kind]} '{path.stem}' in the {where}'s {kind}/; "
            "replace it (overwrite) or choose another name"
        )


def _entry(library: Library, kind: str, name: str, where: str) -> FilePath:
    """The existing file ``name`` of ``where`` as its folder lists it: a link itself, not
    what it leads to (safe_path resolves; deleting or renaming a link touches the link)."""
    _find(library, kind, name, where)
    return library.folder(kind, where).resolve() / f"{_stem(name)}.json"


def _stem(name: str) -> str:
    return name[: -len(".json")] if name.endswith(".json") else name


def _delete(library: Library, kind: str, name: str, where: str) -> None:
    _writable(library, kind, name, where)
    _entry(library, kind, name, where).unlink()


def _rename(library: Library, kind: str, name: str, to: str, where: str,
            overwrite: bool) -> FilePath:
    _writable(library, kind, name, where)
    path = _entry(library, kind, name, where)
    safe_path(path.parent, to)  # a plain name of the folder, or refused
    target = path.parent / f"{_stem(to)}.json"  # the entry, not where a link of it leads
    if kind == "robots" and (path.name.endswith(CHAIN_SUFFIX)
                             != target.name.endswith(CHAIN_SUFFIX)):
        raise ModelError("a chain file keeps its .chain name, and an assembly cannot take one")
    if target != path:
        _check_overwrite(target, where, kind, overwrite)
        os.replace(path, target)
    return target


# -- robots -------------------------------------------------------------------------------
@router.get("/robots", response_model=Listing, summary="List the robots (workspace, library)")
def list_robots(library: LibraryDep) -> Listing:
    return _listing(library, "robots")


@router.get("/robots/{name:path}", summary="Read a robot file (without opening it)")
def read_robot(library: LibraryDep, name: str = FileName, where: Where | None = WhereQuery
               ) -> dict:
    _, path = _find(library, "robots", name, where)
    return assembly_to_dict(load_assembly(path, library=library.parts))


@router.post("/robots/{name:path}/open", response_model=State, summary="Open a robot")
def open_robot(session: SessionDep, library: LibraryDep, name: str = FileName,
               where: Where | None = WhereQuery) -> State:
    """Starts a fresh undo history; the page asks first when there are unsaved changes."""
    place, path = _find(library, "robots", name, where)
    assembly = load_assembly(path, library=library.parts)  # a chain opens as its stick figure
    change = session.commit(lambda _: assembly, file=file_label(place, path), history=False,
                            origin="open")
    return State.of(change)


@router.post("/robots/{name:path}/rename", summary="Rename a robot file")
def rename_robot(session: SessionDep, library: LibraryDep, body: Rename,
                 name: str = FileName, where: Where = SaveWhere,
                 overwrite: bool = Overwrite) -> Listing:
    """The open robot follows its file to the new name."""
    old = f"{where}/{safe_path(library.folder('robots', where), name).stem}"
    target = _rename(library, "robots", name, body.name, where, overwrite)
    with session.lock:
        if session.file == old:
            session.commit(lambda a: a, file=f"{where}/{target.stem}", origin="rename",
                           history=True)
    return _listing(library, "robots")


@router.delete("/robots/{name:path}", response_model=Listing, summary="Delete a robot file")
def delete_robot(session: SessionDep, library: LibraryDep, name: str = FileName,
                 where: Where = SaveWhere) -> Listing:
    """The open robot stays open, as not saved."""
    _delete(library, "robots", name, where)
    label = f"{where}/{safe_path(library.folder('robots', where), name).stem}"
    with session.lock:
        if session.file == label:
            session.commit(lambda a: a, file=None, saved=True, origin="delete")
    return _listing(library, "robots")


@router.put("/robots/{name:path}", response_model=State, summary="Save the assembly")
def save_robot(session: SessionDep, library: LibraryDep, name: str = FileName,
               where: Where = SaveWhere, overwrite: bool = Overwrite) -> State:
    """Save and Save as, into the workspace (or the library with --edit-library):
    atomic, self-contained (every shape embedded); chain files (``*.chain.json``) are
    never overwritten; an existing file only with ``overwrite``."""
    path = _writable(library, "robots", name, where)
    if path.name.endswith(CHAIN_SUFFIX):
        raise ModelError(f"'{path.stem}' names a chain file; save the assembly under another name")
    _check_overwrite(path, where, "robots", overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    with session.lock:
        save_assembly(session.assembly, path)
        return State.of(session.mark_saved(f"{where}/{path.stem}"))


# -- parts --------------------------------------------------------------------------------
@router.get("/parts", response_model=Listing, summary="List the parts (workspace, library)")
def list_parts(library: LibraryDep) -> Listing:
    return _listing(library, "parts")


@router.post("/parts/{name:path}/rename", response_model=Listing, summary="Rename a part file")
def rename_part(library: LibraryDep, body: Rename, name: str = FileName,
                where: Where = SaveWhere, overwrite: bool = Overwrite) -> Listing:
    _rename(library, "parts", name, body.name, where, overwrite)
    return _listing(library, "parts")


@router.get("/parts/{name:path}", response_model=ShapeBody, summary="Read a part")
def read_part(library: LibraryDep, name: str = FileName, where: Where | None = WhereQuery
              ) -> ShapeBody:
    return ShapeBody(**load_shape(_find(library, "parts", name, where)[1]).to_dict())


@router.delete("/parts/{name:path}", response_model=Listing, summary="Delete a part file")
def delete_part(library: LibraryDep, name: str = FileName, where: Where = SaveWhere
                ) -> Listing:
    _delete(library, "parts", name, where)
    return _listing(library, "parts")


@router.put("/parts/{name:path}", response_model=ShapeBody, summary="Save a part")
def save_part(library: LibraryDep, body: ShapeBody, name: str = FileName,
              where: Where = SaveWhere, overwrite: bool = Overwrite) -> ShapeBody:
    """Into the workspace's parts/ (or the library's with --edit-library). Refused when
    the new part would break a robot of the library that uses it (a hinge point it
    hangs on gone): save it under a new name then."""
    path = _writable(library, "parts", name, where)
    shape = body.to_shape(path.stem, base=path.parent)
    _check_overwrite(path, where, "parts", overwrite)
    broken = robots_broken_by(library.robots, library.parts, path.stem, shape)
    if broken:
        raise ModelError(
            f"part '{path.stem}' is used by {', '.join(broken)}, which would no longer load "
            "with it; save it under a new name"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    save_shape(shape, path)
    return ShapeBody(**shape.to_dict())


def assembly_from_body(body: dict, library: Library) -> Assembly:
    """An assembly sent as JSON (import, replace): read as if it were a file of the
    workspace's robots/ (so ``../parts/meshes/X.stl`` and ``../imports/NAME/...`` find
    their files), and refused when a mesh file item lies outside the workspace and the
    library (an absolute path, ``..`` out of them): a request never reads other files."""
    base = library.folder("robots", WORKSPACE)
    with contextlib.suppress(OSError):  # a path through it must exist to be followed
        base.mkdir(parents=True, exist_ok=True)
    new = assembly_from_dict(body, library=library.parts, base=base)
    check_meshes_inside(new, [library.workspace, library.parts, library.robots],
                        "the workspace and the library; import a robot with its mesh "
                        "files as a zip instead")
    return new


@router.post("/import", response_model=State, summary="Import an assembly (undoable)")
def import_(session: SessionDep, library: LibraryDep, body: AssemblyBody) -> State:
    """Body: an assembly file's JSON; it becomes the edited robot, not yet saved. Its
    mesh files must lie in the workspace or the library (:func:`assembly_from_body`)."""
    new = assembly_from_body(body, library)
    return State.of(session.commit(lambda _: new, file=None, origin="import"))


class ImportAnswer(State):
    """The session after an import with files: ``warnings`` (one sentence each: a mesh
    not found, ...) and ``folder``, where the files went (relative to the workspace)."""

    warnings: list[str]
    folder: str


class Choices(BaseModel):
    """Several robot files in one upload: the sentence, and their names to choose from
    (send one as ``robot``)."""

    detail: str
    choices: list[str]


@router.post("/import/files", response_model=ImportAnswer,
             summary="Import a robot with its mesh files (a zip, or several files; undoable)",
             responses={409: {"model": Choices, "description": "several robot files: "
                              "choose one and send it as robot"}})
async def import_files(
    session: SessionDep,
    library: LibraryDep,
    files: Annotated[list[UploadFile], File(description="one .zip, or a .urdf (or assembly "
                                            ".json) and its mesh files")],
    robot: Annotated[str | None, Form(max_length=400, description="the robot file to "
                                      "import, when there are several")] = None,
    args: Annotated[str | None, Form(max_length=20_000, description="a .xacro's "
                                     "arguments: a JSON object {\"NAME\": \"VALUE\"}")] = None,
) -> ImportAnswer | JSONResponse:
    """The files go into a fresh folder of the workspace's ``imports/`` (never the
    shipped library), checked as app.formats.bundle says; the robot file in them
    becomes the edited robot, not yet saved, its meshes read from that folder. Several
    robot files: 409 with a sentence naming them and their list, ``choices`` (send one
    as ``robot``). A ``.xacro`` is expanded with ``args`` (``$(arg NAME)``; a name it
    does not declare is refused). Refused:
    400 with one sentence, nothing kept, the session as it was."""
    xacro_args = xacro_form_args(args)
    uploads = [(f.filename or "upload", await f.read()) for f in files]

    def run() -> ImportAnswer | JSONResponse:
        try:
            imported, folder = import_bundle(uploads, library.imports, robot=robot,
                                             library=library.parts, args=xacro_args)
        except Ambiguous as e:
            return JSONResponse(status_code=409, content=Choices(detail=e.message,
                                                                 choices=e.choices).model_dump())
        new = imported.assembly
        try:
            change = session.commit(lambda _: new, file=None, origin="import")
        except BaseException:  # e.g. over the session's limits: nothing is kept
            shutil.rmtree(folder, ignore_errors=True)
            raise
        state = State.of(change)
        return ImportAnswer(**dict(state), warnings=imported.warnings,
                            folder=folder.relative_to(library.workspace).as_posix())

    return await run_in_threadpool(run)
