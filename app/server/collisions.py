"""The session's self-collision report, kept up to date after every change (docs/collision.md).

A listener of the edit session hands each change to one worker thread
(app.server.latest.Latest: the newest change wins, a stale one is dropped), so
a slider move pays only the hand-over; the worker waits for the live hub to
have written the pages' message of that change (``after``: the pose goes out
first, the check does not hold the interpreter meanwhile), then checks the new
pose with the collision model of the assembly's structure (built once per structure, the
hulls included, then reused by every move) and keeps the report: the
revision it is for, the colliding limbs and pairs, the closest pair and its
signed distance (metres). A robot whose geometry cannot be built (a mesh file
missing) has a report naming why, and no pairs. Watchers (``subscribe``) hear
of every new report, from the worker thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from app.collision import check_transforms, collision_model
from app.engine.errors import ModelError
from app.server.latest import Latest
from app.server.state import Change, EditSession

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Report:
    """One pose's verdict: ``limbs`` and ``pairs`` that collide, ``closest`` (``{"pair",
    "distance"}`` or None), ``error`` (why there is no check) and ``seconds`` the check took."""

    revision: int
    colliding: bool = False
    limbs: list[str] = field(default_factory=list)
    pairs: list[list[str]] = field(default_factory=list)
    closest: dict | None = None
    error: str | None = None
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def report_of(change: Change) -> Report:
    """Check the change's pose (the collision model of its structure, cached)."""
    t = time.perf_counter()
    try:
        model = collision_model(change.layout)
    except ModelError as e:
        return Report(change.revision, error=e.message)
    found = check_transforms(model, change.transforms)
    summary = found.summary(0)
    return Report(change.revision, summary["colliding"], found.colliding_limbs(0),
                  summary["pairs"], summary["closest"], seconds=time.perf_counter() - t)


class CollisionWatch:
    """Keeps :attr:`report` for the session's latest change (see the module)."""

    def __init__(self, session: EditSession, ready: Callable[[], None] = lambda: None) -> None:
        """``ready()`` is called before each check: the kernels' warm-up
        (app.server.warmup ``Warmup.wait_collision``), so the watch never compiles them."""
        self._ready = ready
        self._lock = threading.Lock()
        self._watchers: list[Callable[[Report], None]] = []
        self._report = Report(-1)
        self._first: Callable[[int], object] | None = None
        self._worker: Latest[Change] = Latest(self._work, name="collisions")
        self._worker.submit(session.current())
        self._unsubscribe = session.subscribe(self._worker.submit)

    @property
    def report(self) -> Report:
        with self._lock:
            return self._report

    def wait(self, timeout: float | None = None) -> Report:
        """The report once every change handed over so far is checked."""
        self._worker.wait_idle(timeout)
        return self.report

    def subscribe(self, watcher: Callable[[Report], None]) -> Callable[[], None]:
        """Call ``watcher(report)`` after every new report; returns the unsubscribe."""
        with self._lock:
            self._watchers.append(watcher)

        def unsubscribe() -> None:
            with self._lock:
                if watcher in self._watchers:
                    self._watchers.remove(watcher)
        return unsubscribe

    def after(self, first: Callable[[int], object] | None) -> None:
        """Have the worker call ``first(revision)`` before it checks a change (the live
        hub's wait for the pages' message of that change: the pose goes out first);
        None: check at once."""
        self._first = first

    def close(self) -> None:
        self._unsubscribe()
        self._worker.close()

    def _work(self, change: Change) -> None:
        self._ready()
        if self._first is not None:
            self._first(change.revision)
        report = report_of(change)
        with self._lock:
            if report.revision < self._report.revision:
                return
            self._report = report
            watchers = list(self._watchers)
        for watcher in watchers:
            try:
                watcher(report)
            except Exception:
                _log.exception("a collision watcher failed")
