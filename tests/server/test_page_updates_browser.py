"""The page updates what changed, not the whole page (Playwright + Debian's Chromium):
an undo, new limits or another selection leave the other limbs' tree items and the other
joints' slider rows as they were (a marker put on them survives); a meshed robot's
outline is sent once and placed by the page from the limbs' poses on every move; a robot
the IK panel has no tool for empties the panel (not the last robot's tool, reading or
crosshair) and, without a movable joint, is not asked about at all; the motor panel says
what it analysed and what an empty form lacks, and shows no pulley radius for a gear.
Times are measured in bench/page_actions.py, not here."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from playwright.sync_api import expect

from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import limb_transforms
from app.server.scene import outline_layout
from tests.formats.robots import meshed
from tests.server.browser import REPO, TIMEOUT, fresh_tab, running_builder

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"])


@pytest.fixture
def tab(builder, browser):
    with fresh_tab(builder, browser) as page:
        yield page


MARK = """() => {
  for (const e of document.querySelectorAll('#limb-tree li, #joints .joint')) e.dataset.kept = '1';
}"""
KEPT = """names => names.map((n) => [
  document.querySelector(`[data-testid="limb-${n}"]`)?.parentElement.dataset.kept === '1',
  document.querySelector(`[data-testid="slider-${n}"]`)?.closest('.joint').dataset.kept === '1'])"""


def drawn(tab, builder) -> None:
    tab.wait_for_function("r => window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)


def test_undo_new_limits_and_selecting_rebuild_no_other_limb_or_slider(tab, builder):
    others = ["waist", "upper_arm", "wrist_roll", "wrist_pitch"]
    tab.fill("#add-name", "extra")
    tab.click("#add-submit")
    expect(tab.get_by_test_id("limb-extra")).to_be_visible()
    drawn(tab, builder)
    tab.evaluate(MARK)
    tab.click("#undo")
    expect(tab.get_by_test_id("limb-extra")).to_have_count(0)
    drawn(tab, builder)
    assert tab.evaluate(KEPT, others) == [[True, True]] * len(others)

    tab.get_by_test_id("limb-forearm").click()  # selecting: only the class changes
    expect(tab.get_by_test_id("limb-forearm")).to_have_class("selected")
    assert tab.evaluate(KEPT, others + ["forearm"]) == [[True, True]] * 5

    revision = builder.session.current().revision
    tab.fill("#limb-min", "-100")
    tab.fill("#limb-max", "100")
    tab.click("#limb-apply")
    tab.wait_for_function("r => window.builder.drawn.revision > r", arg=revision)
    assert builder.session.assembly.limb("forearm").limits == pytest.approx(
        (np.radians(-100), np.radians(100)))
    # the forearm's slider has a new range (a row of its own); the others are kept
    assert tab.evaluate(KEPT, others) == [[True, True]] * len(others)
    assert tab.evaluate(KEPT, ["forearm"]) == [[True, False]]
    assert tab.get_by_test_id("slider-forearm").get_attribute("max") == "100"


def test_a_meshed_robots_outline_comes_once_and_follows_each_move(tab, builder, tmp_path):
    messages: list[dict] = []
    tab.on("websocket", lambda ws: ws.on("framereceived", lambda f: messages.append(
        json.loads(f)) if isinstance(f, str) and f.startswith('{"type":"state"') else None))
    tab.reload()  # its socket anew, heard from the start
    a = meshed(tmp_path)
    builder.session.commit(lambda _: a, origin="open")
    drawn(tab, builder)
    joint = builder.session.assembly.joint_names[0]
    for value in (0.4, -0.3):
        builder.session.set_values({joint: value})
        drawn(tab, builder)
        local, owner = outline_layout(builder.session.assembly)
        T = limb_transforms(builder.session.assembly)[owner]
        world = np.einsum("eij,ekj->eki", T[:, :3, :3], local) + T[:, None, :3, 3]
        shown = np.array(tab.evaluate("Array.from(window.builder.state().outlines)"))
        np.testing.assert_allclose(shown, world.reshape(-1), atol=1e-5)
    moves = [m for m in messages if m["origin"] != "open" and "geometry" not in m]
    assert moves and all("outlines" not in m and "transforms" in m for m in moves)
    poses = np.frombuffer(base64.b64decode(moves[-1]["transforms"]), dtype="<f4")
    assert len(poses) == 12 * len(builder.session.assembly.limbs)  # the limbs' poses only


def test_a_robot_without_a_tool_empties_the_ik_panel_and_is_not_asked(tab, builder):
    tab.wait_for_function("window.builderIK && window.builderIK.reading !== null")
    expect(tab.get_by_test_id("ik-tool-limb")).to_contain_text("gripper")  # the Puma's
    asked: list[str] = []
    tab.on("request", lambda r: asked.append(r.url) if "/api/kinematics/status" in r.url else None)
    bar = Shape.create("bar", np.array([[0, 0, 0], [0, 0, 0.2]]), [[0, 1]])
    builder.session.commit(lambda _: Assembly.create("lone", {"bar": bar}, [Limb("base", "bar")]),
                           origin="open")
    expect(tab.get_by_test_id("ik-message")).to_contain_text("no movable joint")
    assert tab.evaluate("window.builderIK.reading") is None  # no crosshair drawn for it
    expect(tab.get_by_test_id("ik-tool-limb")).not_to_contain_text("gripper")  # its own limbs
    expect(tab.get_by_test_id("ik-target")).to_have_text("")
    for name in ("lone 1", "lone 2", "lone 3"):  # changes that keep its structure
        builder.session.commit(lambda a, n=name: a.renamed(n))
        drawn(tab, builder)
    tab.wait_for_function("r => window.builderIK.shown >= r",
                          arg=builder.session.current().revision)
    assert asked == [], asked  # it has no movable joint: the page knows, the server is not asked


def test_the_motor_panel_says_what_it_analysed_and_what_to_fill_in(tab, builder):
    tab.select_option("[data-testid=motor-source]", "waist")  # the Puma's waist: a gear
    expect(tab.locator("[data-testid=motor-table] tbody tr.current")).to_have_count(1)
    header = tab.locator("[data-testid=motor-table] thead th")
    expect(header).to_have_count(7)  # no pulley radius column for a gear
    expect(header.filter(has_text="mm")).to_have_count(0)
    tab.click("[data-testid=motor-analyse]")
    expect(tab.get_by_test_id("motion-status")).to_have_text("waist's drive analysed")
    tab.select_option("[data-testid=motor-source]", "")  # a datasheet of no joint: empty
    tab.click("[data-testid=motor-analyse]")
    expect(tab.get_by_test_id("motion-status")).to_have_text(
        "fill in the motor's voltage (V), stall torque (N·m), no-load speed (rpm) and "
        "resistance (Ω) from its datasheet, then Analyse")


def test_plots_tick_at_round_steps(tab):
    ticks = "([lo, hi, n]) => import('./motion.js').then((m) => m.niceTicks(lo, hi, n))"
    assert tab.evaluate(ticks, [0, 0.755, 4]) == [0, 0.2, 0.4, 0.6]
    assert tab.evaluate(ticks, [-93.2, 171.9, 5]) == [-50, 0, 50, 100, 150]
    assert tab.evaluate(ticks, [0, 6000, 5]) == [0, 1000, 2000, 3000, 4000, 5000, 6000]
