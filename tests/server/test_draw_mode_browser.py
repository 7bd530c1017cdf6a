"""The page's draw-mode select follows the 3D view, in a real browser (Playwright + Debian's
Chromium): a mode chosen in viser's own "Draw" dropdown (in the 3D view's panel of one
tab) shows in that tab's select and in another tab's; one chosen in a page shows in
viser's dropdown and the other page; a page opened later starts with it."""

from __future__ import annotations

import pytest
from playwright.sync_api import expect

from app.formats import load_assembly
from tests.server.browser import REPO, TIMEOUT, running_builder, wait_until

pytestmark = pytest.mark.browser
expect.set_options(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [REPO / "robots" / "puma.json"])


@pytest.fixture
def context(builder, browser):
    builder.session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                           file="library/puma", history=False, origin="open")
    builder.viewer.set_draw("lines")
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    ctx.errors = []
    yield ctx
    ctx.close()
    assert not ctx.errors, ctx.errors


def open_page(context, builder):
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    tab.on("pageerror", lambda e: context.errors.append(str(e)))
    tab.goto(builder.url, wait_until="domcontentloaded")
    tab.wait_for_function("r => window.builder && window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)
    return tab


def choose_in_viser(tab, mode: str) -> None:
    """Pick ``mode`` in viser's own "Draw" dropdown, in the tab's 3D view panel (unfolded
    first), as a user does."""
    viser = tab.frame_locator("#viewer")
    handle = viser.locator("[data-testid=floating-panel-handle]")
    expect(handle).to_be_visible()
    if handle.get_attribute("data-dock-collapsed") == "true":
        handle.click()
    menu = viser.get_by_role("combobox", name="Draw")
    expect(menu).to_be_visible()
    menu.click()
    viser.get_by_role("option", name=mode, exact=True).click()


def test_the_select_follows_vissers_own_dropdown(context, builder):
    a, b = open_page(context, builder), open_page(context, builder)
    for tab in (a, b):
        expect(tab.locator("#draw-mode")).to_have_value("lines")
    wait_until(lambda: len(builder.viewer.server.get_clients()) == 2, "both tabs' viser")

    choose_in_viser(a, "both")
    wait_until(lambda: builder.viewer.draw == "both", "the view drawing both")
    for tab in (a, b):  # the tab whose 3D view it was, and the other
        expect(tab.locator("#draw-mode")).to_have_value("both")

    # the other way: chosen in tab B's select, viser's dropdown in A says so, and A's select
    b.select_option("#draw-mode", "solids")
    wait_until(lambda: builder.viewer.draw == "solids", "the view drawing solids")
    expect(a.locator("#draw-mode")).to_have_value("solids")
    expect(a.frame_locator("#viewer").get_by_role("combobox", name="Draw")).to_have_value(
        "solids")

    # a page opened now starts with what the view draws
    c = open_page(context, builder)
    expect(c.locator("#draw-mode")).to_have_value("solids")
