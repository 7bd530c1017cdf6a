"""The 3D view: viser in the same process, driven by the edit session.

The robot is a viser scene tree the way it is a limb tree: limb ``arm`` hung
on ``base`` is the frame ``/robot/base/arm``, posed relative to its parent
by its local transform ``J · A`` (app.engine.pose), with its shape's lines and
points as children in shape coordinates. Moving a joint therefore pushes
one frame pose per changed limb; a change of structure rebuilds the tree.
Past TREE_LIMIT limbs the frames stay (for extensions) but the picture is one
line set and one point cloud in world coordinates (``/wire``), re-sent on each
move: a thousand small scene objects are too many for a browser to draw.
Solids (app/server/solids.py: each part's mesh, or a tube on every line and
a sphere on every point) are batched meshes in world coordinates, posed with
one array product per move whatever the size; the GUI's "Draw" dropdown (and
:meth:`Viewer.set_draw`) switches between lines, solids and both.
viser's GUI has a slider per movable joint (degrees for revolute, metres
for prismatic, limits respected) and undo/redo buttons; they go through the
session like every other edit. Poses cross to viser as ``wxyz`` + position.

Extension points: :attr:`Viewer.server` is the ViserServer;
:meth:`Viewer.node_name` gives the scene path of a limb, so a transform
control or a marker can be parented to it; :attr:`Viewer.gui_folder`
holds the joint sliders.
"""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Callable

import numpy as np
import viser
import viser.transforms as vtf

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import compiled, limb_transforms, world_points
from app.engine.transforms import invert
from app.server.scene import global_lines, joint_ranges, limb_colors, posed_points
from app.server.solids import DRAW_MODES, SolidLayer
from app.server.state import COALESCE_SECONDS, Change, EditSession
from app.views.bodies import has_mesh

ROOT = "/robot"
WIRE = "/wire"
#: A frame moves (and its pose is pushed to viser) when its local transform changes by more.
MOVED = 1e-12
#: Edits after which the camera is framed on the (new) robot again.
REFRAME = ("open", "import", "new")
#: Robots with more limbs are drawn as one world-space line set (see the module notes).
TREE_LIMIT = 100
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")


def local_transforms(assembly: Assembly, T: np.ndarray) -> np.ndarray:
    """(L, 4, 4) each limb's transform relative to its parent (a root's: to the world),
    ``inv(T_parent) · T_limb``, from the world transforms ``T`` (L, 4, 4)."""
    parent = assembly.parent_index
    local = T.copy()
    child = parent >= 0
    local[child] = invert(T[parent[child]]) @ T[child]
    return local


def node_names(assembly: Assembly) -> list[str]:
    """Scene path of every limb, file order: ``/robot/<root>/.../<limb>`` (names made safe)."""
    names: list[str] = [""] * len(assembly.limbs)
    used: set[str] = set()
    for i in assembly.order:
        limb = assembly.limbs[i]
        base = ROOT if limb.parent is None else names[assembly.index[limb.parent]]
        segment = _UNSAFE.sub("_", limb.name) or "limb"
        path = f"{base}/{segment}"
        if path in used:
            path = f"{base}/{segment}_{i}"
        used.add(path)
        names[i] = path
    return names


def _rgb(color: str) -> tuple[int, int, int]:
    return tuple(int(color[k : k + 2], 16) for k in (1, 3, 5))  # type: ignore[return-value]


class Viewer:
    """viser bound to ``session``: call :meth:`close` to stop it."""

    def __init__(self, session: EditSession, *, host: str = "127.0.0.1", port: int = 0) -> None:
        self.session = session
        # viser prints its own (internal) address; the user opens the app's, so keep it quiet.
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(
                host=host, port=port, label="Robot Builder", verbose=False
            )
        self.server.gui.configure_theme(show_share_button=False, control_width="medium")
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.world_axes.visible = True  # x red, y green, z blue
        scene.add_grid("/grid", 4.0, 4.0, cell_size=0.1, section_size=0.5)
        self._frame_camera(session.assembly)
        self._frames: list = []
        self._names: list[str] = []
        self._local = np.zeros((0, 4, 4))
        self._values = np.zeros(0)
        self._wire: list = []
        self._flat = False
        self._sliders: dict[str, tuple[object, bool]] = {}
        self.gui_folder = None
        self._line_handles: list = []
        self._solids: SolidLayer | None = None
        self._assembly: Assembly | None = None
        self._transforms = np.zeros((0, 4, 4))
        self._draw: str | None = None  # None until chosen: "both" for robots with meshes
        self._add_history_buttons()
        self._draw_menu = self.server.gui.add_dropdown("Draw", DRAW_MODES, initial_value="lines")
        self._draw_menu.on_update(self._draw_callback)
        self._unsubscribe = session.subscribe(self._on_change)
        with session.lock:
            self._rebuild(session.current())

    @property
    def port(self) -> int:
        """The port viser actually bound (it moves on silently when one is taken)."""
        return self.server.get_port()

    def node_name(self, limb: str) -> str:
        """The scene path of limb ``limb`` (for children added by other modules)."""
        return self._names[self.session.assembly.index[limb]]

    @property
    def draw(self) -> str:
        """What the view draws now: ``"lines"``, ``"solids"`` or ``"both"``."""
        return self._draw_menu.value

    def set_draw(self, mode: str) -> None:
        """Draw the skeleton's lines, the solids, or both (ModelError for another mode)."""
        if mode not in DRAW_MODES:
            raise ModelError(f"draw must be one of {', '.join(DRAW_MODES)}, not {mode!r}")
        with self.session.lock:
            self._draw = mode
            if self._draw_menu.value != mode:
                self._draw_menu.value = mode
            self._apply_draw()
        self.server.flush()

    def _apply_draw(self) -> None:
        mode = self._draw_menu.value
        with self.server.atomic():
            for handle in self._line_handles:
                handle.visible = mode != "solids"
            if mode != "lines" and self._solids is None and self._assembly is not None:
                # built when first shown: a robot only ever drawn as lines pays nothing
                self._solids = SolidLayer(self.server.scene, self._assembly, self._transforms)
            if self._solids is not None:
                self._solids.show(mode != "lines", self._transforms)

    def _draw_callback(self, event: viser.GuiEvent) -> None:
        if event.client is not None and event.target.value != self._draw:
            self.set_draw(event.target.value)

    def close(self) -> None:
        self._unsubscribe()
        self.server.stop()

    def _frame_camera(self, assembly: Assembly) -> None:
        """Put the camera in front of the robot, to its right and above, seeing all of it
        (for clients to come, and for those connected)."""
        points = world_points(assembly, limb_transforms(assembly))
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre, size = (lo + hi) / 2, max(float(np.max(hi - lo)), 0.2)
        eye = centre + size * np.array([0.9, -1.5, 0.8])
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.position = tuple(eye)
        for client in self.server.get_clients().values():
            client.camera.position = eye  # moves look_at along; set it after
            client.camera.look_at = centre

    # -- session -> viser -----------------------------------------------------
    def _on_change(self, change: Change) -> None:
        if change.structural:
            self._rebuild(change)
        else:
            self._move(change)
        if change.origin in REFRAME:
            self._frame_camera(change.assembly)

    def _rebuild(self, change: Change) -> None:
        a = change.assembly
        local = local_transforms(a, change.transforms)
        colors = limb_colors(a)
        names = node_names(a)
        scene = self.server.scene
        self._flat = len(a.limbs) > TREE_LIMIT
        with self.server.atomic():
            if self._frames:
                self._root.remove()
            for handle in self._wire:
                handle.remove()
            if self._solids is not None:
                self._solids.remove()
                self._solids = None
            self._wire = self._add_wire(change) if self._flat else []
            line_handles = list(self._wire)
            self._root = scene.add_frame(ROOT, show_axes=False)
            frames = []
            for i in a.order:
                limb = a.limbs[i]
                frame = scene.add_frame(
                    names[i], show_axes=False, **self._pose(local[i])
                )
                shape = a.shapes[limb.shape]
                rgb = _rgb(colors[i])
                if not self._flat and len(shape.lines):
                    line_handles.append(scene.add_line_segments(
                        f"{names[i]}/lines",
                        shape.points[shape.lines].astype(np.float32),
                        rgb,
                        thickness=3.0,
                        thickness_units="screen",
                    ))
                if not self._flat and len(shape.points):
                    line_handles.append(scene.add_point_cloud(
                        f"{names[i]}/points",
                        shape.points.astype(np.float32),
                        rgb,
                        point_size=0.02,
                        point_shape="circle",
                        precision="float32",
                    ))
                frames.append((i, frame))
            self._frames = [f for _, f in sorted(frames, key=lambda x: x[0])]
            self._names = names
            self._local = local
            self._values = a.joint_values()
            self._transforms = change.transforms
            self._line_handles = line_handles
            mode = self._draw or ("both" if any(has_mesh(s) for s in a.shapes.values())
                                  else "lines")
            self._assembly = a
            if self._draw_menu.value != mode:
                self._draw_menu.value = mode
            self._apply_draw()
            self._rebuild_sliders(a)
        self.server.flush()

    def _move(self, change: Change) -> None:
        a = change.assembly
        local = local_transforms(a, change.transforms)
        moved = np.flatnonzero(np.any(np.abs(local - self._local) > MOVED, axis=(1, 2)))
        values = a.joint_values()
        with self.server.atomic():
            if len(moved):
                wxyz = vtf.SO3.from_matrix(local[moved, :3, :3]).wxyz
                for k, i in enumerate(moved):
                    self._frames[i].wxyz = wxyz[k]
                    self._frames[i].position = local[i, :3, 3]
            if self._flat:
                lines, points = self._wire
                world = posed_points(change)
                lines.points = world[self._lines].astype(np.float32)
                points.points = world.astype(np.float32)
            self._transforms = change.transforms
            if self._solids is not None:
                self._solids.pose(change.transforms)
            for j in np.flatnonzero(values != self._values):
                if a.joint_names[j] not in self._sliders:
                    continue
                handle, degrees = self._sliders[a.joint_names[j]]
                shown = float(np.degrees(values[j])) if degrees else float(values[j])
                if abs(handle.value - shown) > 1e-9:
                    handle.value = shown
        self.server.flush()
        self._local, self._values = local, values

    def _add_wire(self, change: Change) -> list:
        """The whole robot as one line set and one point cloud, world coordinates."""
        a = change.assembly
        self._lines = global_lines(a)
        owner = compiled(a).point_owner
        rgb = np.array([_rgb(c) for c in limb_colors(a)], dtype=np.uint8)
        world = posed_points(change).astype(np.float32)
        line_rgb = np.repeat(rgb[owner[self._lines[:, 0]]][:, None], 2, axis=1)
        return [
            self.server.scene.add_line_segments(
                f"{WIRE}/lines", world[self._lines], line_rgb, thickness=2.0,
                thickness_units="screen",
            ),
            self.server.scene.add_point_cloud(
                f"{WIRE}/points", world, rgb[owner], point_size=0.015, point_shape="circle",
                precision="float32",
            ),
        ]

    @staticmethod
    def _pose(T: np.ndarray) -> dict:
        return {"wxyz": vtf.SO3.from_matrix(T[:3, :3]).wxyz, "position": T[:3, 3]}

    # -- viser GUI -> session -------------------------------------------------
    def _rebuild_sliders(self, a: Assembly) -> None:
        if self.gui_folder is not None:
            self.gui_folder.remove()
        self._sliders = {}
        self.gui_folder = self.server.gui.add_folder("Joints")
        with self.gui_folder:
            for joint in joint_ranges(a):
                degrees = joint["kind"] == "revolute"
                scale = (lambda x: float(np.degrees(x))) if degrees else float
                alias = joint["joint_name"]
                label = joint["name"] + (f" [{alias}]" if alias and alias != joint["name"] else "")
                handle = self.server.gui.add_slider(
                    label + (" (°)" if degrees else " (m)"),
                    min=scale(joint["min"]),
                    max=scale(joint["max"]),
                    step=0.1 if degrees else 0.001,
                    initial_value=scale(joint["value"]),
                )
                handle.on_update(self._slider_callback(joint["name"], degrees))
                self._sliders[joint["name"]] = (handle, degrees)

    def _slider_callback(self, name: str, degrees: bool) -> Callable[[viser.GuiEvent], None]:
        def moved(event: viser.GuiEvent) -> None:
            if event.client is None:  # set by the server itself
                return
            value = float(event.target.value)
            try:
                self.session.set_values(
                    {name: np.radians(value) if degrees else value},
                    origin="viser",
                    gesture=f"viser:{name}",
                    gesture_window=COALESCE_SECONDS,
                )
            except ModelError as e:
                event.client.add_notification("Refused", str(e), auto_close_seconds=4.0)

        return moved

    def _add_history_buttons(self) -> None:
        undo = self.server.gui.add_button("Undo")
        redo = self.server.gui.add_button("Redo")
        for button, step in ((undo, self.session.undo), (redo, self.session.redo)):
            button.on_click(self._history_callback(step))

    @staticmethod
    def _history_callback(step: Callable[..., Change]) -> Callable[[viser.GuiEvent], None]:
        def clicked(event: viser.GuiEvent) -> None:
            try:
                step(origin="viser")
            except ModelError as e:
                if event.client is not None:
                    event.client.add_notification("Nothing done", str(e), auto_close_seconds=3.0)

        return clicked
