"""Builds the app: the routers, the page from web/, error handling and the body limit.

``create_app(session, viewer=...)`` only wires things together; the state is
the :class:`~app.server.state.EditSession`, the 3D view the
:class:`~app.server.viewer.Viewer` (optional, for API tests without viser).
Every refused request answers ``{"detail": sentence}``: 400 for a ModelError,
404 for a missing file, 413 for a body over MAX_BODY, 422 for a malformed
request, 500 when the disk refuses a save (the old file stays whole).
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from pathlib import Path

import httpx
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.engine.errors import ModelError
from app.engine.files import PARTS_DIR, ROBOTS_DIR
from app.server.deps import Library
from app.server.ik_handle import IKHandle
from app.server.ik_service import KinematicsService
from app.server.routers import (
    assembly,
    edit,
    kinematics,
    library,
    live,
    motion,
    render,
    viser_proxy,
)
from app.server.state import EditSession
from app.server.viewer import Viewer

WEB_DIR = Path(__file__).resolve().parents[2] / "web"
#: Largest request body accepted (bytes).
MAX_BODY = 4 * 2**20
ROUTERS = [assembly.router, edit.router, library.router, render.router, live.router,
           motion.router, kinematics.router, viser_proxy.router]


class BodyLimit:
    """ASGI middleware: refuse a request body over ``limit`` bytes with 413 and a sentence."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            return await self._refuse(receive, send)
        # Read the whole body first (at most limit + one chunk), then replay it.
        chunks, seen, more = [], 0, True
        while more:
            event = await receive()
            if event["type"] != "http.request":
                return await self.app(scope, _replay([event]), send)
            chunks.append(event.get("body", b""))
            seen += len(chunks[-1])
            more = event.get("more_body", False)
            if seen > self.limit:
                return await self._refuse(receive, send)
        body = b"".join(chunks)
        await self.app(scope, _replay([{"type": "http.request", "body": body}], receive), send)

    async def _refuse(self, receive: Receive, send: Send) -> None:
        await JSONResponse(
            {"detail": f"the request body is over the {self.limit}-byte limit"}, status_code=413
        )({"type": "http"}, receive, send)


def _replay(events: list[Message], then: Receive | None = None) -> Receive:
    """An ASGI ``receive`` giving ``events`` first, then (if any) the original one."""
    pending = list(events)

    async def receive() -> Message:
        if pending:
            return pending.pop(0)
        if then is None:
            return {"type": "http.disconnect"}
        return await then()

    return receive


def _sentence(error: dict) -> str:
    if error.get("type") == "json_invalid":
        return "the request body is not valid JSON"
    where = ".".join(str(part) for part in error.get("loc", ())[1:]) or "request"
    return f"{where}: {error.get('msg', 'is not valid')}"


def create_app(
    session: EditSession,
    *,
    viewer: Viewer | None = None,
    robots: Path = ROBOTS_DIR,
    parts: Path = PARTS_DIR,
    web: Path = WEB_DIR,
) -> FastAPI:
    """The builder app over ``session``; ``viewer`` adds the 3D view at /viser/."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async with httpx.AsyncClient(timeout=30) as client:
            app.state.http = client
            yield

    app = FastAPI(
        title="Robot Builder",
        summary="Design parts, hang them on hinges, move them: the builder's API.",
        lifespan=lifespan,
    )
    app.state.session = session
    app.state.viewer = viewer
    app.state.library = Library(robots=Path(robots), parts=Path(parts))
    app.state.hub = live.Hub(session)
    app.state.kinematics = KinematicsService(session)
    app.state.ik_handle = IKHandle(app.state.kinematics, viewer) if viewer is not None else None

    @app.exception_handler(ModelError)
    async def model_error(_: Request, e: ModelError) -> JSONResponse:
        return JSONResponse({"detail": str(e)}, status_code=400)

    @app.exception_handler(OSError)
    async def disk_error(_: Request, e: OSError) -> JSONResponse:
        # A save that failed part way: the old file is whole (atomic writes), the edit kept.
        where = f" ({e.filename})" if e.filename else ""
        reason = e.strerror or str(e) or type(e).__name__
        return JSONResponse({"detail": f"the file could not be written{where}: {reason}"}, 500)

    @app.exception_handler(RequestValidationError)
    async def bad_request(_: Request, e: RequestValidationError) -> JSONResponse:
        errors = e.errors()
        return JSONResponse({"detail": _sentence(errors[0]) if errors else "bad request"}, 422)

    for router in ROUTERS:
        if viewer is not None or router is not viser_proxy.router:  # no viser, no proxy
            app.include_router(router)
    app.add_middleware(BodyLimit)
    app.mount("/", StaticFiles(directory=web, html=True), name="web")
    return app
