"""One worker thread with a single "latest request" slot: the newest request wins.

A dragged handle sends poses faster than they can be solved. :meth:`Latest.submit`
puts a request in the one slot (replacing, and so dropping, any request still
waiting there) and returns at once; the worker takes whatever is in the slot
when it is free, so it is never more than one request behind the newest and
never works on a stale one while a newer one waits.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable
from typing import Any, Generic, TypeVar

_log = logging.getLogger(__name__)
T = TypeVar("T")
_EMPTY = object()


class Latest(Generic[T]):
    """Runs ``work(request)`` on a daemon thread, always for the newest request.

    ``done`` counts requests worked on, ``dropped`` those replaced while
    waiting. A failing ``work`` is logged and the worker carries on.
    """

    def __init__(self, work: Callable[[T], None], *, name: str = "latest") -> None:
        self._work = work
        self._cond = threading.Condition()
        self._slot: object = _EMPTY
        self._busy = False
        self._closed = False
        self.done = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, request: T) -> None:
        """Put ``request`` in the slot (dropping one still waiting there)."""
        with self._cond:
            if self._slot is not _EMPTY:
                self.dropped += 1
            self._slot = request
            self._cond.notify_all()

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until the slot is empty and nothing is being worked on; false on timeout."""
        with self._cond:
            return self._cond.wait_for(
                lambda: self._slot is _EMPTY and not self._busy, timeout=timeout
            )

    def newer(self, timeout: float) -> bool:
        """From within ``work``: wait at most ``timeout`` seconds for a newer request;
        whether one is waiting (or the worker is closing)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._slot is not _EMPTY or self._closed,
                                       timeout=timeout)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout=5)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._slot is not _EMPTY or self._closed)
                if self._closed:
                    return
                request, self._slot, self._busy = self._slot, _EMPTY, True
            try:
                self._work(request)  # type: ignore[arg-type]
            except Exception:
                _log.exception("a request failed")
            finally:
                with self._cond:
                    self._busy = False
                    self.done += 1
                    self._cond.notify_all()


class Deferred:
    """A session listener run on its own thread, for the newest change only.

    ``Deferred(listener)`` is itself a listener: the session calls it under its lock
    and it returns at once, so a slow view (viser's scene, the IK gizmo) no longer
    holds up every commit. Changes that come while the listener runs are merged, the
    newest wins; when a skipped one changed the structure the change passed on is
    marked structural (with that change's origin), so the view rebuilds from the newest.
    """

    def __init__(self, listener: Callable[[Any], None], *, name: str = "deferred") -> None:
        self._listener = listener
        self._lock = threading.Lock()
        self._pending: Any = None
        self._worker: Latest[None] = Latest(self._run, name=name)

    def __call__(self, change: Any) -> None:
        with self._lock:
            older = self._pending
            if older is not None and older.structural and not change.structural:
                change = dataclasses.replace(change, structural=True, origin=older.origin)
            self._pending = change
        self._worker.submit(None)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until every change passed on has been handled; false on timeout."""
        return self._worker.wait_idle(timeout)

    def close(self) -> None:
        self._worker.close()

    def _run(self, _: None) -> None:
        with self._lock:
            change, self._pending = self._pending, None
        if change is not None:
            self._listener(change)
