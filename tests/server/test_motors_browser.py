"""The motors in a real browser (Playwright + Debian's Chromium): the gravity torques follow a
slider, a preset fills the motor form, and a planned move's operating points are drawn
over the torque–speed line with the suggestion and the margins' colours.

``--update-snapshots`` also rewrites docs/motors.png (the operating points of the Puma's
shoulder along home → work) from this run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from playwright.sync_api import expect

from app.dynamics.torques import gravity_torques
from app.engine.motor_library import motor_library
from app.server.routers.motion import player_of
from tests.server.browser import REPO, fresh_tab, running_builder, wait_until

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"],
                               parts=REPO / "parts")


@pytest.fixture
def tab(builder, browser):
    """A fresh tab on the Puma, opened anew from its file."""
    with fresh_tab(builder, browser, size=(1500, 1000)) as page:
        yield page


def shown_gravity(tab, joint: str) -> float:
    text = tab.locator(f"[data-testid=gravity-table] tr[data-joint={joint}] td").nth(1).inner_text()
    return float(text.split()[0])


def test_the_gravity_torque_follows_a_slider(tab, builder):
    a = builder.session.assembly
    tab.wait_for_function("window.motors.gravity !== null")
    expect(tab.locator("[data-testid=gravity-table] tr")).to_have_count(len(a.joint_names))
    k = a.joint_names.index("upper_arm")
    before = shown_gravity(tab, "upper_arm")
    assert before == pytest.approx(gravity_torques(a)[0][k], rel=1e-3)
    lo, hi = a.limb("upper_arm").limits
    target = lo + 0.2 * (hi - lo)  # away from the pose it starts at (0.5)
    revision = builder.session.current().revision
    tab.get_by_test_id("slider-upper_arm").fill(f"{math.degrees(target):.1f}")  # degrees
    wait_until(lambda: builder.session.current().revision > revision, "the slider's move")
    moved = builder.session.assembly
    assert moved.joint_values()[k] == pytest.approx(target, abs=0.01)
    want = gravity_torques(moved)[0][k]
    assert abs(want - before) > 1  # the shoulder holds the arm differently there
    tab.wait_for_function("r => window.motors.gravityRevision >= r",
                          arg=builder.session.current().revision)
    expect(tab.locator("[data-testid=gravity-table] tr[data-joint=upper_arm] td").nth(1)
           ).to_contain_text(f"{want:.4g}"[:5])
    assert shown_gravity(tab, "upper_arm") == pytest.approx(want, rel=1e-3)


def test_a_preset_fills_the_form(tab):
    preset = motor_library()[-1]  # the heaviest: the maxon RE 40
    tab.wait_for_function("window.motors.library.length > 0")
    tab.select_option("[data-testid=motor-preset]", preset.id)
    figures = {"voltage": preset.motor.voltage, "stall_torque": preset.motor.stall_torque,
               "no_load_rpm": preset.motor.no_load_rpm, "resistance": preset.motor.resistance,
               "rotor_inertia": preset.motor.rotor_inertia}
    for field, value in figures.items():
        assert float(tab.get_by_test_id(f"motor-{field}").input_value()) == pytest.approx(value)
    expect(tab.get_by_test_id("motor-preset-source")).to_contain_text(preset.source)
    assert tab.evaluate("window.motion.formEdited")  # Analyse takes the form, not the drive
    tab.click("[data-testid=motor-analyse]")
    expect(tab.get_by_test_id("motor-figures")).to_contain_text("N")
    stall = tab.evaluate("window.motion.analysis.drive.motor.stall_torque")
    assert stall == pytest.approx(preset.motor.stall_torque)


def test_a_planned_move_draws_its_operating_points(tab, builder, request):
    tab.wait_for_function("r => window.motion.refreshed >= r",
                          arg=builder.session.current().revision)
    tab.select_option("[data-testid=motion-from]", "home")
    tab.select_option("[data-testid=motion-to]", "work")
    tab.click("[data-testid=motion-plan]")
    wait_until(lambda: player_of(builder.app).plan is not None, "the plan")
    tab.wait_for_function("window.motors.panel !== null && window.motors.drawn.points > 0")
    tab.select_option("[data-testid=motor-source]", "upper_arm")
    tab.wait_for_function("window.motors.drawn.joint === 'upper_arm'")
    plan = player_of(builder.app).plan
    drawn = tab.evaluate("window.motors.drawn")
    assert drawn["points"] == min(len(plan.times), len(range(0, len(plan.times),
                                                             math.ceil(len(plan.times) / 600))) + 1)
    assert drawn["over"] == 0  # the Puma's drives carry this move
    points = tab.locator("[data-testid=motor-points-plot] circle")
    assert points.count() == drawn["points"]
    assert tab.locator("[data-testid=motor-points-plot] polyline.limit").count() == 1
    for plot in ("motor-torque-time", "motor-speed-time"):
        assert tab.locator(f"[data-testid={plot}] polyline").count() == 2  # series and limit
    # every point below the torque–speed line, drawn as the server reckoned them
    xy = np.array(tab.evaluate("""() => [...document.querySelectorAll(
        '[data-testid=motor-points-plot] circle')].map(c => [+c.getAttribute('cx'),
        +c.getAttribute('cy')])"""))
    assert len(np.unique(xy.round(0), axis=0)) > 10  # spread out, not one dot
    rows = tab.locator("[data-testid=motor-suggestion] tbody tr")
    expect(rows).to_have_count(len(plan.joint_names))
    expect(rows.filter(has_text="upper_arm")).to_contain_text(":1")
    marks = tab.evaluate("""() => [...document.querySelectorAll(
        '[data-testid=motor-suggestion] .margin-mark')].map(m => m.title)""")
    assert set(marks) <= {"green", "amber", "red"} and len(marks) == len(plan.joint_names)
    expect(tab.get_by_test_id("motor-motion-status")).to_contain_text("no joint is overloaded")
    if request.config.getoption("--update-snapshots"):
        tab.get_by_test_id("motor-motion").screenshot(path=str(REPO / "docs" / "motors.png"))
