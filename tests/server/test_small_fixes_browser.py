"""Small things a newcomer trips over, second pass, in a real browser (Playwright + Debian's
Chromium): the limb editor's datum and limits take units as the joint boxes do (`30deg`,
`0.5rad`, `100mm`); a straight S-curve move names no joint where nothing moves (it said
"waist speed at 0 s"); no number anywhere in the page reads "-0" when values sit a hair
below zero; cancelling a keyframe's Rename says so; Apply on an empty motor form names
the datasheet figures to fill in (not the server's "motor has no voltage")."""

from __future__ import annotations

import math

import pytest
from playwright.sync_api import expect

from app.server.routers.motion import player_of
from tests.server.browser import (
    REPO,
    TIMEOUT,
    fresh_tab,
    open_library_robot,
    running_builder,
    wait_until,
)

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)

#: Text that shows a negative zero: "-0", "-0.0", "-0.000" not followed by more digits.
MINUS_ZERO = r"(^|[^0-9.eE])-0(\.0*)?(?![0-9.])"


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    sources = [REPO / "robots" / f"{name}.json" for name in ("puma", "scara")]
    yield from running_builder(tmp_path_factory, sources, parts=REPO / "parts")


@pytest.fixture
def tab(builder, browser):
    player_of(builder.app).pause()
    with fresh_tab(builder, browser) as page:
        yield page


def drawn(tab, builder) -> None:
    tab.wait_for_function("r => window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)


def test_the_limb_editor_takes_units(tab, builder):
    tab.get_by_test_id("limb-forearm").click()
    expect(tab.get_by_test_id("limb-name")).to_have_value("forearm")
    tab.fill("#limb-datum", "10deg")
    tab.fill("#limb-min", "-130 °")
    tab.fill("#limb-max", "2.3rad")
    expect(tab.get_by_test_id("limb-datum-error")).to_be_hidden()
    expect(tab.get_by_test_id("limb-limits-error")).to_be_hidden()
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_have_text("limb changed")
    forearm = builder.session.assembly.limb("forearm")
    assert forearm.datum == pytest.approx(math.radians(10))
    assert forearm.limits == pytest.approx((math.radians(-130), 2.3))
    expect(tab.locator("#limb-max")).to_have_value(str(round(math.degrees(2.3), 4)))

    # a slider's joint: metres, or mm and cm; degrees are refused, naming the units it takes
    open_library_robot(builder, "scara")
    drawn(tab, builder)
    tab.get_by_test_id("limb-lift").click()
    expect(tab.get_by_test_id("limb-name")).to_have_value("lift")
    tab.fill("#limb-min", "30deg")
    expect(tab.get_by_test_id("limb-limits-error")).to_have_text(
        "lower limit: '30deg' has a unit this joint does not take (use m, mm, cm)")
    tab.fill("#limb-min", "-90mm")
    tab.fill("#limb-max", "9cm")
    expect(tab.get_by_test_id("limb-limits-error")).to_be_hidden()
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_have_text("limb changed")
    assert builder.session.assembly.limb("lift").limits == pytest.approx((-0.09, 0.09))


def test_a_straight_s_curve_names_no_joint_where_nothing_moves(tab, builder):
    tab.select_option("[data-testid=motion-from]", "home")
    tab.select_option("[data-testid=motion-to]", "work")
    tab.check("[data-testid=motion-linear]")
    tab.select_option("[data-testid=motion-profile]", "scurve")
    tab.click("[data-testid=motion-plan]")
    summary = tab.get_by_test_id("motion-summary")
    expect(summary).to_contain_text("home → work (linear)")
    plan = player_of(builder.app).plan
    assert plan.profile == "scurve" and plan.tool is not None
    assert plan.limiting[0] == -1  # at rest at the start: nothing limits
    text = summary.text_content()
    assert "Limiting: " in text and " at 0 s" not in text, text
    first = text.split("Limiting: ", 1)[1].split(";")[0]  # e.g. "upper_arm acceleration 0.01–…"
    assert not first.split()[-2].startswith("0–"), text


def test_no_number_in_the_page_reads_minus_zero(tab, builder):
    scan = """re => { const out = [], pattern = new RegExp(re);
        const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
        while (walk.nextNode()) {
          const node = walk.currentNode, box = node.parentElement;
          if (box.closest('[hidden]') === null && pattern.test(node.textContent)) {
            out.push(`${box.id || box.tagName}: ${node.textContent.trim().slice(0, 80)}`);
          }
        }
        for (const el of document.querySelectorAll('input, select')) {
          if (pattern.test(el.value ?? '')) out.push(`${el.id || el.tagName} = ${el.value}`);
        }
        return out; }"""
    for robot, limb in (("puma", "waist"), ("scara", "lift")):
        open_library_robot(builder, robot)
        a = builder.session.assembly
        builder.session.set_values({n: -1e-9 for n in a.joint_names})  # a hair below zero
        drawn(tab, builder)
        wait_until(lambda: tab.evaluate("window.builder.state().values") is not None, "values")
        tab.get_by_test_id(f"limb-{limb}").click()
        expect(tab.get_by_test_id("limb-name")).to_have_value(limb)
        assert tab.evaluate(scan, MINUS_ZERO) == [], robot
        tab.click("[data-testid=tab-part]")
        assert tab.evaluate(scan, MINUS_ZERO) == [], f"{robot}: part designer"
        tab.click("[data-testid=tab-assembly]")


def test_cancelling_a_keyframes_rename_says_so(tab, builder):
    tab.once("dialog", lambda d: d.dismiss())
    tab.click("[data-testid=keyframe-rename-home]")
    expect(tab.get_by_test_id("motion-status")).to_have_text(
        "not renamed: keyframe 'home' is as it was")  # it said "rename: home", as if done
    assert set(builder.session.assembly.keyframes) == {"home", "work"}
    tab.once("dialog", lambda d: d.accept("start"))
    tab.click("[data-testid=keyframe-rename-home]")
    expect(tab.get_by_test_id("motion-status")).to_have_text(
        "keyframe 'home' renamed to 'start'")
    assert set(builder.session.assembly.keyframes) == {"start", "work"}


def test_applying_an_empty_motor_form_names_what_to_fill_in(tab, builder):
    tab.select_option("[data-testid=motor-source]", "waist")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("24")
    tab.click("[data-testid=motor-remove]")
    expect(tab.get_by_test_id("motion-status")).to_have_text("drive removed")
    assert builder.session.assembly.limb("waist").drive is None
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("")  # no drive: an empty form
    tab.select_option("[data-testid=motor-source]", "waist")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("")
    revision = builder.session.current().revision
    tab.click("[data-testid=motor-apply]")  # it said "limb 'waist': drive: motor has no voltage"
    expect(tab.get_by_test_id("motion-status")).to_have_text(
        "fill in the motor's voltage (V), stall torque (N·m), no-load speed (rpm) and "
        "resistance (Ω) from its datasheet, then Apply")
    tab.fill("[data-testid=motor-voltage]", "24")
    tab.click("[data-testid=motor-apply]")
    expect(tab.get_by_test_id("motion-status")).to_have_text(
        "fill in the motor's stall torque (N·m), no-load speed (rpm) and resistance (Ω) "
        "from its datasheet, then Apply")
    assert builder.session.current().revision == revision  # refused: nothing changed
    assert builder.session.assembly.limb("waist").drive is None


def test_the_motor_form_follows_its_joints_drive_through_remove_and_undo(tab, builder):
    tab.select_option("[data-testid=motor-source]", "waist")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("24")
    tab.click("[data-testid=motor-remove]")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("")  # it kept the removed 24
    tab.click("[data-testid=undo]")
    wait_until(lambda: builder.session.assembly.limb("waist").drive is not None, "the undo")
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("24")  # the drive is back
    tab.fill("[data-testid=motor-voltage]", "36")  # typed, not applied: it stays
    tab.click("[data-testid=motor-remove]")
    wait_until(lambda: builder.session.assembly.limb("waist").drive is None, "the removal")
    tab.wait_for_function("r => window.motion.refreshed >= r",
                          arg=builder.session.current().revision)
    expect(tab.get_by_test_id("motor-voltage")).to_have_value("36")


def test_the_limb_editor_shows_a_files_radians_as_round_degrees_and_keeps_them(tab, builder):
    """A file's limits in radians rounded to 6 decimals (-0.523599 and 2.617994: -30 and
    150 degrees) show as -30 and 150, not -30.000005 and 149.999981; an Apply that
    leaves them as shown keeps the file's numbers exactly, and a limit typed anew is
    read as typed."""
    import dataclasses

    builder.session.commit(lambda a: a.with_limbs(
        dataclasses.replace(limb, limits=(-0.523599, 2.617994), value=0.1)
        if limb.name == "forearm" else limb for limb in a.limbs))
    drawn(tab, builder)
    tab.get_by_test_id("limb-forearm").click()
    expect(tab.locator("#limb-min")).to_have_value("-30")  # it showed -30.000005
    expect(tab.locator("#limb-max")).to_have_value("150")
    tab.fill("#limb-name", "elbow_link")  # another field changed, the limits left as shown
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_have_text("limb changed")
    assert builder.session.assembly.limb("elbow_link").limits == (-0.523599, 2.617994)
    tab.fill("#limb-max", "120.5")  # typed: read as typed, in degrees
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_have_text("limb changed")
    assert builder.session.assembly.limb("elbow_link").limits == pytest.approx(
        (-0.523599, math.radians(120.5)), abs=1e-12)
