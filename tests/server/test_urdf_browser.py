"""An imported URDF in the builder, in a real browser (Playwright + Debian's Chromium):
the page's and viser's sliders carry the URDF joint names beside the limb names, a
mimic finger has no slider, and moving its source moves it too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import expect

from app.engine.pose import limb_transforms
from app.formats import export_assembly, load_assembly
from app.formats.urdf import read_urdf
from tests.server.browser import (
    TIMEOUT,
    open_tab,
    running_builder,
    wait_until,
)

pytestmark = pytest.mark.browser
GRIPPER = Path(__file__).parents[1] / "data" / "urdf" / "gripper.urdf"


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    source = tmp_path_factory.mktemp("imported") / "gripper.json"
    export_assembly(read_urdf(GRIPPER).assembly, source)
    yield from running_builder(tmp_path_factory, [source])


def test_sliders_show_urdf_joint_names_and_the_mimic_follows(builder, browser):
    context = browser.new_context(viewport={"width": 1500, "height": 900})
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    errors: list[str] = []
    tab.on("pageerror", lambda e: errors.append(str(e)))
    open_tab(tab, builder)
    label = tab.get_by_test_id("slider-left_finger").locator("xpath=..")  # its <label>
    expect(label).to_contain_text("left_finger [finger_joint]")
    expect(tab.get_by_test_id("slider-wrist")).to_be_visible()
    assert tab.get_by_test_id("slider-right_finger").count() == 0
    assert set(builder.viewer._sliders) == {"wrist", "left_finger"}  # viser's too
    assert builder.viewer._sliders["left_finger"][0].label == "left_finger [finger_joint] (m)"
    assert builder.viewer._sliders["wrist"][0].label == "wrist [wrist_roll] (°)"
    # the page's slider moves the source; the mimic follows on the server and the page
    tab.get_by_test_id("slider-left_finger").fill("0.03")
    wait_until(lambda: abs(builder.session.assembly.limb("left_finger").value - 0.03) < 1e-9,
               "the slider moving the finger")
    a = builder.session.assembly
    assert a.limb("right_finger").value == pytest.approx(0.031)
    expected = limb_transforms(load_assembly(builder.robots / "gripper.json").with_values(
        {"finger_joint": 0.03}))
    assert np.abs(limb_transforms(a) - expected).max() < 1e-12
    context.close()
    assert not errors, errors
