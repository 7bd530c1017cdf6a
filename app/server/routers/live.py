"""The websocket /api/live: the socket translated to calls of the live hub
(app/server/live_hub.py, where the messages both ways are described).

A page connects and gets its queue from the hub; one sender task writes the queue's
items to the socket (of a backlog only what supersedes it, :func:`supersede`; a
whole assembly's state written off the event loop); each message the page sends is
read by :func:`parse_move` and handed to the hub's Mover, or answered with its error.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Mapping
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from app.server.deps import HubDep
from app.server.live_hub import CLOUD as CLOUD
from app.server.live_hub import COLLISIONS as COLLISIONS
from app.server.live_hub import ERROR as ERROR
from app.server.live_hub import FULL as FULL
from app.server.live_hub import PLAYBACK as PLAYBACK
from app.server.live_hub import POSE as POSE
from app.server.live_hub import Hub, Move, error_message
from app.server.live_hub import supersede as supersede
from app.server.scene import message
from app.server.schemas import Values

router = APIRouter(prefix="/api", tags=["live"])
_FORM = 'a values message must be {"type": "values", "values": {"limb": number}}'
#: Longest page-to-server message (characters); a values message is far shorter.
MAX_MESSAGE = 256 * 1024


def parse_move(raw: str | bytes | None) -> Move | str:
    """A page's message as a Move, or the error message (JSON text) to answer it with."""
    if not isinstance(raw, str):
        return error_message("the live socket takes JSON text messages, not binary ones", None)
    if len(raw) > MAX_MESSAGE:
        return error_message(f"the message has {len(raw)} characters, over the limit of "
                      f"{MAX_MESSAGE}", None)
    try:
        data = json.loads(raw)
    except RecursionError:
        return error_message("the message is nested too deeply", None)
    except ValueError:
        return error_message(_FORM, None)
    ident = data.get("id") if isinstance(data, dict) else None
    if not isinstance(ident, int | str | None) or isinstance(ident, bool):
        ident = None
    if not isinstance(data, dict):
        return error_message(_FORM, None)
    try:
        request = Values.model_validate({k: v for k, v in data.items()
                                         if k in {"values", "gesture"}})
    except ValidationError as e:
        first: Mapping[str, Any] = e.errors()[0] if e.errors() else {}
        where = ".".join(str(p) for p in first.get("loc", ()))
        return error_message(f"{_FORM}: {where}: {first.get('msg', 'is not valid')}", ident)
    return Move(dict(request.values), (request.gesture,), [ident])



async def _send(ws: WebSocket, queue: asyncio.Queue, hub: Hub) -> None:
    while True:
        backlog = [await queue.get()]
        while not queue.empty():
            backlog.append(queue.get_nowait())
        for item in supersede(backlog):
            if isinstance(item, str):
                await ws.send_text(item)
                continue
            if item.written or not item.change.structural:
                text = item.text(message)  # a pose: quicker written here than in a thread
            else:  # a whole assembly: written off the event loop
                text = await run_in_threadpool(item.text, message)
            await ws.send_text(text)
            hub.sent(queue, item.change.revision)


@router.websocket("/live")
async def live(ws: WebSocket, hub: HubDep) -> None:
    """Moves are handed to the hub's :class:`Mover` (merged, newest wins): however fast
    pages send, none is more than one commit behind, and no backlog builds."""
    await ws.accept()
    queue = hub.connect()
    sender = asyncio.create_task(_send(ws, queue, hub))
    try:
        while True:
            event = await ws.receive()
            if event["type"] == "websocket.disconnect":
                break
            text = event.get("text")
            move = parse_move(text if text is not None else event.get("bytes"))
            if isinstance(move, str):
                queue.put_nowait((ERROR, move))
            else:
                hub.mover.submit(queue, move)
    except WebSocketDisconnect:
        pass
    finally:
        hub.mover.forget(queue)
        hub.disconnect(queue)
        sender.cancel()
