"""Running the builder: viser, the app and uvicorn together, in the foreground or a thread.

``Builder(assembly, ...)`` makes the session, the viewer and the app (and so its
services, app.server.services, with viser's motion timeline);
:meth:`Builder.start` runs uvicorn in a thread and returns once it listens
(tests, benchmarks); :meth:`Builder.serve` does that and waits (the CLI). Port 0 picks
a free port; :attr:`Builder.url` is the one address to open.
"""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Literal

import uvicorn

from app.engine.model import Assembly
from app.engine.resources import PARTS_DIR, ROBOTS_DIR
from app.server.guard import TOKEN_PARAM, allowed_hosts, is_loopback, new_token
from app.server.main import create_app
from app.server.services import Services, services_of
from app.server.state import EditSession
from app.server.viewer import Viewer
from app.server.warmup import WARMUP, Say

#: Largest websocket message uvicorn accepts (viser renders come back through the proxy).
WS_MAX_SIZE = 64 * 2**20
#: Seconds a page's socket may leave a ping unanswered before it is closed (uvicorn's 20
#: dropped pages of a busy server; a page whose socket closes connects again).
WS_PING_TIMEOUT = 60.0


class Builder:
    """One builder process: session, viser (on ``viser_port``, 0 = any) and the app.

    ``allow_hosts``: Host names answered besides the bound address and the
    loopback names (app.server.guard). Bound to a non-loopback ``host``, the
    app needs an access token (``token``, or a fresh random one), shown in :attr:`url`.
    ``file`` is the session's ``where/name`` ("library/puma"); ``robots``/``parts``
    the shipped library, ``workspace`` the user's folder (see app.server.deps)."""

    def __init__(
        self,
        assembly: Assembly,
        *,
        file: str | None = None,
        host: str = "127.0.0.1",
        port: int = 8000,
        viser_port: int = 0,
        robots: Path = ROBOTS_DIR,
        parts: Path = PARTS_DIR,
        allow_hosts: Iterable[str] = (),
        token: str | None = None,
        workspace: Path | None = None,
        edit_library: bool = False,
        warm: Literal["wait", "background"] = "wait",
    ) -> None:
        self.warm = warm
        if warm == "background":
            WARMUP.defer()  # the numpy engine until serve() has warmed the compiled one
        self.token = token if token is not None or is_loopback(host) else new_token()
        self.session = EditSession(assembly, file=file)
        self.viewer = Viewer(self.session, host="127.0.0.1", port=viser_port, deferred=True,
                             own_site=self.token is None)
        self.app = create_app(self.session, viewer=self.viewer, robots=robots, parts=parts,
                              hosts=allowed_hosts(host, allow_hosts), token=self.token,
                              workspace=workspace, edit_library=edit_library, timeline=True)
        self.services: Services = services_of(self.app)
        self.timeline = self.services.timeline
        config = uvicorn.Config(
            self.app, host=host, port=port, log_level="warning", ws_max_size=WS_MAX_SIZE,
            ws_ping_interval=20.0, ws_ping_timeout=WS_PING_TIMEOUT,
        )
        self.server = uvicorn.Server(config)
        self.host = host
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port the app listens on (after start; the requested one before)."""
        servers = getattr(self.server, "servers", None)
        if servers and servers[0].sockets:
            return servers[0].sockets[0].getsockname()[1]
        return self.server.config.port

    @property
    def url(self) -> str:
        """The address to open (with ``?token=...`` when the app needs its token)."""
        shown = "127.0.0.1" if self.host in {"0.0.0.0", "::"} else self.host
        shown = f"[{shown}]" if ":" in shown else shown
        query = f"?{TOKEN_PARAM}={self.token}" if self.token is not None else ""
        return f"http://{shown}:{self.port}/{query}"

    def serve(self, ready: Callable[[Builder], None] | None = None, say: Say = print) -> None:
        """Run until interrupted (Ctrl+C), then stop; ``ready(self)`` is called once the
        app listens (its port is then known, even when 0 was asked for). With
        ``warm="background"`` numba compiles after that, in the background, and ``say``
        hears when it begins and ends (app.server.warmup)."""
        self.start()
        if ready is not None:
            ready(self)
        if self.warm == "background":
            WARMUP.start(say, own_process=True)
        try:
            while self._thread is not None and self._thread.is_alive():
                self._thread.join(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()

    def start(self, timeout: float = 20.0) -> Builder:
        """Run uvicorn in a daemon thread; return once it accepts connections.

        With ``warm="wait"`` the IK kernels and the closed form's are compiled (or
        loaded from numba's cache) first, before the server listens: loading them
        holds the interpreter for a while, which must not stall the page's first
        requests nor its first drag (``"background"``: serve() warms them after, on
        the numpy engine until then). Then every object made so far is frozen out
        of the garbage collector's passes (``gc.freeze``)."""
        if self.warm == "wait":
            WARMUP.wait()  # waits for the service's own warm-up if it has begun
        # What exists now (libraries, kernels, the robot) lives as long as the process:
        # keep it out of the collector's full passes, which otherwise walk it all (a
        # 78 ms stop of every thread under eight dragging pages, against 3.5 ms).
        gc.collect()
        gc.freeze()
        self._thread = threading.Thread(target=self.server.run, daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if time.monotonic() > deadline or not self._thread.is_alive():
                raise RuntimeError("the builder server did not start")
            time.sleep(0.02)
        return self

    def stop(self) -> None:
        WARMUP.stop()
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10)
        self.viewer.close()
