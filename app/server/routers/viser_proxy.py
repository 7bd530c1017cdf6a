"""viser behind the app's own port: its client page at /viser/ and its websocket.

The viser client connects to the websocket at its own address without the
trailing slash (ws://HOST:PORT/viser), so one address serves the page, the
API and the 3D view. HTTP goes through httpx, the websocket through the
``websockets`` client; viser's subprotocol (its version) is passed on, and the
run's secret added (app.server.viser_gate: viser admits nobody else). Its pages may
be framed only by the builder's own page: this origin, or the same server under its
other loopback name (app.server.guard.other_loopback), where the page frames it from.
"""

from __future__ import annotations

import asyncio
import contextlib

import websockets
from fastapi import APIRouter, Request, Response, WebSocket, WebSocketDisconnect
from fastapi.responses import RedirectResponse
from websockets.asyncio.client import connect

from app.server.deps import HttpDep, RequireViewerDep
from app.server.guard import other_loopback
from app.server.viser_gate import HEADER

router = APIRouter(tags=["viser"], include_in_schema=False)
#: Largest websocket message passed through (viser's renders can be big).
MAX_MESSAGE = 64 * 2**20


@router.get("/viser")
def viser_root() -> RedirectResponse:
    return RedirectResponse("/viser/")


@router.get("/viser/{path:path}")
async def viser_http(request: Request, path: str, client: HttpDep,
                     viewer: RequireViewerDep) -> Response:
    upstream = await client.get(
        f"http://127.0.0.1:{viewer.port}/{path}",
        params=request.query_params,
        headers={"Accept-Encoding": "identity"},
    )
    other = other_loopback(request.headers.get("host", ""))
    framers = " ".join(["'self'", *([f"{request.url.scheme}://{other}"] if other else [])])
    return Response(
        upstream.content,
        status_code=upstream.status_code,
        media_type=upstream.headers.get("content-type"),
        headers={"Content-Security-Policy": f"frame-ancestors {framers}"},
    )


@router.websocket("/viser")
async def viser_ws(ws: WebSocket, viewer: RequireViewerDep) -> None:
    offered = [p.strip() for p in ws.headers.get("sec-websocket-protocol", "").split(",") if p]
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{viewer.port}",
            subprotocols=offered or None,  # type: ignore[arg-type]
            additional_headers={HEADER: viewer.secret},
            max_size=MAX_MESSAGE,
            compression=None,
            open_timeout=10,
        )
    except (OSError, websockets.InvalidHandshake):
        await ws.close(1011)
        return
    await ws.accept(subprotocol=upstream.subprotocol)

    async def page_to_viser() -> None:
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            data = msg.get("bytes")
            await upstream.send(data if data is not None else msg.get("text", ""))

    async def viser_to_page() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await ws.send_bytes(data)
            else:
                await ws.send_text(data)

    tasks = [asyncio.create_task(page_to_viser()), asyncio.create_task(viser_to_page())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await ws.close()
