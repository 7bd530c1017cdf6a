"""Dependencies of the routers, as ``Annotated`` aliases (FastAPI's template style)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

from fastapi import Depends
from starlette.requests import HTTPConnection

from app.server.state import EditSession


@dataclass(frozen=True)
class Library:
    """The folders robots are opened from and saved to, and parts kept in."""

    robots: Path
    parts: Path


def get_session(conn: HTTPConnection) -> EditSession:
    return conn.app.state.session


def get_library(conn: HTTPConnection) -> Library:
    return conn.app.state.library


SessionDep = Annotated[EditSession, Depends(get_session)]
LibraryDep = Annotated[Library, Depends(get_library)]
