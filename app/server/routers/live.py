"""The websocket /api/live: every change to every open page, in order; slider moves back.

Server to page: one JSON ``state`` message per change (app.server.scene.message);
the first one after connecting, and every one after a change of structure,
carries the whole assembly and its geometry. A page that falls behind is
sent only what supersedes its backlog (see :func:`supersede`). Page to server:
``{"type": "values", "values": {limb: value}, "gesture": id, "id": n}``
moves joints (in order, one at a time); a refused move is answered with
``{"type": "error", "message": sentence, "id": n}`` and changes nothing.
"""

from __future__ import annotations

import asyncio
import json

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from app.engine.errors import ModelError
from app.server.deps import SessionDep
from app.server.scene import message
from app.server.schemas import Values
from app.server.state import Change, EditSession

router = APIRouter(prefix="/api", tags=["live"])
FULL, POSE, ERROR = "full", "pose", "error"
_FORM = 'a values message must be {"type": "values", "values": {"limb": number}}'


class Hub:
    """Fans each change out to every connected page's queue (thread-safe)."""

    def __init__(self, session: EditSession) -> None:
        self._pages: set[tuple[asyncio.AbstractEventLoop, asyncio.Queue]] = set()
        self._unsubscribe = session.subscribe(self._on_change)
        self._session = session

    def _on_change(self, change: Change) -> None:
        if not self._pages:
            return
        item = (FULL if change.structural else POSE, message(change, full=change.structural))
        for loop, queue in list(self._pages):
            loop.call_soon_threadsafe(queue.put_nowait, item)

    def connect(self) -> asyncio.Queue:
        """A queue that first holds the full present state, then every change."""
        queue: asyncio.Queue = asyncio.Queue()
        with self._session.lock:
            queue.put_nowait((FULL, message(self._session.current(), full=True)))
            self._pages.add((asyncio.get_running_loop(), queue))
        return queue

    def disconnect(self, queue: asyncio.Queue) -> None:
        with self._session.lock:
            self._pages = {p for p in self._pages if p[1] is not queue}


def supersede(backlog: list[tuple[str, str]]) -> list[str]:
    """What a page that fell behind still needs of its backlog of (kind, text), in order.

    Every state message carries all the values and points, and a full one the
    structure too, so of the states only the last full one and the last one after
    it are needed; every error is kept.
    """
    states = [i for i, (kind, _) in enumerate(backlog) if kind in (FULL, POSE)]
    fulls = [i for i in states if backlog[i][0] == FULL]
    keep = set(states[-1:]) | set(fulls[-1:])
    return [text for i, (kind, text) in enumerate(backlog) if kind == ERROR or i in keep]


async def _send(ws: WebSocket, queue: asyncio.Queue) -> None:
    while True:
        backlog = [await queue.get()]
        while not queue.empty():
            backlog.append(queue.get_nowait())
        for text in supersede(backlog):
            await ws.send_text(text)


def _move(session: EditSession, raw: str) -> str | None:
    try:
        data = json.loads(raw)
        fields = {k: v for k, v in data.items() if k in {"values", "gesture"}}
        request = Values.model_validate(fields)
        session.set_values(request.values, origin="page", gesture=request.gesture)
    except (ModelError, ValidationError, ValueError, AttributeError) as e:
        sentence = e.message if isinstance(e, ModelError) else _FORM
        return json.dumps({"type": "error", "message": sentence, "id": _id(raw)})
    return None


def _id(raw: str) -> object:
    try:
        return json.loads(raw).get("id")
    except (ValueError, AttributeError):
        return None


@router.websocket("/live")
async def live(ws: WebSocket, session: SessionDep) -> None:
    hub: Hub = ws.app.state.hub
    await ws.accept()
    queue = hub.connect()
    sender = asyncio.create_task(_send(ws, queue))
    try:
        while True:
            raw = await ws.receive_text()
            reply = await run_in_threadpool(_move, session, raw)
            if reply is not None:
                queue.put_nowait((ERROR, reply))  # one sender keeps the messages in order
    except WebSocketDisconnect:
        pass
    finally:
        hub.disconnect(queue)
        sender.cancel()
