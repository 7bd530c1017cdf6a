"""Reach maps in the builder: one map job at a time, in a background thread,
with progress, cancellable; maps saved in the workspace's ``reach/`` folder.

A map is of the session's robot as it is when the job starts (its tool, its
joint values as the home the IK starts from). Cancelling keeps the chunks done
(app.kinematics.reach_run): starting the same map again resumes from them.
"""

from __future__ import annotations

import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.engine.errors import ModelError
from app.kinematics.reach_run import MapJob, ReachMap, load_map, run_map
from app.server.ik_service import KinematicsService
from app.server.state import EditSession

#: The largest map the builder computes (voxels within reach); the CLI takes more.
MAX_VOXELS = 400_000
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,80}$")


class Cancelled(Exception):
    """Raised from the progress callback to stop a job between chunks."""


@dataclass
class Status:
    """state: idle, running, done, cancelled or failed; done/total voxels; the map's name."""

    state: str = "idle"
    done: int = 0
    total: int = 0
    name: str | None = None
    error: str | None = None
    started: float = 0.0

    def to_dict(self) -> dict:
        out = {"state": self.state, "done": self.done, "total": self.total, "name": self.name,
               "error": self.error}
        if self.state == "running" and self.done and self.started:
            rate = self.done / max(time.monotonic() - self.started, 1e-9)
            out["seconds_left"] = (self.total - self.done) / rate
        return out


class ReachService:
    """The builder's reach-map job: start, status, cancel, the result, saved maps."""

    def __init__(self, session: EditSession, kinematics: KinematicsService, folder: Path) -> None:
        self.session, self.kin, self.folder = session, kinematics, folder
        self._lock = threading.Lock()
        self._status = Status()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._map: ReachMap | None = None

    def start(self, voxel: float, orientations: int = 0,
              bounds: tuple[float, ...] | None = None, chunk: int = 512) -> dict:
        """Check the job here (a ModelError for a bad one, nothing changed), then
        run it in the background; a running job is cancelled first."""
        with self.session.lock:
            change = self.session.current()
            tool = self.kin.tool(change.layout)
        job = MapJob(change.assembly, tool, voxel, orientations, bounds, chunk)
        if len(job.coords) > MAX_VOXELS:
            raise ModelError(
                f"{len(job.coords):,} voxels is over the builder's {MAX_VOXELS:,}; use a larger "
                "voxel, smaller bounds, or robot-builder reach"
            )
        self.cancel(wait=True)
        name = f"{re.sub(r'[^A-Za-z0-9_.-]', '_', change.assembly.name)[:40]}-{job.key}"
        with self._lock:
            self._stop = threading.Event()
            self._status = Status("running", 0, len(job.coords), name, None, time.monotonic())
            self._map = None
            stop = self._stop
            self._thread = threading.Thread(
                target=self._run, args=(job, name, stop), name="reach-map", daemon=True
            )
            self._thread.start()
            return self._status.to_dict()

    def _run(self, job: MapJob, name: str, stop: threading.Event) -> None:
        def progress(done: int, total: int) -> None:
            if stop.is_set():
                raise Cancelled
            with self._lock:
                self._status.done, self._status.total = done, total

        try:
            result = run_map(job, self.folder / f"{name}.npz", progress=progress)
        except Cancelled:
            with self._lock:
                self._status.state = "cancelled"
            return
        except Exception as e:  # reported in the status, not lost in a thread
            with self._lock:
                self._status.state, self._status.error = "failed", str(e)
            return
        with self._lock:
            self._map = result
            self._status.state, self._status.done = "done", self._status.total

    def cancel(self, *, wait: bool = False) -> dict:
        """Stop the running job after its current chunk (``wait``: until it has)."""
        with self._lock:
            thread = self._thread
            self._stop.set()
        if wait and thread is not None:
            thread.join()
        return self.status()

    def status(self) -> dict:
        with self._lock:
            return self._status.to_dict()

    def result(self) -> dict:
        """The finished (or loaded) map: centers, index, manipulability, settings."""
        with self._lock:
            m = self._map
        if m is None:
            raise ModelError("no reach map is ready: start one or load a saved one")
        return {
            "name": self._status.name,
            "centers": np.round(m.centers, 9).tolist(),
            "index": m.index.tolist(),
            "manipulability": m.manipulability.tolist(),
            "settings": m.settings,
            "volume": m.volume,
        }

    def saved(self) -> list[str]:
        """The maps in the workspace's reach/ folder, by name."""
        if not self.folder.is_dir():
            return []
        return sorted(p.stem for p in self.folder.glob("*.npz"))

    def load(self, name: str) -> dict:
        """Make a saved map the result (a running job is cancelled)."""
        if not _NAME.match(name):
            raise ModelError(f"a map name is letters, digits, '_', '-' and '.', not {name!r}")
        path = self.folder / f"{name}.npz"
        if not path.is_file():
            raise ModelError(f"there is no saved reach map '{name}'")
        m = load_map(path)
        self.cancel(wait=True)
        with self._lock:
            self._map = m
            self._status = Status("done", len(m.index), len(m.index), name)
            return self._status.to_dict()
