"""In the builder page, sliders that fold the Puma's forearm into its pedestal draw the
colliding limbs red in the projection and name the pair in the status line; moving
back clears both (the report comes over the live socket; docs/collision.md)."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from app.formats import load_assembly
from tests.server.browser import REPO, TIMEOUT, running_builder

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)
RED = (0xD0, 0x02, 0x1B)  # web/app.js COLLIDING_COLOR
#: Counts the projection's pixels of exactly the colliding colour.
RED_PIXELS = """([r, g, b]) => {
  const c = document.getElementById("projection");
  const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i] === r && d[i + 1] === g && d[i + 2] === b) n++;
  return n;
}"""


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"],
                               parts=REPO / "parts")


def slide(tab, joint: str, degrees: float) -> None:
    tab.get_by_test_id(f"slider-{joint}").evaluate(
        f"s => {{ s.value = {degrees}; s.dispatchEvent(new Event('input')); }}")


def test_a_slider_into_a_collision_draws_the_limbs_red_and_names_the_pair(builder, browser):
    builder.session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                           file="library/puma", history=False, origin="open")
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    errors: list[str] = []
    tab.on("pageerror", lambda e: errors.append(str(e)))
    try:
        tab.goto(builder.url, wait_until="domcontentloaded")
        tab.wait_for_function("() => window.builder && window.builder.collisions")
        assert not tab.evaluate("window.builder.collisions.colliding")
        assert tab.evaluate(RED_PIXELS, list(RED)) == 0
        slide(tab, "upper_arm", 45.3)  # 0.79 rad
        slide(tab, "forearm", 86.0)  # 1.5 rad: the forearm hits the pedestal
        expect(tab.locator("#status")).to_contain_text("forearm hits pedestal")
        tab.wait_for_function("() => window.builder.drawn.limbColors.forearm === '#d0021b'")
        colours = tab.evaluate("window.builder.drawn.limbColors")
        assert colours["pedestal"] == "#d0021b" and colours["waist"] != "#d0021b"
        tab.wait_for_function(f"() => ({RED_PIXELS})({list(RED)}) > 50")
        slide(tab, "forearm", 0.0)
        slide(tab, "upper_arm", 0.0)
        expect(tab.locator("#status")).not_to_contain_text("hits")
        tab.wait_for_function("() => window.builder.drawn.limbColors.forearm !== '#d0021b'")
        tab.wait_for_function(f"() => ({RED_PIXELS})({list(RED)}) === 0")
        assert not tab.evaluate("window.builder.collisions.colliding")
        assert not errors, errors
    finally:
        context.close()
