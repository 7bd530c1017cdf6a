"""Dependencies of the routers, as ``Annotated`` aliases (FastAPI's template style)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

from fastapi import Depends
from starlette.requests import HTTPConnection

from app.server.state import EditSession

#: Where a file lives: the user's workspace, or the library shipped in the repository.
WORKSPACE, LIBRARY = "workspace", "library"
PLACES = (WORKSPACE, LIBRARY)


def default_workspace() -> Path:
    """The user's folder for their own robots and parts: ``$ROBOT_BUILDER_WORKSPACE``, else
    ``$XDG_DATA_HOME/robot-builder`` (``~/.local/share/robot-builder``), outside the
    repository so the shipped library stays as shipped."""
    chosen = os.environ.get("ROBOT_BUILDER_WORKSPACE")
    if chosen:
        return Path(chosen).expanduser()
    data = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(data) / "robot-builder"


@dataclass(frozen=True)
class Library:
    """The shipped library (``robots``, ``parts``: read-only from the page unless
    ``edit_library``) and the user's ``workspace`` (``workspace/robots``,
    ``workspace/parts``), where the page's saves go."""

    robots: Path
    parts: Path
    workspace: Path = field(default_factory=default_workspace)
    edit_library: bool = False

    def folder(self, kind: str, where: str) -> Path:
        """The folder of ``kind`` ("robots" or "parts") in ``where`` (WORKSPACE, LIBRARY)."""
        if where == LIBRARY:
            return self.robots if kind == "robots" else self.parts
        return self.workspace / kind

    @property
    def imports(self) -> Path:
        """The workspace's ``imports/``: a folder per robot imported with its files (a
        zip, or several files chosen at once), which its parts' meshes refer to."""
        return self.workspace / "imports"

    def written_folders(self) -> list[tuple[Path, bool]]:
        """Every folder the server writes, each with whether the folders under it are
        written too (``imports/``): where leftovers of a killed write are looked for."""
        shallow = [self.robots, self.parts, self.parts / "meshes", self.workspace / "robots",
                   self.workspace / "parts", self.workspace / "parts" / "meshes",
                   self.workspace / "journal"]
        return [(f, False) for f in shallow] + [(self.imports, True)]

    def writable(self, where: str) -> bool:
        return where == WORKSPACE or self.edit_library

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
