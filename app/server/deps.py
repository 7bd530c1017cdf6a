"""Dependencies of the routers, as ``Annotated`` aliases (FastAPI's template style)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Depends, WebSocket, WebSocketException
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


def same_origin(ws: WebSocket) -> None:
    """Refuse a websocket opened by a page of another site (cross-site websocket
    hijacking: browsers let any page open one). Clients without an Origin pass."""
    origin = ws.headers.get("origin")
    if origin and urlsplit(origin).netloc != ws.headers.get("host"):
        raise WebSocketException(code=1008, reason="cross-origin websocket refused")


SessionDep = Annotated[EditSession, Depends(get_session)]
LibraryDep = Annotated[Library, Depends(get_library)]
SameOrigin = Depends(same_origin)
