"""Inverse kinematics in the builder, in a real browser (Playwright + Debian's Chromium).

The Puma is opened; the mouse pulls the gizmo's arrow in viser's 3D view and the arm
follows; its target is moved through the handle's drag call and the page's sliders
follow; a wrist-aligned pose (q5 = 0)
shows the singularity warning; another solution picked from the list changes the
pose and leaves the tool where it was; Shift + drag in the projection pane moves the
tool; the workspace button draws the cloud. ``--update-snapshots`` rewrites docs/ik.png.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from playwright.sync_api import expect

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from tests.server.browser import (
    REPO,
    TIMEOUT,
    open_tab,
    running_builder,
    settled,
    the_tab_client,
    wait_until,
)
from tests.server.calls import Q_GENERAL, Q_WRIST_ALIGNED, tool_pose

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [ROBOTS_DIR / "puma.json"])


@pytest.fixture
def page(builder, browser):
    builder.session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                           file="library/puma", history=False)
    set_q(builder, Q_GENERAL)
    context = browser.new_context(viewport={"width": 1500, "height": 1000})
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    errors: list[str] = []
    tab.on("pageerror", lambda e: errors.append(str(e)))
    open_tab(tab, builder)
    tab.wait_for_function("window.builderIK && window.builderIK.reading !== null")
    yield tab
    context.close()
    assert not errors, errors


def set_q(builder, q) -> None:
    names = builder.session.assembly.joint_names
    builder.session.set_values(dict(zip(names, q, strict=True)), origin="test")


def slider_degrees(tab, joint: str) -> float:
    return float(tab.get_by_test_id(f"slider-{joint}").input_value())


def test_dragging_the_handle_moves_the_sliders(page, builder):
    handle = builder.app.state.ik_handle
    start = tool_pose(builder.session.assembly)
    handle.drag(start, "start")
    for k in range(1, 11):  # 10 cm along -y, the orientation kept
        T = start.copy()
        T[1, 3] -= 0.01 * k
        handle.drag(T, "end" if k == 10 else "update")
    assert handle.worker.wait_idle(10)
    assert handle.last[0].success
    got = tool_pose(builder.session.assembly)
    assert np.linalg.norm(got[:3, 3] - T[:3, 3]) < 1e-6
    q = builder.session.assembly.joint_values()
    for name, value in zip(builder.session.assembly.joint_names, q, strict=True):
        page.wait_for_function(
            "([n, v]) => Math.abs(+document.querySelector(`[data-testid=slider-${n}]`).value - v)"
            " < 0.06", arg=[name, math.degrees(value)])
    assert abs(slider_degrees(page, "waist") - math.degrees(Q_GENERAL[0])) > 1.0  # it moved
    expect(page.get_by_test_id("ik-target")).to_contain_text(f"y {T[1, 3]:.3f}")


def shown_revision(page, builder, q) -> None:
    """Pose the robot at q and wait until the page's IK panel shows that very revision
    (state, not time: the panel reads /api/kinematics/status once per revision)."""
    set_q(builder, q)
    revision = builder.session.current().revision
    page.wait_for_function("r => window.builderIK.shown >= r"
                           " && window.builderIK.reading.revision >= r", arg=revision)


def test_the_warning_shows_when_the_wrist_lines_up(page, builder):
    warning = page.get_by_test_id("ik-warning")
    shown_revision(page, builder, Q_GENERAL)
    expect(warning).to_be_hidden()
    shown_revision(page, builder, Q_WRIST_ALIGNED)
    expect(warning).to_be_visible()
    # written for people: which axes line up, not a condition number
    expect(warning).to_contain_text("singularity: the axes of wrist_roll and gripper line up")
    expect(warning).not_to_contain_text("condition")
    shown_revision(page, builder, Q_GENERAL)
    expect(warning).to_be_hidden()


def test_picking_another_solution_flips_the_elbow_and_keeps_the_tool(page, builder):
    here = tool_pose(builder.session.assembly)
    page.get_by_test_id("ik-solutions-refresh").click()
    expect(page.get_by_test_id("ik-solutions").locator("button.current")).to_have_count(1)
    current = page.get_by_test_id("ik-solutions").locator("button.current").inner_text()
    assert "elbow up" in current
    down = page.get_by_test_id("ik-solutions").locator("button", has_text="elbow down").first
    elbow_before = slider_degrees(page, "forearm")
    down.click()
    expect(down).to_have_class("current")
    wait_until(lambda: abs(slider_degrees(page, "forearm") - elbow_before) > 10, "the elbow")
    got = tool_pose(builder.session.assembly)
    assert np.linalg.norm(got[:3, 3] - here[:3, 3]) < 1e-6
    assert np.abs(got[:3, :3] - here[:3, :3]).max() < 1e-6
    page.get_by_test_id("undo").click()
    wait_until(lambda: abs(slider_degrees(page, "forearm") - elbow_before) < 0.06, "undo")


def test_shift_drag_in_the_projection_pane_moves_the_tool(page, builder):
    page.evaluate("window.builder.setView({kind: 'front', distance: 5, azimuth: 0,"
                  " elevation: 0})")  # screen right is world +x, up is +z
    page.wait_for_function("window.builder.drawn.view.kind === 'front'")
    before = tool_pose(builder.session.assembly)[:3, 3]
    xy = page.evaluate("""() => { const b = window.builder, p = window.builderIK.reading.position;
        const c = document.getElementById('projection'), r = c.getBoundingClientRect();
        const f = b.drawn.fit;
        return [r.x + (c.width / 2 + (p[0] - f.cx) * f.scale) * r.width / c.width,
                r.y + (c.height / 2 - (p[2] - f.cy) * f.scale) * r.height / c.height,
                f.scale * r.width / c.width]; }""")
    x, y, pixels_per_metre = xy
    page.keyboard.down("Shift")
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x - k * 0.01 * pixels_per_metre, y)  # 5 cm to the left in all
    page.mouse.up()
    page.keyboard.up("Shift")
    page.wait_for_function("window.builderIK.answered >= 1 && !window.builderIK.busy")
    wait_until(lambda: tool_pose(builder.session.assembly)[0, 3] < before[0] - 0.045,
               "the tool to move about 5 cm left")
    after = tool_pose(builder.session.assembly)[:3, 3]
    assert after[0] > before[0] - 0.055
    assert abs(after[1] - before[1]) < 1e-6 and abs(after[2] - before[2]) < 1e-6


def test_workspace_cloud_is_drawn(page, builder, request):
    page.get_by_test_id("ik-samples").fill("3000")
    page.get_by_test_id("ik-workspace").click()
    expect(page.get_by_test_id("ik-message")).to_contain_text("3000 reachable tool points")
    assert page.evaluate("window.builderIK.cloud.points.length") == 9000
    assert builder.app.state.ik_handle.cloud is not None  # also in viser's 3D view
    if request.config.getoption("--update-snapshots"):  # the picture in the docs
        page.get_by_test_id("ik-solutions-refresh").click()
        expect(page.get_by_test_id("ik-solutions").locator("button.current")).to_have_count(1)
        shot = settled(lambda: page.screenshot(timeout=TIMEOUT), "the page")  # every view drawn
        (REPO / "docs" / "ik.png").write_bytes(shot)


def test_dragging_the_gizmo_with_the_mouse_moves_the_arm(page, builder):
    """The real thing: the mouse grabs the gizmo's x arrow in viser's 3D view and pulls
    it one arrow length outwards; the arm follows and the page's sliders move."""
    server = builder.viewer.server
    camera = the_tab_client(server).camera
    T = tool_pose(builder.session.assembly)
    eye = T[:3, 3] + np.array([0.3, -1.2, 0.4])  # close, and clear of viser's panel
    forward = (T[:3, 3] - eye) / np.linalg.norm(T[:3, 3] - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    target = T[:3, 3] + 0.25 * right
    echoed: list[tuple[np.ndarray, np.ndarray]] = []  # the cameras the client reports
    camera.on_update(lambda c: echoed.append((np.array(c.position), np.array(c.look_at))))
    camera.position = eye
    camera.look_at = target
    wait_until(lambda: any(np.allclose(p, eye, atol=1e-4) and np.allclose(t, target, atol=1e-4)
                           for p, t in list(echoed)), "the client to turn its camera")
    box = page.get_by_test_id("viewer").bounding_box()
    settled(lambda: page.screenshot(clip=box, timeout=TIMEOUT), "the 3D view")  # rendered

    def on_screen(p: np.ndarray) -> tuple[float, float]:  # viser's pinhole camera
        f = np.asarray(camera.look_at) - np.asarray(camera.position)
        f /= np.linalg.norm(f)
        r = np.cross(f, camera.up_direction)
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        d = p - np.asarray(camera.position)
        t = math.tan(camera.fov / 2)
        x, y = (d @ r) / ((d @ f) * t * camera.aspect), (d @ u) / ((d @ f) * t)
        return box["x"] + (x + 1) / 2 * box["width"], box["y"] + (1 - y) / 2 * box["height"]

    centre = np.array(on_screen(T[:3, 3]))
    arrow = np.array(on_screen(T[:3, 3] + 0.12 * T[:3, 0]))  # on the x arrow of the gizmo
    sliders = slider_degrees(page, "waist"), slider_degrees(page, "forearm")
    page.mouse.move(*arrow)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(*(arrow + (arrow - centre) * 0.1 * k))
        page.wait_for_timeout(40)
    page.mouse.up()
    handle = builder.app.state.ik_handle
    wait_until(lambda: not handle.dragging and handle.worker.wait_idle(0.1), "the release")
    moved = tool_pose(builder.session.assembly)[:3, 3] - T[:3, 3]
    assert 0.04 < np.linalg.norm(moved) < 0.3, moved
    assert moved @ T[:3, 0] > 0.9 * np.linalg.norm(moved)  # along the arrow pulled
    assert handle.last[0].success
    wait_until(lambda: (slider_degrees(page, "waist"), slider_degrees(page, "forearm")) != sliders,
               "the page's sliders to follow")
