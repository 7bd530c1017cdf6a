"""The motion timeline in viser: play/pause, a time slider, speed, and the tool path.

Hooked to a :class:`~app.server.playback.Player` and the
:class:`~app.server.viewer.Viewer`'s ViserServer through their public
methods. The GUI folder "Motion" has a Play/Pause button, a time slider
(scrubbing it seeks the player, so the page follows too), a speed slider and
a line saying which axis limits the motion at the playhead. The scene gets
the planned tool path as a polyline (``/motion/path``), each piece coloured
by the joint that limits it (the joint's colour in :func:`path_colors`), and a
label at the tool saying which axis limits there (``/motion/limit``). A plan
that collides with itself (app.server.plan_collisions) gets a red mark and a
label at the tool's place at its first colliding sample (``/motion/collision``,
``/motion/collision_label``:
"first collision at 1.23 s: forearm hits pedestal"), and the info line says it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from app.engine.colors import PALETTE, rgb_array
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.kinematics.jacobian import kinematics
from app.motion.plan import Plan
from app.server.plan_collisions import plan_collision
from app.server.playback import Player, sample_at
from app.server.viewer import Viewer

PATH = "/motion/path"
LABEL = "/motion/limit"
COLLISION = "/motion/collision"
COLLISION_LABEL = "/motion/collision_label"
#: Colour of path pieces where nothing limits (at rest).
IDLE = (150, 150, 150)
#: The first collision's mark (the page's COLLIDING_COLOR).
COLLIDING_RGB = (0xD0, 0x02, 0x1B)


def tool_path(assembly: Assembly, plan: Plan) -> np.ndarray:
    """(N, 3) the tool point (the last limb's last point) at every sample of ``plan``:
    the plan's own for straight lines, else posed from its joint values."""
    if plan.tool is not None and np.all(np.isfinite(plan.tool)):
        return plan.tool
    return kinematics(assembly).forward(plan.positions)[:, 0, :3, 3]


def path_colors(plan: Plan) -> np.ndarray:
    """(N - 1, 2, 3) uint8: each path piece in its limiting joint's palette colour."""
    rgb = rgb_array(PALETTE)
    who = plan.limiting[:-1]
    colors = np.where((who >= 0)[:, None], rgb[who % len(rgb)], np.array(IDLE, dtype=np.uint8))
    return np.repeat(colors[:, None], 2, axis=1)


def limit_text(status: dict) -> str:
    if status["limiting"] is None:
        return "at rest"
    return f"{status['limiting']} limits ({status['limit']})"


class Timeline:
    """viser's view of the player; :meth:`close` removes it."""

    def __init__(self, viewer: Viewer, player: Player,
                 ready: Callable[[], None] = lambda: None) -> None:
        """``ready()`` before a plan's collision check: the kernels' warm-up
        (app.server.warmup ``Warmup.wait_collision``)."""
        self._viewer, self._player, self._ready = viewer, player, ready
        self._server: viser.ViserServer = viewer.server
        self._plan_id = -1
        self._path: np.ndarray | None = None
        self._handles: list = []
        self._collision = ""  # the first collision in words, "" for none
        gui = self._server.gui
        self.folder = gui.add_folder("Motion")
        with self.folder:
            self._info = gui.add_markdown("No motion planned (plan one in the page).")
            self._button = gui.add_button("Play", disabled=True)
            self._time = gui.add_slider("time (s)", min=0.0, max=1.0, step=0.01,
                                        initial_value=0.0, disabled=True)
            self._speed = gui.add_slider("speed (×)", min=0.05, max=2.0, step=0.05,
                                         initial_value=1.0)
        self._button.on_click(self._clicked)
        self._time.on_update(self._scrubbed)
        self._speed.on_update(self._sped)
        self._unsubscribe = player.subscribe(self._on_status)
        self._on_status(player.status())

    def close(self) -> None:
        self._unsubscribe()
        self.folder.remove()
        for h in self._handles:
            h.remove()

    # -- viser -> player ------------------------------------------------------
    def _guard(self, event: viser.GuiEvent, action) -> None:
        try:
            action()
        except ModelError as e:
            if event.client is not None:
                event.client.add_notification("Refused", str(e), auto_close_seconds=4.0)

    def _clicked(self, event: viser.GuiEvent) -> None:
        p = self._player
        self._guard(event, p.pause if p.status()["playing"] else p.play)

    def _scrubbed(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # set by the server itself
            return
        value, who = float(event.target.value), f"viser:{event.client.client_id}"
        self._guard(event, lambda: self._player.seek(value, gesture=who))

    def _sped(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        value = float(event.target.value)
        self._guard(event, lambda: self._player.set_speed(value))

    # -- player -> viser ------------------------------------------------------
    def _on_status(self, status: dict) -> None:
        plan = self._player.plan
        if status["plan"] != self._plan_id:
            self._plan_id = status["plan"]
            self._new_plan(plan)
        if plan is None:
            self._button.label = "Play"
            self._button.disabled = self._time.disabled = True
            self._info.content = "No motion planned (plan one in the page)."
            return
        t = status["t"]
        self._button.label = "Pause" if status["playing"] else "Play"
        # viser declares the value setter apart from its getter; mypy reads it as read-only
        if abs(self._time.value - t) > 1e-9:
            self._time.value = round(t, 3)  # type: ignore[misc]
        if abs(self._speed.value - status["speed"]) > 1e-9:
            self._speed.value = status["speed"]  # type: ignore[misc]
        self._info.content = (f"t = {t:.2f} / {plan.duration:.2f} s · {limit_text(status)}"
                              + (f"  \n**⚠ {self._collision}**" if self._collision else ""))
        if self._path is not None and len(self._handles) >= 2:
            label = self._handles[1]
            label.position = self._path[sample_at(plan, t)]
            label.text = limit_text(status)

    def _new_plan(self, plan: Plan | None) -> None:
        for h in self._handles:
            h.remove()
        self._handles, self._path, self._collision = [], None, ""
        if plan is None:
            return
        self._ready()
        try:
            hit = plan_collision(self._viewer.session.assembly, plan)
        except ModelError:  # the plan is not this robot's
            hit = None
        if hit is not None:
            self._collision = f"first collision at {hit.time:.2f} s: {hit.words}"
        self._time.max = max(plan.duration, 0.01)
        self._time.disabled = self._button.disabled = False
        try:
            self._path = tool_path(self._viewer.session.assembly, plan).astype(np.float32)
        except ModelError:
            return
        if len(self._path) < 2:
            return
        scene = self._server.scene
        self._handles = [
            scene.add_line_segments(
                PATH, np.stack([self._path[:-1], self._path[1:]], axis=1), path_colors(plan),
                thickness=4.0, thickness_units="screen",
            ),
            scene.add_label(LABEL, "", position=self._path[0], font_screen_scale=0.8),
        ]
        if hit is not None:
            at = self._path[hit.index]
            self._handles += [
                scene.add_point_cloud(COLLISION, at[None], np.array([COLLIDING_RGB], np.uint8),
                                      point_size=0.04, point_shape="circle"),
                scene.add_label(COLLISION_LABEL, self._collision, position=at,
                                font_screen_scale=0.8),
            ]
