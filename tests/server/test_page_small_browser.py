"""Small things a newcomer trips over, in a real browser (Playwright + Debian's Chromium):
limits that leave the joint's value out bring it in and say so in degrees; a joint box
takes `30deg`, `0.5rad`, `100mm`; a value a hair below zero shows as 0.0, not -0.0;
cancelling Rename says so instead of "renaming..." for good; the draw-mode select
follows the 3D view when a meshed robot opens; after Add limb the editor shows it;
a part loaded from the workspace is saved back without asking."""

from __future__ import annotations

import math

import pytest
from playwright.sync_api import expect

from app.engine.files import load_shape
from app.formats import load_assembly
from tests.formats.robots import meshed
from tests.server.browser import (
    REPO,
    TIMEOUT,
    running_builder,
    wait_until,
)

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    sources = [REPO / "robots" / f"{name}.json" for name in ("puma", "scara")]
    yield from running_builder(tmp_path_factory, sources, parts=REPO / "parts")


@pytest.fixture
def tab(builder, browser):
    def open_(name):
        builder.session.commit(lambda _: load_assembly(builder.robots / f"{name}.json"),
                               file=f"library/{name}", history=False, origin="open")
    open_("puma")
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    page.set_default_timeout(TIMEOUT)
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.goto(builder.url, wait_until="domcontentloaded")
    page.wait_for_function("r => window.builder && window.builder.drawn.revision >= r",
                           arg=builder.session.current().revision)
    page.open_robot = open_
    yield page
    errors = page.errors
    context.close()
    assert not errors, errors


def test_limits_that_leave_the_value_out_bring_it_in_and_say_so(tab, builder):
    builder.session.set_values({"waist": math.radians(150)})
    tab.get_by_test_id("limb-waist").click()
    tab.wait_for_function("document.getElementById('limb-min').value !== ''")
    tab.fill("#limb-min", "90")
    tab.fill("#limb-max", "-90")
    expect(tab.get_by_test_id("limb-limits-error")).to_have_text(
        "the lower limit 90° is above the upper -90°")
    tab.fill("#limb-min", "-90")
    tab.fill("#limb-max", "90")
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_have_text(
        "limb changed; its value 150° was outside the new limits [-90°, 90°]: now 90°")
    waist = builder.session.assembly.limb("waist")
    assert waist.limits == pytest.approx((-math.pi / 2, math.pi / 2))
    assert waist.value == pytest.approx(math.pi / 2)
    expect(tab.get_by_test_id("joint-value-waist")).to_have_value("90.0")


def test_a_joint_box_takes_units_and_never_shows_minus_zero(tab, builder):
    box = tab.get_by_test_id("joint-value-forearm")
    for typed, expected in (("30deg", math.radians(30)), ("-12.5 °", math.radians(-12.5)),
                            ("0.5rad", 0.5)):
        box.fill(typed)
        box.press("Enter")
        wait_until(lambda e=expected: builder.session.assembly.limb("forearm").value
                   == pytest.approx(e), f"forearm at {typed}")
    box.fill("30mm")
    box.press("Enter")
    expect(tab.get_by_test_id("joint-value-forearm-error")).to_have_text(
        "forearm: '30mm' has a unit this joint does not take (use °, deg, degrees, rad)")
    assert builder.session.assembly.limb("forearm").value == pytest.approx(0.5)
    box.press("Escape")

    builder.session.set_values({"waist": -1e-9})
    expect(tab.get_by_test_id("joint-value-waist")).to_have_value("0.0")

    tab.open_robot("scara")
    lift = tab.get_by_test_id("joint-value-lift")
    expect(lift).to_be_visible()
    lift.fill("50mm")
    lift.press("Enter")
    wait_until(lambda: builder.session.assembly.limb("lift").value == pytest.approx(0.05),
               "lift at 50 mm")


def test_cancelling_rename_says_so(tab, builder):
    (builder.workspace / "robots").mkdir(parents=True, exist_ok=True)
    tab.fill("#save-as-name", "mine")
    tab.click("#save-as")
    wait_until((builder.workspace / "robots" / "mine.json").exists, "the save")
    tab.select_option("#robot-select", "workspace/mine")
    tab.once("dialog", lambda d: d.dismiss())
    tab.click("#file-rename")
    expect(tab.get_by_test_id("status")).to_have_text(
        "not renamed: workspace/mine.json is as it was")
    assert (builder.workspace / "robots" / "mine.json").exists()


def test_the_draw_mode_and_the_editor_follow_the_robot(tab, builder, tmp_path):
    expect(tab.get_by_test_id("draw-mode")).to_have_value("lines")  # the Puma: lines
    meshed_robot = meshed(tmp_path)  # a robot with meshes opens with its solids shown
    builder.session.commit(lambda _: meshed_robot, file=None, history=False, origin="open")
    wait_until(lambda: builder.viewer.draw == "both", "the viewer showing both")
    expect(tab.get_by_test_id("draw-mode")).to_have_value("both")
    tab.open_robot("puma")
    tab.fill("#add-name", "probe")
    tab.click("#add-submit")
    expect(tab.get_by_test_id("limb-probe")).to_be_visible()
    expect(tab.get_by_test_id("limb-selected")).to_have_text("probe")
    expect(tab.get_by_test_id("limb-name")).to_have_value("probe")


def test_saving_a_part_just_loaded_from_the_workspace_does_not_ask(tab, builder):
    asked = []
    tab.on("dialog", lambda d: (asked.append(d.message), d.dismiss()))
    tab.click("#tab-part")
    tab.fill("#part-name", "bracket")
    tab.click("#part-save")
    saved = builder.workspace / "parts" / "bracket.json"
    expect(tab.get_by_test_id("status")).to_have_text(
        "part saved as workspace/parts/bracket.json")
    tab.wait_for_function("[...document.querySelectorAll('#part-load option')]"
                          ".some((o) => o.value === 'parts:bracket')")
    tab.select_option("#part-load", "parts:bracket")
    tab.click("#part-open")
    expect(tab.get_by_test_id("status")).to_have_text("part loaded")
    tab.get_by_test_id("pt-1-z").fill("0.45")
    tab.click("#part-save")
    expect(tab.get_by_test_id("status")).to_have_text(
        "part saved as workspace/parts/bracket.json")
    assert asked == []
    assert load_shape(saved).points[1][2] == 0.45
    # another name that exists still asks
    tab.click("#part-clear")
    tab.fill("#part-name", "bracket")
    tab.click("#part-save")
    expect(tab.get_by_test_id("status")).to_contain_text("not saved: there is already a part")
    assert len(asked) == 1 and load_shape(saved).points[1][2] == 0.45
