"""The unsaved changes a former server left (app.server.journal): see, restore, discard.

``GET /api/journal`` answers ``{"offer": {"file", "name", "time"}}`` or ``{"offer": null}``;
``POST /api/journal/restore`` brings them back into the session (unsaved, one undoable
step over the robot's saved file), 400 with a sentence when there are none;
``POST /api/journal/discard`` drops them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict

from fastapi import APIRouter
from starlette.requests import HTTPConnection

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.formats import load_assembly
from app.server.deps import Library
from app.server.journal import Journal
from app.server.schemas import State
from app.server.state import EditSession

router = APIRouter(prefix="/api", tags=["journal"])


def saved_opener(library: Library) -> Callable[[str], Assembly | None]:
    """The saved assembly of a session file ``where/name`` from ``library``, or None."""

    def opener(file: str) -> Assembly | None:
        where, _, name = file.partition("/")
        if where not in ("workspace", "library") or not name:
            return None
        path = library.folder("robots", where) / f"{name}.json"
        try:
            return load_assembly(path, library=library.parts) if path.is_file() else None
        except ModelError:
            return None

    return opener


def make_journal(session: EditSession, library: Library) -> Journal:
    """The app's journal, in ``library``'s workspace (made by app.server.main)."""
    return Journal(session, library.workspace / "journal", parts=library.parts,
                   opener=saved_opener(library))


def _journal(conn: HTTPConnection) -> Journal:
    return conn.app.state.journal


@router.get("/journal", summary="Unsaved changes a former server left, to restore")
def read_offer(conn: HTTPConnection) -> dict:
    offer = _journal(conn).offer()
    return {"offer": asdict(offer) if offer is not None else None}


@router.post("/journal/restore", response_model=State,
             summary="Restore the unsaved changes a former server left")
def restore(conn: HTTPConnection) -> State:
    return State.of(_journal(conn).restore())


@router.post("/journal/discard", summary="Drop the unsaved changes a former server left")
def discard(conn: HTTPConnection) -> dict:
    _journal(conn).discard()
    return {"offer": None}
