"""Helpers of the browser tests (the fixtures ``browser`` and ``page`` are in
tests/server/conftest.py): a real Builder over a temporary library and workspace,
Chromium's arguments, a tab opened on the builder, waits (on state: :func:`wait_until`,
:func:`settled`), canvas points, viser's camera and renders.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import viser.transforms as vtf
from playwright.sync_api import expect

from app.formats import load_assembly
from app.server.run import Builder

TESTS = Path(__file__).parents[1]
REPO = TESTS.parent
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # WebGL without a GPU: ANGLE on SwiftShader, so viser's three.js view renders.
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]
TIMEOUT = 30_000  # ms (a loaded 2-core machine running two browser tests at once needs it)
# expect() polls the page's state until it holds: give it as long as the page actions get
# (its 5 s default is too short on a loaded machine, which made tests flaky).
expect.set_options(timeout=TIMEOUT)


def running_builder(tmp_path_factory, sources, *, parts=None):
    """A real Builder on free ports over a temporary library (robots/ holding copies of
    ``sources``; it opens the first) and a temporary workspace (``b.workspace``), so no
    test writes into the shipped robots/ and parts/; ``parts`` defaults to a fresh empty
    folder (the shipped parts/ may be passed: the page only reads the library)."""
    root = tmp_path_factory.mktemp("builder")
    robots = root / "robots"
    robots.mkdir()
    if parts is None:
        parts = root / "parts"
        parts.mkdir()
    for source in sources:
        shutil.copy(source, robots / source.name)
    first = robots / sources[0].name
    workspace = root / "workspace"
    b = Builder(load_assembly(first), file=f"library/{first.stem}", port=0, robots=robots,
                parts=parts, workspace=workspace).start()
    b.robots, b.parts, b.workspace = robots, parts, workspace
    try:
        yield b
    finally:
        b.stop()


def open_tab(tab, builder) -> None:
    tab.goto(builder.url, wait_until="domcontentloaded")  # then wait for state, not the iframe
    tab.wait_for_function(
        "r => window.builder && window.builder.drawn.revision >= r", arg=builder_revision(builder)
    )


def open_library_robot(builder, name: str) -> None:
    """Open robots/NAME from the builder's library as the page's Open does (a new revision,
    not an undo step), from the server's side."""
    builder.session.commit(lambda _: load_assembly(builder.robots / f"{name}.json"),
                           file=f"library/{name}", history=False, origin="open")


@contextlib.contextmanager
def fresh_tab(builder, browser, robot: str = "puma", *,
              size: tuple[int, int] = (1280, 800), **options) -> Iterator:
    """A tab of a new browser context (Playwright's ``options`` beside the viewport) on
    robots/ROBOT opened anew from its file, once the page has drawn it; on leaving, the
    context is closed and no error the page threw may have gone unseen."""
    open_library_robot(builder, robot)
    context = browser.new_context(viewport={"width": size[0], "height": size[1]}, **options)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    open_tab(page, builder)
    yield page
    context.close()
    assert not errors, errors


def builder_revision(builder) -> int:
    return builder.session.current().revision


def the_tab_client(server):
    """The one viser client of the tab under test, once a closed tab's client has gone
    (a module's earlier test leaves its disconnection in flight: its camera goes nowhere)."""
    wait_until(lambda: len(server.get_clients()) == 1, "the tab's one viser client")
    (client,) = server.get_clients().values()
    return client


def wait_until(condition, what: str, timeout: float = TIMEOUT / 1000) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def settled(picture, what: str, *, same=None, ready=None, timeout: float = 30.0):
    """The first result of ``picture()`` (a render, a mask, a screenshot) that is the same
    as the one before it (``same(a, b)``, default equal arrays or bytes) and ``ready(x)``
    (default always): a view that has drawn what it was sent and stopped changing.
    Ask it after the server has sent the change (``builder.viewer.wait_idle()``): a
    render request travels behind the messages sent before it."""
    same = same or (lambda a, b: np.array_equal(np.asarray(a), np.asarray(b))
                    if isinstance(a, np.ndarray) else a == b)
    deadline = time.monotonic() + timeout
    last = picture()
    while True:
        now = picture()
        if same(now, last) and (ready is None or ready(now)):
            return now
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what} to settle")
        last = now


def robot_mask(client) -> np.ndarray:
    """The robot's (saturated) pixels in a render of a viser client's view from a fixed
    camera on the Puma (one render: see :func:`settled_mask`)."""
    wxyz, position = look_at([1.6, -2.6, 1.4], [0.3, 0, 0.5])
    image = client.get_render(120, 160, wxyz=wxyz, position=position, fov=math.radians(50),
                              transport_format="png", timeout=30)
    rgb = np.asarray(image)[..., :3].astype(int)
    return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 60


def settled_mask(builder, client) -> np.ndarray:
    """:func:`robot_mask` once viser has sent every change and the client's picture of
    it has stopped changing."""
    assert builder.viewer.wait_idle(30), "viser never caught up with the session"
    return settled(lambda: robot_mask(client), "the 3D view")


def overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two masks (0 to 1)."""
    return (a & b).sum() / max((a | b).sum(), 1)


def answer_unsaved(tab, choice: str = "discard") -> None:
    """When the page asks about unsaved changes (before Open, New, Import), answer
    ``choice`` (save, discard, cancel); the dialog opens within the click, or not at all."""
    if tab.get_by_test_id("unsaved").is_visible():
        tab.get_by_test_id(f"unsaved-{choice}").click()


def click_canvas_point(tab, canvas_id: str, screens_key: str, index: int) -> None:
    """Click drawn point ``index`` of a canvas (canvas pixels scaled to CSS pixels)."""
    xy = tab.evaluate(f"window.builder.screens().{screens_key}")
    box = tab.locator(f"#{canvas_id}").bounding_box()
    size = tab.evaluate(f"[document.getElementById('{canvas_id}').width, "
                        f"document.getElementById('{canvas_id}').height]")
    x = box["x"] + xy[2 * index] * box["width"] / size[0]
    y = box["y"] + xy[2 * index + 1] * box["height"] / size[1]
    tab.mouse.click(x, y)


def canvas_pixels(tab, canvas_id: str) -> str:
    return tab.evaluate(f"document.getElementById('{canvas_id}').toDataURL()")


def look_at(eye, target) -> tuple[np.ndarray, np.ndarray]:
    """viser camera pose (OpenCV axes: x right, y down, z forward) looking from eye at target."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    return vtf.SO3.from_matrix(np.column_stack([r, np.cross(f, r), f])).wxyz, eye


def upload(name: str, data: bytes) -> dict:
    """A file for ``set_input_files`` (name and bytes)."""
    return {"name": name, "mimeType": "application/octet-stream", "buffer": data}
