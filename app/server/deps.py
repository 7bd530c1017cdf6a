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

    def shown(self, path: str | Path) -> str:
        """``path`` as an error may show it: relative to the library (``robots/arm.json``),
        or only its name when it is elsewhere (no absolute paths leave the server)."""
        p = Path(path)
        for folder in (self.robots, self.parts):
            for base in {folder, folder.resolve()}:
                if p.is_relative_to(base):
                    return str(Path(folder.name) / p.relative_to(base))
        return p.name


def get_session(conn: HTTPConnection) -> EditSession:
    return conn.app.state.session


def get_library(conn: HTTPConnection) -> Library:
    return conn.app.state.library


SessionDep = Annotated[EditSession, Depends(get_session)]
LibraryDep = Annotated[Library, Depends(get_library)]
