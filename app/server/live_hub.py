"""The live hub: every change to every open page, in order; the pages' moves back.

The websocket /api/live (app/server/routers/live.py) only translates a socket to
calls of this module: :meth:`Hub.connect` gives a page its queue, whose items it
writes to the socket; the router reads a page's message (``parse_move``) and the
hub's :class:`Mover` applies it.

Server to page: one JSON ``state`` message per change (app.server.scene.message);
the first one after connecting, and every one after a change of structure,
carries the whole assembly and its geometry. A commit only hands the change to
the pages' queues (:class:`Outgoing`, one call into each event loop); the first
page to send it writes the text, once for all. The playhead of the planned
motion (app.server.playback.Player) is pushed too: the first message carries
it as ``"playback"``, and every new plan, play, pause, seek, speed, frame or
dropped plan sends ``{"type": "playback", "playback": status}`` to every page,
so a plan made or played in one tab shows in the others at once (``version``
orders them). A workspace cloud sampled from any tab (or viser's box) is pushed
to every page as ``{"type": "workspace", "structure", "samples", "points",
"colors"}`` (:func:`cloud_message`); a page drops one of another structure.
A self-collision report (app.server.collisions.CollisionWatch) whose verdict
differs from the last one pushed (the colliding limbs and pairs, or the error) is
pushed to every page as ``{"type": "collisions", "revision", "colliding", "limbs",
"pairs", "closest", "error", "seconds"}`` (the fields of GET /api/collisions), so
the pages draw the colliding limbs red and name the pair; the watch checks a change
only once every page's state message of it is sent (:meth:`Hub.state_sent`, at
most STATE_FIRST seconds), so the check never delays a slider's pose, and the 3D
view draws a change of structure only then too (:meth:`Hub.follow_view`); a page that connects
while the robot collides is sent the present report after the state. What the
3D view draws (app.server.viewer ``Viewer.draw``), changed from a page, viser's own
"Draw" dropdown or by opening a meshed robot, is pushed as ``{"type": "draw",
"draw": "lines"|"solids"|"both"}`` (and sent to a page as it connects), so every
page's draw-mode select says what the view shows. A
page that falls behind is sent only what supersedes its backlog (see
:func:`supersede`). Page to server:
``{"type": "values", "values": {limb: value}, "gesture": id, "id": n}``
moves joints; moves that arrive while one is applied are merged, for each page
and across pages (the newest value of each joint wins; see :class:`Mover`), and
the merged commit carries every page's gesture, so each page's drag stays one
undo step of its own (app.server.state.EditSession.commit). A
refused move, or a message that is not one (binary, not
JSON, nested too deeply, over routers/live.py's MAX_MESSAGE), is answered with
``{"type": "error", "message": sentence, "id": n}`` (``ids`` lists every merged
message) and changes nothing; the socket stays open.
"""

from __future__ import annotations

import asyncio
import base64
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from fastapi.concurrency import run_in_threadpool

from app.engine.errors import ModelError
from app.server.collisions import CollisionWatch, Report
from app.server.ik_service import Cloud, KinematicsService
from app.server.playback import Player
from app.server.point_pick import PointPicker
from app.server.scene import encode_points, message
from app.server.state import Change, EditSession
from app.server.viewer import Viewer

FULL, POSE, ERROR, PLAYBACK, CLOUD = "full", "pose", "error", "playback", "workspace"
SHOWN = "cloud"  # the workspace cloud shown or hidden (one toggle for every view)
PICK = "pick"  # a point clicked in the 3D view (app/server/point_pick.py): every one kept
COLLISIONS = "collisions"
DRAW = "draw"  # what the 3D view draws (lines, solids, both), whoever chose it
#: Longest a collision check or the 3D view waits for the pages' state message of its
#: change (seconds).
STATE_FIRST = 0.02


class Outgoing:
    """One change's state message for every page, written when a page first sends it:
    not while the session commits (so a commit only hands the change on), once for all
    the pages, and not at all when each page has a newer one to send instead."""

    __slots__ = ("_lock", "_text", "change")

    def __init__(self, change: Change) -> None:
        self.change = change
        self._text: str | None = None
        self._lock = threading.Lock()

    @property
    def written(self) -> bool:
        return self._text is not None

    def text(self, write: Callable[..., str] = message) -> str:
        """The message, written by ``write(change, full=...)`` (app.server.scene.message;
        the socket's sender passes its own) the first time it is asked for."""
        with self._lock:
            if self._text is None:
                self._text = write(self.change, full=self.change.structural)
            return self._text


#: What a page's queue holds: (kind, the message text or the change to write it from).
Item = tuple[str, "str | Outgoing"]


def _put_all(queues: tuple[asyncio.Queue, ...], item: Item) -> None:
    for queue in queues:
        queue.put_nowait(item)


class Hub:
    """Fans each change out to every connected page's queue (thread-safe): one call into
    each event loop a change, however many pages it serves."""

    def __init__(self, session: EditSession) -> None:
        self._pages: dict[asyncio.AbstractEventLoop, tuple[asyncio.Queue, ...]] = {}
        self._unsubscribe = session.subscribe(self._on_change)
        self._session = session
        self._player: Player | None = None
        self._collisions: CollisionWatch | None = None
        self._verdict: tuple = _verdict(None)  # the last verdict pushed: none collide
        self._draw: str | None = None  # the 3D view's draw mode, once a viewer is followed
        self._sent = threading.Condition()
        self._sent_revision: dict[int, int] = {}  # each page's queue: the newest change sent
        self.mover = Mover(session)

    def follow(self, player: Player) -> None:
        """Push ``player``'s playhead to every page (see the module notes)."""
        self._player = player
        player.subscribe(self._on_playback)

    def follow_kinematics(self, service: KinematicsService) -> None:
        """Push every workspace cloud ``service`` samples to every page (see the notes)."""
        service.watch(self._on_kinematics)

    def follow_picks(self, picker: PointPicker) -> None:
        """Push every point clicked in the 3D view to every page (app/server/point_pick.py)."""
        picker.subscribe(self._on_pick)

    def _on_pick(self, limb: str, point: int) -> None:
        if self._pages:
            self._fan_out((PICK, json.dumps({"type": "pick", "limb": limb, "point": point})))

    def follow_draw(self, viewer: Viewer) -> None:
        """Push what ``viewer`` draws to every page whenever it changes, from the page,
        viser's own dropdown or a meshed robot opened (see the module notes)."""
        self._draw = viewer.draw
        viewer.watch_draw(self._on_draw)

    def _on_draw(self, mode: str) -> None:
        self._draw = mode
        if self._pages:
            self._fan_out((DRAW, draw_message(mode)))

    def follow_collisions(self, watch: CollisionWatch) -> None:
        """Push every self-collision report of ``watch`` to every page (see the notes);
        its worker checks a change once every page's state message of it is sent
        (:meth:`state_sent`), so a slider's pose goes out first, the check after."""
        self._collisions = watch
        watch.subscribe(self._on_collisions)
        watch.after(self.state_sent)

    def follow_view(self, viewer: Viewer) -> None:
        """Have ``viewer`` draw a change of structure once every page's state message of it
        is sent (:meth:`state_sent`): its rebuild holds Python's lock for tens of
        milliseconds, which held the pages' message back as long."""
        viewer.after(self.state_sent)

    def state_sent(self, revision: int, timeout: float | None = None) -> bool:
        """Wait until every connected page's socket has sent the state message of change
        ``revision`` (or a newer one), at most ``timeout`` seconds (default STATE_FIRST);
        at once when no page is connected. Whether it was."""
        with self._sent:
            return self._sent.wait_for(
                lambda: all(r >= revision for r in self._sent_revision.values()),
                STATE_FIRST if timeout is None else timeout)

    def sent(self, queue: asyncio.Queue, revision: int) -> None:
        """The socket of ``queue`` has sent the state message of change ``revision``."""
        with self._sent:
            if id(queue) in self._sent_revision:
                self._sent_revision[id(queue)] = max(self._sent_revision[id(queue)], revision)
                self._sent.notify_all()

    def _on_collisions(self, report: Report) -> None:
        verdict = _verdict(report)
        if verdict == self._verdict:  # a page needs only what changes what it draws
            return
        self._verdict = verdict
        if self._pages:
            self._fan_out((COLLISIONS, collisions_message(report)))

    def _on_kinematics(self, kind: str, data: object) -> None:
        if kind == "workspace" and self._pages:
            assert isinstance(data, Cloud)
            self._fan_out((CLOUD, cloud_message(data)))
        elif kind == "cloud" and self._pages:  # shown or hidden, in every view
            self._fan_out((SHOWN, json.dumps({"type": "cloud", "shown": bool(data)})))

    def _fan_out(self, item: Item) -> None:
        for loop, queues in list(self._pages.items()):
            loop.call_soon_threadsafe(_put_all, queues, item)

    def _on_change(self, change: Change) -> None:
        if self._pages:
            self._fan_out((FULL if change.structural else POSE, Outgoing(change)))

    def _on_playback(self, status: dict) -> None:
        if self._pages:
            self._fan_out((PLAYBACK, json.dumps({"type": "playback", "playback": status},
                                                separators=(",", ":"))))

    def connect(self) -> asyncio.Queue:
        """A queue that first holds the full present state (with the playhead), then
        every change."""
        queue: asyncio.Queue = asyncio.Queue()
        with self._session.lock:
            extra = {"playback": self._player.status()} if self._player is not None else None
            queue.put_nowait((FULL, message(self._session.current(), full=True, extra=extra)))
            if self._draw is not None:
                queue.put_nowait((DRAW, draw_message(self._draw)))
            present = self._collisions.report if self._collisions is not None else None
            if present is not None and present.revision >= 0 and _verdict(present) != \
                    _verdict(None):  # a page starts with nothing colliding
                queue.put_nowait((COLLISIONS, collisions_message(present)))
            loop = asyncio.get_running_loop()
            self._pages[loop] = (*self._pages.get(loop, ()), queue)
            with self._sent:  # its first message (queued above) counts as sent
                self._sent_revision[id(queue)] = self._session.current().revision
        return queue

    def disconnect(self, queue: asyncio.Queue) -> None:
        with self._session.lock:
            pages = {loop: tuple(q for q in queues if q is not queue)
                     for loop, queues in self._pages.items()}
            self._pages = {loop: queues for loop, queues in pages.items() if queues}
        with self._sent:
            self._sent_revision.pop(id(queue), None)
            self._sent.notify_all()


def cloud_message(cloud: Cloud) -> str:
    """The JSON text of a workspace cloud for the pages: the structure it was sampled
    on, its points (base64 float32, as a state's) and colours (base64 uint8 r g b)."""
    rgb = cloud.colours.astype("u1").tobytes()
    return json.dumps({
        "type": "workspace", "structure": cloud.structure,
        "samples": len(cloud.workspace.points),
        "points": encode_points(cloud.workspace.points),
        "colors": base64.b64encode(rgb).decode("ascii"),
    }, separators=(",", ":"))


def draw_message(mode: str) -> str:
    """The JSON text telling the pages what the 3D view draws."""
    return json.dumps({"type": "draw", "draw": mode}, separators=(",", ":"))


def _verdict(report: Report | None) -> tuple:
    """What a page draws of a report: the colliding limbs and pairs, and the error."""
    if report is None:
        return ((), (), None)
    return (tuple(report.limbs), tuple(map(tuple, report.pairs)), report.error)


def collisions_message(report: Report) -> str:
    """The JSON text of a self-collision report for the pages (GET /api/collisions' fields)."""
    return json.dumps({"type": "collisions", **report.to_dict()}, separators=(",", ":"))


def supersede(backlog: list[Item]) -> list[str | Outgoing]:
    """What a page that fell behind still needs of its backlog of (kind, message), in order.

    Every state message carries all the values and points, and a full one the
    structure too, so of the states only the last full one and the last one after
    it are needed; of the playheads, the workspace clouds, the collision reports, the
    cloud toggles and the draw modes only the last; every error and pick is kept.
    """
    states = [i for i, (kind, _) in enumerate(backlog) if kind in (FULL, POSE)]
    fulls = [i for i in states if backlog[i][0] == FULL]
    heads = [i for i, (kind, _) in enumerate(backlog) if kind == PLAYBACK]
    clouds = [i for i, (kind, _) in enumerate(backlog) if kind == CLOUD]
    reports = [i for i, (kind, _) in enumerate(backlog) if kind == COLLISIONS]
    shown = [i for i, (kind, _) in enumerate(backlog) if kind == SHOWN]
    draws = [i for i, (kind, _) in enumerate(backlog) if kind == DRAW]
    keep = (set(states[-1:]) | set(fulls[-1:]) | set(heads[-1:]) | set(clouds[-1:])
            | set(reports[-1:]) | set(shown[-1:]) | set(draws[-1:]))
    return [text for i, (kind, text) in enumerate(backlog) if kind in (ERROR, PICK) or i in keep]


@dataclass
class Move:
    """Joint moves not yet applied, of one page or merged from several: later ones
    merged in (the newest value of each joint wins), with every gesture (drag id, None
    for none; each once, in order) and every message id, so that the session keeps one
    undo step a drag whichever pages' moves share a commit."""

    values: dict[str, float]
    gestures: tuple[str | None, ...]
    ids: list[object] = field(default_factory=list)

    def merge(self, newer: Move) -> Move:
        gestures = self.gestures + tuple(g for g in newer.gestures if g not in self.gestures)
        return Move({**self.values, **newer.values}, gestures, self.ids + newer.ids)


def error_message(sentence: str, ident: object, ids: list | None = None) -> str:
    """The JSON text of a refusal for a page: its sentence and the id(s) of its message."""
    out: dict = {"type": "error", "message": sentence, "id": ident}
    if ids is not None and len(ids) > 1:
        out["ids"] = ids
    return json.dumps(out)


class Mover:
    """Applies the pages' moves: those that arrive while one commit runs are merged, for
    each page and across pages (the newest value of each joint wins), into the next one.

    However many pages drag and however fast, the session sees at most one commit at a
    time and nothing queues up. A merged commit the model refuses is retried page by
    page, so each page hears only of its own refused move (an error on its queue).
    """

    def __init__(self, session: EditSession) -> None:
        self._session = session
        self._pending: list[tuple[asyncio.Queue, Move]] = []
        self._wake: asyncio.Event | None = None
        self._task: asyncio.Task | None = None

    def submit(self, queue: asyncio.Queue, move: Move) -> None:
        """Queue ``move`` of the page whose message queue is ``queue`` (event loop only)."""
        for k, (q, older) in enumerate(self._pending):
            if q is queue:
                self._pending[k] = (q, older.merge(move))
                break
        else:
            self._pending.append((queue, move))
        if self._task is None or self._task.done():
            self._wake = asyncio.Event()
            self._task = asyncio.get_running_loop().create_task(self._run())
        assert self._wake is not None
        self._wake.set()

    def forget(self, queue: asyncio.Queue) -> None:
        self._pending = [(q, m) for q, m in self._pending if q is not queue]

    async def _run(self) -> None:
        assert self._wake is not None
        while True:
            await self._wake.wait()
            self._wake.clear()
            while self._pending:
                batch, self._pending = self._pending, []
                replies = await run_in_threadpool(_apply, self._session, batch)
                for queue, reply in replies:
                    queue.put_nowait((ERROR, reply))  # one sender keeps the messages in order


def _apply(session: EditSession, batch: list[tuple[asyncio.Queue, Move]]
           ) -> list[tuple[asyncio.Queue, str]]:
    """Commit the batch as one change (each page's drag keeping its own undo step); if
    refused, each page's move on its own."""
    try:
        session.set_moves([(move.values, move.gestures) for _, move in batch], origin="page")
        return []
    except ModelError as e:
        if len(batch) == 1:
            queue, move = batch[0]
            return [(queue, error_message(e.message, move.ids[-1], move.ids))]
    replies = []
    for queue, move in batch:
        try:
            session.set_values(move.values, origin="page", gesture=move.gestures)
        except ModelError as e:
            replies.append((queue, error_message(e.message, move.ids[-1], move.ids)))
    return replies
