"""Fit frames a small robot, in a real browser (Playwright + Debian's Chromium): a New
robot (a 0.2 m post) seen from a camera far away, as one framed on the Puma; Fit
brings viser's camera in to the robot's size (through viser's camera API: each
client's field of view and aspect) and the projection pane draws it large."""

from __future__ import annotations

import math

import numpy as np
import pytest
from playwright.sync_api import expect

from app.engine.pose import pose
from app.server.viewer import camera_view
from tests.server.browser import (
    REPO,
    TIMEOUT,
    answer_unsaved,
    fresh_tab,
    running_builder,
    settled,
    the_tab_client,
    wait_until,
)

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"])


@pytest.fixture
def tab(builder, browser):
    with fresh_tab(builder, browser) as page:
        yield page


def drawn_fraction(client) -> float:
    """How much of the height or width of a render from the client's own camera (its
    field of view, its aspect) the robot's coloured pixels span (0 to 1), once two
    renders agree; 0 when none is seen."""
    _, aspect = camera_view(client)
    h = 180
    w = round(h * aspect)

    def mask() -> np.ndarray:
        rgb = np.asarray(client.get_render(h, w, transport_format="png", timeout=30))[..., :3]
        rgb = rgb.astype(int)
        return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 60  # the grid is grey, the robot not

    m = settled(mask, "the 3D view")
    ys, xs = np.nonzero(m)
    if not len(xs):
        return 0.0
    return max((xs.max() - xs.min() + 1) / w, (ys.max() - ys.min() + 1) / h)


def test_fit_frames_a_new_small_robot(tab, builder):
    server = builder.viewer.server
    client = the_tab_client(server)
    wait_until(lambda: camera_view(client) is not None, "the tab's camera")
    before = builder.session.current().revision
    tab.click("#new")
    answer_unsaved(tab)
    wait_until(lambda: builder.session.current().revision > before, "the new robot")
    tab.wait_for_function("r => window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)
    points = pose(builder.session.assembly).points
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    assert 0.15 < np.ptp(points, axis=0).max() < 0.3  # a small robot: a 0.2 m post

    # the user looks from afar (as at the Puma): the robot is a few pixels
    assert builder.viewer.wait_idle(30)
    with client.atomic():
        client.camera.position = (3.0, -4.0, 2.5)
        client.camera.look_at = (0.3, 0.0, 0.5)
    wait_until(lambda: np.abs(client.camera.look_at - (0.3, 0.0, 0.5)).max() < 1e-6,
               "the camera moved away")
    far = drawn_fraction(client)
    assert far < 0.1

    tab.click("#fit")
    wait_until(lambda: np.abs(client.camera.look_at - centre).max() < 1e-6,
               "the camera to look at the robot's centre")
    # the camera stands as close as its field of view allows: the robot's bounding sphere
    # (15 % bigger) just fits the narrower of its vertical and horizontal fields of view
    fov, aspect = camera_view(client)
    narrower = min(fov / 2, math.atan(math.tan(fov / 2) * aspect))
    distance = float(np.linalg.norm(client.camera.position - centre))
    assert math.asin(min(1.0, 1.15 * radius / distance)) == pytest.approx(narrower, rel=1e-3)
    assert distance < 0.5  # it came in from 5 m
    near = drawn_fraction(client)
    assert near > 0.4 and near > 4 * far  # the robot fills a good part of the 3D view

    # the projection pane: every point inside the canvas, the robot over half of it
    extent = tab.evaluate("""() => { const d = window.builder.drawn;
        const c = document.getElementById('projection');
        let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
        for (let i = 0; i < d.xy.length / 2; i++) {
          const x = c.width / 2 + (d.xy[2 * i] - d.fit.cx) * d.fit.scale;
          const y = c.height / 2 - (d.xy[2 * i + 1] - d.fit.cy) * d.fit.scale;
          lo = [Math.min(lo[0], x), Math.min(lo[1], y)];
          hi = [Math.max(hi[0], x), Math.max(hi[1], y)];
        }
        return {lo, hi, w: c.width, h: c.height}; }""")
    assert extent["lo"][0] >= 0 and extent["lo"][1] >= 0
    assert extent["hi"][0] <= extent["w"] and extent["hi"][1] <= extent["h"]
    assert max((extent["hi"][0] - extent["lo"][0]) / extent["w"],
               (extent["hi"][1] - extent["lo"][1]) / extent["h"]) > 0.5
