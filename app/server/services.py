"""The builder's services: every long-lived object of one app, made in one place.

:func:`make_services` builds them over one :class:`~app.server.state.EditSession`,
in the order their listeners must hear a change (the journal, the pages' hub, the
player, the collision watch): the file store (app.formats.store.Library), the
journal of unsaved work, the live hub and its mover, the playback player, the
kinematics service (and its warm-up), the IK drag handle and the motion timeline
in viser (when there is a viewer), the self-collision watch, the reach maps and
the streamed physics preview (app.server.sim_runner).
:class:`Services` holds them, frozen; app.server.main keeps it on the app and
the routers take each one through a typed dependency of app.server.deps.
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

from app.engine.untrusted import remove_leftovers
from app.formats.store import Library, default_workspace
from app.server.collisions import CollisionWatch
from app.server.ik_handle import IKHandle
from app.server.ik_service import KinematicsService
from app.server.joint_arc import JointRange
from app.server.journal import Journal, make_journal
from app.server.live_hub import Hub
from app.server.playback import Player
from app.server.point_pick import PointPicker
from app.server.reach_service import ReachService
from app.server.reach_view import ReachDisplay, ReachView
from app.server.sim_runner import SimRunner
from app.server.state import EditSession
from app.server.timeline import Timeline
from app.server.viewer import Viewer
from app.server.warmup import Warmup

#: Seconds the viser proxy waits for viser's answer to one request.
HTTP_TIMEOUT = 30.0


class Http:
    """The app's one HTTP client (the viser proxy's), open while the app runs."""

    def __init__(self) -> None:
        self._client: httpx.AsyncClient | None = None

    @contextlib.asynccontextmanager
    async def running(self) -> AsyncIterator[None]:
        """Open the client for the app's lifespan; closed after."""
        async with httpx.AsyncClient(timeout=HTTP_TIMEOUT) as client:
            self._client = client
            yield

    @property
    def client(self) -> httpx.AsyncClient:
        if self._client is None:
            raise RuntimeError("the app's HTTP client is open only while the app runs")
        return self._client


@dataclass(frozen=True)
class Services:
    """Everything the routers use, of one app (see the module notes). ``viewer``,
    ``ik_handle``, ``timeline``, ``picker`` (points clicked in 3D) and ``joint_range``
    (the selected joint's arc in 3D) are None without a 3D view (API tests);
    ``timeline`` also when not asked for."""

    session: EditSession
    library: Library
    viewer: Viewer | None
    journal: Journal
    hub: Hub
    player: Player
    warmup: Warmup
    kinematics: KinematicsService
    ik_handle: IKHandle | None
    collisions: CollisionWatch
    reach: ReachService
    timeline: Timeline | None
    picker: PointPicker | None
    joint_range: JointRange | None
    simulation: SimRunner
    http: Http

    def close(self) -> None:
        """Stop the worker threads that outlive a request: the collision watch's, the
        streamed simulation's (if one runs), and the journal's (what is unsaved stays in
        the workspace for the next run)."""
        self.collisions.close()
        self.simulation.close()
        self.journal.close()


def make_services(
    session: EditSession,
    *,
    library: Library,
    warmup: Warmup,
    viewer: Viewer | None = None,
    timeline: bool = False,
) -> Services:
    """Every service of one app over ``session`` (the one function that makes them).

    Leftovers of writes killed part way are removed from the folders ``library``
    writes first; ``warmup`` is the compiled kinematics' readiness (app.server.warmup);
    ``viewer`` adds the IK handle and the colliding limbs drawn red in 3D, and with
    ``timeline`` viser's motion timeline.
    """
    for folder, deep in library.written_folders():
        remove_leftovers(folder, recursive=deep)  # left by saves and imports killed part way
    journal = make_journal(session, library)  # unsaved work survives
    hub = Hub(session)
    player = Player(session)
    hub.follow(player)  # every page hears of plans and playing
    kinematics = KinematicsService(session, warmup)
    hub.follow_kinematics(kinematics)  # every page sees each cloud
    ik_handle = IKHandle(kinematics, viewer) if viewer is not None else None
    collisions = CollisionWatch(session, warmup.wait_collision)  # GET /api/collisions
    hub.follow_collisions(collisions)  # every page sees each report
    picker = joint_range = None
    if viewer is not None:
        collisions.subscribe(viewer.on_collisions)  # colliding limbs red in 3D
        picker = PointPicker(viewer)  # points clicked in 3D (app/server/point_pick.py)
        hub.follow_picks(picker)  # every page hears of each click
        hub.follow_draw(viewer)  # every page's draw-mode select follows the 3D view's
        hub.follow_view(viewer)  # a rebuild in 3D after the pages' message of it
        joint_range = JointRange(viewer)  # the selected joint's arc in 3D
    display = ReachDisplay(ReachView(viewer.server) if viewer is not None else None)
    reach = ReachService(session, kinematics, library.workspace / "reach", display)
    return Services(
        session=session, library=library, viewer=viewer, journal=journal, hub=hub,
        player=player, warmup=warmup, kinematics=kinematics, ik_handle=ik_handle,
        collisions=collisions, reach=reach,
        timeline=Timeline(viewer, player, warmup.wait_collision)
        if viewer is not None and timeline else None,
        picker=picker, joint_range=joint_range, simulation=SimRunner(session, viewer),
        http=Http(),
    )


def library_of(robots: Path, parts: Path, workspace: Path | None,
               edit_library: bool) -> Library:
    """The app's file store: ``workspace`` None for the default one (app.formats.store)."""
    return Library(robots=Path(robots), parts=Path(parts),
                   workspace=Path(workspace) if workspace is not None else default_workspace(),
                   edit_library=edit_library)


def services_of(app: Any) -> Services:
    """The services of an app made by app.server.main.create_app."""
    return app.state.services
