"""IK that avoids self-collision, in the builder page (Playwright + Debian's Chromium): a
Shift + drag in the projection pane that would fold the Puma's forearm into its
pedestal keeps the pose and says so, on by default; with the switch off the arm goes
there and the status line names the pair; the Solutions list marks the colliding
solutions; the workspace cloud leaves out the self-colliding samples when asked
(docs/collision.md)."""

from __future__ import annotations

import numpy as np
import pytest
from playwright.sync_api import expect

from app.collision import check
from app.engine.pose import pose as pose_of
from tests.server.browser import REPO, TIMEOUT, fresh_tab, running_builder, wait_until

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)
#: A free pose of the Puma, and the folded one whose tool point the drag aims at.
NEAR = {"upper_arm": 0.6, "forearm": 1.2}
FOLDED = {"upper_arm": 0.79, "forearm": 1.5}


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"],
                               parts=REPO / "parts")


@pytest.fixture
def tab(builder, browser):
    with fresh_tab(builder, browser, size=(1500, 1000)) as page:
        page.wait_for_function("window.builderIK && window.builderIK.reading !== null")
        yield page


def tool_point(assembly) -> np.ndarray:
    T = pose_of(assembly).transforms[assembly.index["gripper"]]
    return T[:3, :3] @ assembly.shapes[assembly.limb("gripper").shape].points[19] + T[:3, 3]


def shift_drag_to(tab, builder, goal: np.ndarray) -> None:
    """Shift + drag in the front view (screen right +x, up +z) from the tool to ``goal``."""
    tab.evaluate("window.builder.setView({kind: 'front', distance: 5, azimuth: 0,"
                 " elevation: 0})")
    tab.wait_for_function("window.builder.drawn.view.kind === 'front'")
    tab.wait_for_function("r => window.builderIK.shown >= r",
                          arg=builder.session.current().revision)
    x, y, per_metre = tab.evaluate("""() => {
        const b = window.builder, p = window.builderIK.reading.position;
        const c = document.getElementById('projection'), r = c.getBoundingClientRect();
        const f = b.drawn.fit;
        return [r.x + (c.width / 2 + (p[0] - f.cx) * f.scale) * r.width / c.width,
                r.y + (c.height / 2 - (p[2] - f.cy) * f.scale) * r.height / c.height,
                f.scale * r.width / c.width]; }""")
    start = tool_point(builder.session.assembly)
    dx, dz = (goal[0] - start[0]) * per_metre, -(goal[2] - start[2]) * per_metre
    answered = tab.evaluate("window.builderIK.answered")
    tab.keyboard.down("Shift")
    tab.mouse.move(x, y)
    tab.mouse.down()
    for k in range(1, 11):
        tab.mouse.move(x + dx * k / 10, y + dz * k / 10)
    tab.mouse.up()
    tab.keyboard.up("Shift")
    tab.wait_for_function("n => window.builderIK.answered > n && !window.builderIK.busy",
                          arg=answered)


def test_a_drag_into_the_pedestal_keeps_the_pose_and_says_so(tab, builder):
    assert tab.get_by_test_id("ik-avoid").is_checked()  # the Puma has collision geometry
    tab.get_by_test_id("ik-position-only").check()
    builder.session.set_values(NEAR, origin="test")
    goal = tool_point(builder.session.assembly.with_values(FOLDED))
    shift_drag_to(tab, builder, goal)
    expect(tab.get_by_test_id("ik-message")).to_contain_text(
        "Kept the last pose: that answer puts forearm into pedestal")
    a = builder.session.assembly
    assert not check(a).colliding.any()  # the arm never went through
    assert np.linalg.norm(tool_point(a) - goal) > 0.01

    tab.get_by_test_id("ik-avoid").uncheck()  # the switch off: the answer is applied
    builder.session.set_values(NEAR, origin="test")
    shift_drag_to(tab, builder, goal)
    wait_until(lambda: check(builder.session.assembly).colliding.any(),
               "the arm to fold into the pedestal")
    expect(tab.locator("#status")).to_contain_text("hits pedestal")
    expect(tab.get_by_test_id("ik-message")).not_to_contain_text("Kept")


def test_the_solutions_list_marks_the_colliding_ones(tab, builder):
    builder.session.set_values({"upper_arm": 0.7, "forearm": 1.4, "wrist_pitch": 0.3},
                               origin="test")
    tab.wait_for_function("r => window.builderIK.shown >= r",
                          arg=builder.session.current().revision)
    tab.get_by_test_id("ik-solutions-refresh").click()
    first = tab.get_by_test_id("ik-solution-0")
    expect(first).to_contain_text("collides")
    expect(first).to_have_class("colliding current")
    assert "forearm hits pedestal" in first.get_attribute("title")
    expect(tab.get_by_test_id("ik-message")).to_contain_text("collide")
    builder.session.set_values({"upper_arm": -0.8, "forearm": 0.9, "wrist_pitch": 0.7},
                               origin="test")
    tab.wait_for_function("r => window.builderIK.shown >= r",
                          arg=builder.session.current().revision)
    tab.get_by_test_id("ik-solutions-refresh").click()
    expect(tab.get_by_test_id("ik-solution-0")).not_to_contain_text("collides")
    assert tab.locator("#ik-solutions button.colliding").count() == 0


def test_the_cloud_leaves_out_the_self_colliding_samples_when_asked(tab, builder):
    tab.get_by_test_id("ik-samples").fill("300")
    tab.get_by_test_id("ik-cloud-free").check()
    tab.get_by_test_id("ik-workspace").click()
    message = tab.get_by_test_id("ik-message")
    expect(message).to_contain_text("without self-collision")
    text = message.text_content()
    kept = int(text.split()[0])
    left = int(text.split("(")[1].split()[0])
    assert left > 0 and kept + left == 300
    assert tab.evaluate("window.builderIK.cloud.colors.length") == kept
