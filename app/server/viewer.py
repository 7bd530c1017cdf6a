"""The 3D view: viser in the same process, driven by the edit session.

The robot is a viser scene tree the way it is a limb tree: limb ``arm`` hung
on ``base`` is the frame ``/robot/base/arm``, posed relative to its parent
by its local transform ``J · A`` (app.engine.pose), with its shape's lines and
points as children in shape coordinates. Moving a joint therefore pushes
one frame pose per changed limb; a change of structure rebuilds the tree.
Past TREE_LIMIT limbs there are no per-limb frames: the picture is one line
set and one point cloud in world coordinates (``/wire``), re-sent on each
move (a thousand small scene objects are too many for a browser to draw, and
building them cost seconds). Past MAX_SLIDERS joints viser's panel has no
sliders (a note says to use the page's), for the same reason.
Solids (app/server/solids.py: each part's mesh, or a tube on every line and
a sphere on every point) are batched meshes in world coordinates, posed with
one array product per move whatever the size; the GUI's "Draw" dropdown (and
:meth:`Viewer.set_draw`) switches between lines, solids and both.
Limbs that collide (:meth:`Viewer.show_colliding`, fed by the session's
app.server.collisions.CollisionWatch) have their lines, points and solids drawn
in COLLIDING_RGB; only the limbs whose state changed are recoloured.
:meth:`Viewer.preview` shows the robot at other joint values than the session's
(the physics preview's frames, app.server.sim_runner) without touching the
session or the sliders; :meth:`Viewer.end_preview` shows the session's pose again
(and so does the next edit, which poses every frame the preview moved).
viser's GUI has a slider per movable joint (degrees for revolute, metres
for prismatic, limits respected) and undo/redo buttons; they go through the
session like every other edit. Poses cross to viser as ``wxyz`` + position.

Extension points: :attr:`Viewer.server` is the ViserServer;
:meth:`Viewer.node_name` gives the scene path of a limb, so a transform
control or a marker can be parented to it (up to TREE_LIMIT limbs); :attr:`Viewer.gui_folder`
holds the joint sliders.
"""

from __future__ import annotations

import contextlib
import io
import logging
import re
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np
import viser
import viser.transforms as vtf
from viser import _messages

from app.engine.bodies import has_mesh
from app.engine.colors import hex_to_rgb, limb_colors, rgb_array
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import compiled, limb_transforms, world_points
from app.engine.transforms import invert
from app.server.collisions import Report
from app.server.latest import Deferred
from app.server.scene import global_lines, joint_ranges, posed_points
from app.server.solids import DRAW_MODES, DrawMode, SolidLayer
from app.server.state import COALESCE_SECONDS, Change, EditSession
from app.server.viser_gate import admit_only_proxy, new_secret

_log = logging.getLogger(__name__)
ROOT = "/robot"
WIRE = "/wire"
#: A frame moves (and its pose is pushed to viser) when its local transform changes by more.
MOVED = 1e-12
#: Edits after which the camera is framed on the (new) robot again.
REFRAME = ("open", "import", "new")
#: Robots with more limbs are drawn as one world-space line set (see the module notes).
TREE_LIMIT = 100
#: Robots with more joints get no sliders in viser's panel (the page has them all).
MAX_SLIDERS = 64
#: Fit leaves this much room around the robot's bounding sphere (1.15: 15 % more).
FIT_MARGIN = 1.15
#: Fit frames a robot as if its bounding sphere were at least this big (metres): a
#: robot of one point still gets a camera outside viser's near plane (0.01 m).
MIN_FIT_RADIUS = 0.01
#: The colour of a colliding limb's lines and points (the page's COLLIDING_COLOR).
COLLIDING_RGB = (0xD0, 0x02, 0x1B)
#: A joint's limb by its motor's margin (app.motion.suggest.margin_colours; the page's).
MARGIN_RGB = {"green": (0x2E, 0xA0, 0x43), "amber": (0xE0, 0x9A, 0x10),
              "red": (0xC0, 0x39, 0x2B)}
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")


def local_transforms(assembly: Assembly, T: np.ndarray) -> np.ndarray:
    """(L, 4, 4) each limb's transform relative to its parent (a root's: to the world),
    ``inv(T_parent) · T_limb``, from the world transforms ``T`` (L, 4, 4)."""
    parent = assembly.parent_index
    local = T.copy()
    child = parent >= 0
    local[child] = invert(T[parent[child]]) @ T[child]
    return local


def node_names(assembly: Assembly, root: str = ROOT) -> list[str]:
    """Scene path of every limb, file order: ``<root>/<root limb>/.../<limb>`` (names
    made safe)."""
    names: list[str] = [""] * len(assembly.limbs)
    used: set[str] = set()
    for i in assembly.order:
        limb = assembly.limbs[i]
        base = root if limb.parent is None else names[assembly.index[limb.parent]]
        segment = _UNSAFE.sub("_", limb.name) or "limb"
        path = f"{base}/{segment}"
        if path in used:
            path = f"{base}/{segment}_{i}"
        used.add(path)
        names[i] = path
    return names


def set_poses(handles: Sequence[viser.SceneNodeHandle], wxyz: np.ndarray,
              positions: np.ndarray) -> None:
    """Pose scene nodes: for each handle what assigning its ``wxyz`` (N, 4) and its
    ``position`` (N, 3) does (the pose the handle keeps, one orientation and one
    position message), without the checks of each assignment (casting, an
    ``np.allclose`` against the old value: about 140 µs a node, against 25 µs here).
    For nodes the caller knows moved (the viewer compares local transforms first).
    viser has no public call for many poses at once; this writes what its setters
    write (viser 1.1's ``SceneNodeHandle.wxyz``/``position``), and
    tests/server/test_viewer.py checks it against them."""
    for handle, q, p in zip(handles, np.asarray(wxyz, dtype=np.float64).tolist(),
                            np.asarray(positions, dtype=np.float64).tolist(), strict=True):
        impl = handle._impl
        if impl.removed:
            raise RuntimeError(f"cannot pose the removed scene node {impl.name!r}")
        impl.wxyz[:] = q
        impl.position[:] = p
        impl.api._queue_scene_message(_messages.SetOrientationMessage(impl.name, tuple(q)))
        impl.api._queue_scene_message(_messages.SetPositionMessage(impl.name, tuple(p)))


#: Robots at least this big (metres, the largest side of the box around their points)
#: get the full-size world axes (0.5 m) and points (2 cm); smaller ones, in proportion.
MARKER_EXTENT = 0.5


def _slider_label(joint: dict) -> str:
    """A joint's slider label in viser: its limb, its URDF joint name, its unit."""
    alias = joint["joint_name"]
    label = joint["name"] + (f" [{alias}]" if alias and alias != joint["name"] else "")
    return label + (" (°)" if joint["kind"] == "revolute" else " (m)")


def marker_scale(points: np.ndarray) -> float:
    """How much the world axes and the points are drawn smaller for a small robot: its
    extent over MARKER_EXTENT (points (P, 3) world metres), at most 1, at least 0.02."""
    if not len(points):
        return 1.0
    extent = float((points.max(axis=0) - points.min(axis=0)).max())
    return float(np.clip(extent / MARKER_EXTENT, 0.02, 1.0))


def fit_distance(radius: float, fov: float, aspect: float) -> float:
    """How far (metres) a camera of vertical field of view ``fov`` (radians) and
    ``aspect`` (width over height) stands from a sphere of ``radius`` (metres, at
    least MIN_FIT_RADIUS) for the sphere, FIT_MARGIN bigger, to just fit the
    narrower of its vertical and horizontal fields of view."""
    half = min(fov / 2, float(np.arctan(np.tan(fov / 2) * aspect)))
    return FIT_MARGIN * max(radius, MIN_FIT_RADIUS) / float(np.sin(half))


def camera_view(client: viser.ClientHandle) -> tuple[float, float] | None:
    """(vertical field of view in radians, aspect) of a viser client's camera, or
    None before the client has reported its camera (viser asserts until then)."""
    try:
        fov, aspect = client.camera.fov, client.camera.aspect
    except (AssertionError, ZeroDivisionError):
        return None
    return (fov, aspect) if fov > 0 and aspect > 0 else None


class Viewer:
    """viser bound to ``session``: call :meth:`close` to stop it."""

    def __init__(self, session: EditSession, *, host: str = "127.0.0.1", port: int = 0,
                 deferred: bool = False, own_site: bool = False) -> None:
        """``deferred``: follow the session from a thread of its own, newest change first
        (app.server.latest.Deferred), so drawing never holds up a commit; the server
        runs it so, tests that read viser's scene right after an edit do not.
        ``own_site``: the page frames this view from the other loopback name
        (app.server.guard.other_loopback), a process of its own in the browser; the
        server asks it unless an access token guards it (whose cookie only the page's
        own host carries)."""
        self.session = session
        self.own_site = own_site
        self._followers: list[Callable[[Change], None]] = []
        self._draw_watchers: list[Callable[[str], None]] = []  # see watch_draw
        self._deferred = Deferred(self._follow, name="viewer") if deferred else None
        self._first: Callable[[int], object] | None = None  # see after()
        # viser prints its own (internal) address; the user opens the app's, so keep it quiet.
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(
                host=host, port=port, label="Robot Builder", verbose=False
            )
        #: The secret the proxy shows viser (app.server.viser_gate); nobody else gets in.
        self.secret = new_secret()
        admit_only_proxy(self.server, self.secret)
        self.server.gui.configure_theme(show_share_button=False, control_width="medium")
        # The page has the sliders, undo and the timeline: viser's own panel starts folded
        # away (its header stays, to open it), so the robot gets the whole view.
        self.server.gui.main_panel.minimize()
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.world_axes.visible = True  # x red, y green, z blue
        scene.add_grid("/grid", 4.0, 4.0, cell_size=0.1, section_size=0.5)
        self.fit_camera(session.assembly)
        self._marker = 1.0  # marker_scale of the robot drawn
        self._frames: list = []
        self._names: list[str] = []
        self._local = np.zeros((0, 4, 4))
        self._values = np.zeros(0)
        self._wire: list = []
        self._flat = False
        self._sliders: dict[str, tuple[viser.GuiSliderHandle[float], bool]] = {}
        self.gui_folder: viser.GuiFolderHandle | None = None
        self._root: viser.FrameHandle | None = None
        self._line_handles: list = []
        self._limb_handles: dict[str, tuple[tuple[int, int, int], list]] = {}
        self._colliding: frozenset[str] = frozenset()  # the limbs the last report named
        self._red: set[str] = set()  # the limbs drawn red now
        self._margins: dict[str, tuple[int, int, int]] = {}  # margin colours drawn now
        self._paint = threading.Lock()
        self._solids: SolidLayer | None = None
        self._assembly: Assembly | None = None
        self._transforms = np.zeros((0, 4, 4))
        self._draw: DrawMode | None = None  # None until chosen: "both" for robots with meshes
        self._builds = 0
        self._posing = threading.RLock()  # a change and a preview frame, one at a time
        self._shown = -1  # the revision of the last change shown
        self._add_history_buttons()
        self._draw_menu = self.server.gui.add_dropdown("Draw", DRAW_MODES, initial_value="lines")
        self._draw_menu.on_update(self._draw_callback)
        self._unsubscribe = session.subscribe(self._deferred or self._follow)
        with session.lock:
            self._rebuild(session.current())

    @property
    def port(self) -> int:
        """The port viser actually bound (it moves on silently when one is taken)."""
        return self.server.get_port()

    def node_name(self, limb: str) -> str:
        """The scene path of limb ``limb`` (for children added by other modules); a robot
        past TREE_LIMIT limbs has none (ModelError)."""
        if self._flat:
            raise ModelError(f"a robot of over {TREE_LIMIT} limbs is drawn as one wire; "
                             "its limbs have no scene nodes")
        return self._names[self.session.assembly.index[limb]]

    @property
    def draw(self) -> DrawMode:
        """What the view draws now: ``"lines"``, ``"solids"`` or ``"both"``."""
        return self._draw_menu.value

    def set_draw(self, mode: str) -> None:
        """Draw the skeleton's lines, the solids, or both (ModelError for another mode)."""
        if mode not in DRAW_MODES:
            raise ModelError(f"draw must be one of {', '.join(DRAW_MODES)}, not {mode!r}")
        # (the session's lock, then the drawing's: a rebuild on the viewer's own thread
        # must not swap the handles this shows or hides; a PUT /api/view raced one: 500)
        with self.session.lock, self._posing:
            self._draw = mode
            if self._draw_menu.value != mode:
                self._draw_menu.value = mode  # type: ignore[misc]  # viser declares the setter apart
            self._apply_draw()
        self.server.flush()

    def _apply_draw(self) -> None:
        mode = self._draw_menu.value
        with self.server.atomic():
            for handle in self._line_handles:
                handle.visible = mode != "solids"
            if mode != "lines" and self._solids is None and self._assembly is not None:
                # built when first shown: a robot only ever drawn as lines pays nothing
                layer = SolidLayer(self.server.scene, self._assembly, self._transforms)
                with self._paint:
                    self._solids = layer
                    self._paint_solids()
            if self._solids is not None:
                self._solids.show(mode != "lines", self._transforms)

    def _draw_callback(self, event: viser.GuiEvent) -> None:
        # every change of the dropdown's value: a viser client's choice, or the server's
        # own (set_draw, or a rebuild choosing "both" for a meshed robot)
        if event.client is not None and event.target.value != self._draw:
            self.set_draw(event.target.value)
        mode = self._draw_menu.value
        for listener in list(self._draw_watchers):
            try:
                listener(mode)
            except Exception:  # one broken listener must not keep the others from hearing
                _log.exception("a listener of the draw mode failed")

    def watch_draw(self, listener: Callable[[str], None]) -> Callable[[], None]:
        """Call ``listener(mode)`` after every change of what the view draws ("lines",
        "solids", "both"), whoever made it: the page (:meth:`set_draw`), viser's own
        "Draw" dropdown, or a meshed robot opened; returns the unsubscribe. It may be
        called under the session's lock: it must not block."""
        self._draw_watchers.append(listener)

        def unwatch() -> None:
            if listener in self._draw_watchers:
                self._draw_watchers.remove(listener)

        return unwatch

    def follow(self, listener: Callable[[Change], None]) -> Callable[[], None]:
        """Call ``listener(change)`` after the viewer's own update of every change, on the
        viewer's thread when it is deferred and in the same atomic group of messages (for
        the views other modules add to viser, such as the IK gizmo: one wake-up, one batch
        of messages and one flush a change for all of them); returns the unsubscribe."""
        self._followers.append(listener)

        def unfollow() -> None:
            if listener in self._followers:
                self._followers.remove(listener)

        return unfollow

    def wait_idle(self, timeout: float | None = 10.0) -> bool:
        """Block until viser shows every change so far (at once when not deferred)."""
        return self._deferred is None or self._deferred.wait_idle(timeout)

    def close(self) -> None:
        self._unsubscribe()
        if self._deferred is not None:
            self._deferred.close()
        self.server.stop()

    def fit_camera(self, assembly: Assembly | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Aim the camera at the robot (default: the session's) from the page's default
        view direction (azimuth 30°, elevation 20°: in front, to the left, above), far
        enough for its bounding sphere to fit the camera's field of view (each client's
        own vertical field of view and aspect, read from viser; for clients to come,
        the initial camera's field of view, square), however small the robot
        (:func:`fit_distance`). Returns (look_at, position) of the initial camera."""
        assembly = assembly if assembly is not None else self.session.assembly
        points = world_points(assembly, limb_transforms(assembly))
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo)) / 2
        az, el = np.radians(30.0), np.radians(20.0)
        # the page's eye, Rz(az)^T Rx(el)^T (0, -1, 0) (docs/conventions.md, "Projections")
        direction = np.array([-np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
        initial = self.server.initial_camera
        eye = centre + fit_distance(radius, initial.fov, 1.0) * direction
        initial.look_at = tuple(centre)
        initial.position = tuple(eye)
        for client in self.server.get_clients().values():
            view = camera_view(client)
            if view is None:  # it has not sent its camera yet: it starts at the initial one
                continue
            with client.atomic():
                client.camera.position = centre + fit_distance(radius, *view) * direction
                client.camera.look_at = centre  # setting the position moved look_at along
        return centre, eye

    def after(self, first: Callable[[int], object] | None) -> None:
        """Have the deferred follower call ``first(revision)`` before it draws a change of
        structure (the live hub's wait for the pages' message of it: a rebuild holds
        Python's lock for tens of milliseconds, the page's message goes out first);
        None: draw at once. A viewer that follows within the commit never waits."""
        self._first = first

    # -- session -> viser -----------------------------------------------------
    def _follow(self, change: Change) -> None:
        if change.structural and self._first is not None and self._deferred is not None:
            self._first(change.revision)
        with self.server.atomic():
            for listener in (self._on_change, *self._followers):
                try:
                    listener(change)
                except Exception:  # one broken view must not starve the others
                    _log.exception("a view of revision %d failed", change.revision)
        self.server.flush()

    def _on_change(self, change: Change) -> None:
        with self._posing:
            self._shown = max(self._shown, change.revision)
            if change.structural:
                self._rebuild(change)
            else:
                self._move(change)
        if change.origin in REFRAME:
            self.fit_camera(change.assembly)

    # -- previews (frames that are not the session's) --------------------------
    def preview(self, q: np.ndarray, structure: object) -> bool:
        """Show the robot at the joint values ``q`` ((J,) in ``joint_names`` order, rad or
        m) for the robot of ``structure`` (``Assembly.structure``), leaving the session,
        its sliders and viser's alone; False (nothing drawn) when the robot drawn is of
        another structure (an edit rebuilt it)."""
        with self._posing:
            a = self._assembly
            if a is None or a.structure is not structure:
                return False
            self._pose_frames(a, limb_transforms(a, q))
        self.server.flush()
        return True

    def end_preview(self) -> None:
        """Show the session's own pose again (after :meth:`preview`)."""
        change = self.session.current()  # (the session's lock first, as a commit takes it)
        with self._posing:
            a = self._assembly
            if change.revision < self._shown or a is None or \
                    a.structure is not change.assembly.structure:
                return  # a newer change is drawn, or a rebuild is on its way
            self._pose_frames(change.layout, change.transforms)
        self.server.flush()

    def _rebuild(self, change: Change) -> None:
        a = change.assembly
        self._marker = marker_scale(world_points(a, change.transforms))
        axes = self.server.scene.world_axes
        axes.axes_length, axes.axes_radius = 0.5 * self._marker, 0.0125 * self._marker
        axes.origin_radius = 0.025 * self._marker  # viser sizes it once, at creation
        local = local_transforms(a, change.transforms)
        colors = limb_colors(a)
        # A fresh root on every rebuild: viser's client keeps the pose last pushed to a
        # node name and gives it to a node re-added under that name, so a robot re-opened
        # after a motion would keep the motion's last pose in the tabs already open.
        root = ROOT if self._builds == 0 else f"{ROOT}_{self._builds}"
        self._builds += 1
        self._flat = len(a.limbs) > TREE_LIMIT
        # (a path per limb grows with its depth: a long chain's would cost its length squared)
        names = [] if self._flat else node_names(a, root)
        scene = self.server.scene
        with self.server.atomic():
            with self._paint:  # no recolouring of the handles about to go
                self._limb_handles, self._red, self._margins = {}, set(), {}
                solids, self._solids = self._solids, None
            if self._root is not None:
                self._root.remove()
            for handle in self._wire:
                handle.remove()
            if solids is not None:
                solids.remove()
            self._wire = self._add_wire(change) if self._flat else []
            line_handles = list(self._wire)
            self._root = scene.add_frame(root, show_axes=False)
            frames = []
            limb_handles: dict[str, tuple[tuple[int, int, int], list]] = {}
            for i in () if self._flat else a.order:
                limb = a.limbs[i]
                frame = scene.add_frame(
                    names[i], show_axes=False, **self._pose(local[i])
                )
                shape = a.shapes[limb.shape]
                rgb = hex_to_rgb(colors[i])
                if not self._flat and len(shape.lines):
                    line_handles.append(scene.add_line_segments(
                        f"{names[i]}/lines",
                        shape.points[shape.lines].astype(np.float32),
                        rgb,
                        thickness=3.0,
                        thickness_units="screen",
                    ))
                    limb_handles.setdefault(limb.name, (rgb, []))[1].append(line_handles[-1])
                if not self._flat and len(shape.points):
                    line_handles.append(scene.add_point_cloud(
                        f"{names[i]}/points",
                        shape.points.astype(np.float32),
                        rgb,
                        point_size=0.02 * self._marker,
                        point_shape="circle",
                        precision="float32",
                    ))
                    limb_handles.setdefault(limb.name, (rgb, []))[1].append(line_handles[-1])
                frames.append((i, frame))
            self._frames = [f for _, f in sorted(frames, key=lambda x: x[0])]
            self._names = names
            self._local = local
            self._values = a.joint_values()
            self._transforms = change.transforms
            self._line_handles = line_handles
            with self._paint:  # new handles, in the limbs' own colours
                self._limb_handles, self._red = limb_handles, set()
            mode = self._draw or ("both" if any(has_mesh(s) for s in a.shapes.values())
                                  else "lines")
            self._assembly = a
            if self._draw_menu.value != mode:
                self._draw_menu.value = mode  # type: ignore[misc]  # viser declares the setter apart
            self._apply_draw()
            self._rebuild_sliders(a)
        self.show_colliding(self._colliding)
        self.server.flush()

    def show_colliding(self, limbs: Iterable[str]) -> None:
        """Draw ``limbs`` (names; unknown ones ignored) in COLLIDING_RGB and every other
        limb in its own colour, lines, points and solids, recolouring only the limbs whose
        state changed (a robot past TREE_LIMIT limbs, drawn as one wire, has only its
        solids recoloured)."""
        with self.server.atomic(), self._paint:  # the order _rebuild takes them in
            self._colliding = frozenset(limbs)
            solid = self._paint_solids()
            want = {name for name in self._colliding if name in self._limb_handles}
            for name in want ^ self._red:
                rgb, handles = self._limb_handles[name]
                rgb = self._margins.get(name, rgb)
                colour = np.array(COLLIDING_RGB if name in want else rgb, dtype=np.uint8)
                for handle in handles:
                    handle.colors = np.broadcast_to(colour, handle.colors.shape).copy()
            changed, self._red = want != self._red or solid, want
        if changed:
            self.server.flush()

    def show_margins(self, colours: Mapping[str, str]) -> None:
        """Draw each named limb in its margin's colour (``colours``: limb -> one of
        MARGIN_RGB's names, docs/dynamics.md), every other limb in its own; a colliding
        limb stays COLLIDING_RGB until the collision ends. Only changed limbs are
        recoloured; a rebuild of the robot clears the margins."""
        with self.server.atomic(), self._paint:
            want = {n: MARGIN_RGB[c] for n, c in colours.items() if n in self._limb_handles}
            changed = False
            for name in set(want) | set(self._margins):
                if want.get(name) == self._margins.get(name) or name in self._red:
                    continue
                rgb, handles = self._limb_handles[name]
                colour = np.array(want.get(name, rgb), dtype=np.uint8)
                for handle in handles:
                    handle.colors = np.broadcast_to(colour, handle.colors.shape).copy()
                changed = True
            self._margins = want
        if changed:
            self.server.flush()

    def _paint_solids(self) -> bool:
        """Paint the solids (if built) with the colliding limbs, ``_paint`` held; whether
        any batch was re-sent."""
        return self._solids is not None and self._solids.paint(self._colliding, COLLIDING_RGB)

    def solid_colors(self, limb: str) -> np.ndarray:
        """(n, 3) uint8: viser's colour of each solid instance of ``limb`` (none before
        the solids are first shown)."""
        with self._paint:
            if self._solids is None or self._assembly is None:
                return np.zeros((0, 3), dtype=np.uint8)
            return self._solids.colors(self._assembly.index[limb])

    def drawn_colors(self, limb: str) -> list[np.ndarray]:
        """The colour arrays viser holds for ``limb``'s lines and points (uint8 r g b per
        vertex; none for a limb without lines and points, or past TREE_LIMIT limbs)."""
        with self._paint:
            entry = self._limb_handles.get(limb)
            return [] if entry is None else [h.colors for h in entry[1]]

    def on_collisions(self, report: Report) -> None:
        """A watcher for app.server.collisions.CollisionWatch: show the report's limbs."""
        self.show_colliding(report.limbs)

    def _pose_frames(self, a: Assembly, transforms: np.ndarray) -> None:
        """Pose the frames that moved, the wire or the solids at world ``transforms``."""
        local = local_transforms(a, transforms)
        moved = np.flatnonzero(np.any(np.abs(local - self._local) > MOVED, axis=(1, 2)))
        with self.server.atomic():
            if len(moved) and not self._flat:
                set_poses([self._frames[i] for i in moved],
                          vtf.SO3.from_matrix(local[moved, :3, :3]).wxyz, local[moved, :3, 3])
            if self._flat:
                lines, points = self._wire
                world = world_points(a, transforms)
                lines.points = world[self._lines].astype(np.float32)
                points.points = world.astype(np.float32)
            self._transforms = transforms
            if self._solids is not None:
                self._solids.pose(transforms)
        self._local = local

    def _move(self, change: Change) -> None:
        a = change.assembly
        values = a.joint_values()
        with self.server.atomic():
            self._pose_frames(change.layout, change.transforms)  # its cached posing data
            for j in np.flatnonzero(values != self._values):
                if a.joint_names[j] not in self._sliders:
                    continue
                handle, degrees = self._sliders[a.joint_names[j]]
                shown = float(np.degrees(values[j])) if degrees else float(values[j])
                if abs(handle.value - shown) > 1e-9:
                    # viser declares the value setter apart from its getter; mypy reads it
                    # as read-only
                    handle.value = shown  # type: ignore[misc]
        self._values = values

    def _add_wire(self, change: Change) -> list:
        """The whole robot as one line set and one point cloud, world coordinates."""
        a = change.assembly
        self._lines = global_lines(a)
        owner = compiled(a).point_owner
        rgb = rgb_array(limb_colors(a))
        world = posed_points(change).astype(np.float32)
        line_rgb = np.repeat(rgb[owner[self._lines[:, 0]]][:, None], 2, axis=1)
        return [
            self.server.scene.add_line_segments(
                f"{WIRE}/lines", world[self._lines], line_rgb, thickness=2.0,
                thickness_units="screen",
            ),
            self.server.scene.add_point_cloud(
                f"{WIRE}/points", world, rgb[owner], point_size=0.015 * self._marker,
                point_shape="circle",
                precision="float32",
            ),
        ]

    @staticmethod
    def _pose(T: np.ndarray) -> dict:
        return {"wxyz": vtf.SO3.from_matrix(T[:3, :3]).wxyz, "position": T[:3, 3]}

    # -- viser GUI -> session -------------------------------------------------
    def _rebuild_sliders(self, a: Assembly) -> None:
        """The Joints folder for ``a``: its sliders kept, their ranges and values set in
        place, when ``a`` has the same joints (viser's client lays out a rebuilt panel
        again, which made an edit's rebuild slow in a page without a GPU); else anew."""
        ranges = joint_ranges(a)
        if (self.gui_folder is not None and len(ranges) <= MAX_SLIDERS
                and [(j["name"], _slider_label(j)) for j in ranges]
                == [(name, h.label) for name, (h, _) in self._sliders.items()]):
            for joint in ranges:
                handle, degrees = self._sliders[joint["name"]]
                scale = (lambda x: float(np.degrees(x))) if degrees else float
                lo, hi, value = scale(joint["min"]), scale(joint["max"]), scale(joint["value"])
                if (handle.min, handle.max) != (lo, hi):
                    handle.min, handle.max = lo, hi
                if abs(handle.value - value) > 1e-9:
                    # viser declares the value setter apart from its getter; mypy reads it
                    # as read-only
                    handle.value = value  # type: ignore[misc]
            return
        if self.gui_folder is not None:
            self.gui_folder.remove()
        self._sliders = {}
        self.gui_folder = self.server.gui.add_folder("Joints")
        with self.gui_folder:
            if len(a.joint_names) > MAX_SLIDERS:
                self.server.gui.add_markdown(
                    f"{len(a.joint_names)} joints: move them with the builder page's sliders."
                )
                return
            for joint in ranges:
                degrees = joint["kind"] == "revolute"
                scale = (lambda x: float(np.degrees(x))) if degrees else float
                handle = self.server.gui.add_slider(
                    _slider_label(joint),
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
