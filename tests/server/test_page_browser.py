"""The builder as a newcomer meets it, in a real browser (Playwright + Debian's Chromium,
as test_browser.py) at 1280x800: the user's files in a workspace apart from the shipped
library; every view (viser, projection, panels, messages) following the session after
a motion, an open, New, an import and an undo, in two tabs; a layout that puts the
robot first; input checked at the field; a busy mark at once; a picture of the view.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import expect

from app.engine.files import assembly_to_dict
from app.engine.pose import pose as pose_of
from app.formats import load_assembly
from app.server.routers.motion import player_of
from tests.server.browser import (
    REPO,
    TIMEOUT,
    answer_unsaved,
    overlap,
    running_builder,
    settled_mask,
    wait_until,
)

pytestmark = pytest.mark.browser
VIEWPORT = {"width": 1280, "height": 800}
expect.set_options(timeout=TIMEOUT)  # wait for state on a loaded machine, not 5 s


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    sources = [REPO / "robots" / f"{name}.json" for name in ("puma", "scara")]
    yield from running_builder(tmp_path_factory, sources, parts=REPO / "parts")


def library_hashes(builder) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for folder in (builder.robots, builder.parts) for p in sorted(folder.iterdir())}


def new_tab(browser, builder, viewport=VIEWPORT):
    context = browser.new_context(viewport=viewport, accept_downloads=True)
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    tab.errors = []
    tab.on("pageerror", lambda e: tab.errors.append(str(e)))
    tab.goto(builder.url, wait_until="domcontentloaded")  # then wait for state, not the iframe
    tab.wait_for_function("r => window.builder && window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)
    return tab


@pytest.fixture
def tabs(builder, browser):
    """Two tabs on the Puma, opened anew from the library (no plan, no workspace files)."""
    player_of(builder.app).pause()
    builder.session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                           file="library/puma", history=False, origin="open")
    for folder in ("robots", "parts"):
        for p in (builder.workspace / folder).glob("*.json"):
            p.unlink()
    opened = [new_tab(browser, builder), new_tab(browser, builder)]
    yield opened
    for tab in opened:
        errors = tab.errors
        tab.context.close()
        assert not errors, errors


def drawn(tab, builder) -> None:
    """Wait until the tab has drawn the session's present revision."""
    tab.wait_for_function("r => window.builder.drawn.revision >= r",
                          arg=builder.session.current().revision)


def open_in(tab, builder, value: str) -> None:
    before = builder.session.current().revision
    tab.select_option("#robot-select", value)
    tab.click("#open")
    answer_unsaved(tab)  # the page asks before dropping unsaved changes
    wait_until(lambda: builder.session.current().revision > before, f"{value} opened")


# -- the workspace ------------------------------------------------------------------------
def test_saves_go_to_the_workspace_and_ask_before_replacing(tabs, builder):
    tab, other = tabs
    shipped = library_hashes(builder)
    ws = builder.workspace / "robots"
    expect(tab.get_by_test_id("file")).to_have_text("library/puma.json (read-only)")
    shipped_options = tab.locator("#robot-select optgroup[label='Library (read-only)'] option")
    expect(shipped_options).to_have_count(2)

    # Save on a shipped robot puts the user's copy in the workspace.
    builder.session.set_values({"waist": 0.5})
    tab.click("#save")
    wait_until(lambda: (ws / "puma.json").exists(), "the workspace copy")
    expect(tab.get_by_test_id("file")).to_have_text("workspace/puma.json")
    expect(other.get_by_test_id("file")).to_have_text("workspace/puma.json")
    expect(tab.locator("#robot-select optgroup[label='Your workspace'] option")).to_have_count(1)
    assert load_assembly(ws / "puma.json").limb("waist").value == 0.5

    # Save as a second name; then saving over it asks: No keeps the file, Yes replaces it.
    tab.fill("#save-as-name", "second")
    tab.click("#save-as")
    wait_until(lambda: (ws / "second.json").exists(), "second.json")
    builder.session.set_values({"waist": -0.25})
    tab.fill("#save-as-name", "puma")
    asked = []
    tab.once("dialog", lambda d: (asked.append(d.message), d.dismiss()))
    tab.click("#save-as")
    expect(tab.get_by_test_id("status")).to_contain_text("not saved: there is already a robot")
    assert "Replace the robot?" in asked[0]
    assert load_assembly(ws / "puma.json").limb("waist").value == 0.5
    tab.once("dialog", lambda d: d.accept())
    tab.click("#save-as")
    expect(tab.get_by_test_id("status")).to_have_text("saved as workspace/puma.json")
    wait_until(lambda: load_assembly(ws / "puma.json").limb("waist").value == -0.25,
               "the replaced file")
    expect(tab.get_by_test_id("dirty")).to_be_hidden()

    # Rename and delete the workspace's files; the shipped ones refuse with a sentence.
    tab.select_option("#robot-select", "workspace/second")
    tab.once("dialog", lambda d: d.accept("renamed"))
    tab.click("#file-rename")
    wait_until(lambda: (ws / "renamed.json").exists() and not (ws / "second.json").exists(),
               "the renamed file")
    expect(tab.locator("#robot-select")).to_have_value("workspace/renamed")
    tab.once("dialog", lambda d: d.accept())
    tab.click("#file-delete")
    wait_until(lambda: not (ws / "renamed.json").exists(), "the deleted file")
    tab.select_option("#robot-select", "library/scara")
    tab.click("#file-delete")
    expect(tab.get_by_test_id("status")).to_have_text(
        "scara is a shipped robot (read-only): open it and Save to keep your own copy")

    # The export downloads under the file's name.
    with tab.expect_download() as download:
        tab.click("#export")
    assert download.value.suggested_filename == "puma.json"
    assert library_hashes(builder) == shipped


def test_a_part_goes_to_the_workspace_and_bad_names_get_a_sentence(tabs, builder):
    tab, _ = tabs
    shipped = library_hashes(builder)
    tab.fill("#save-as-name", "a/b")
    expect(tab.get_by_test_id("save-as-name-error")).to_have_text(
        "file name 'a/b' is not allowed: use letters, digits, spaces, '_', '-' and '.', "
        "at most 100 characters, no folders")
    tab.click("#save-as")
    expect(tab.get_by_test_id("status")).to_contain_text("file name 'a/b' is not allowed")
    tab.click("#tab-part")
    tab.fill("#part-name", "my bracket")
    tab.click("#part-save")
    part = builder.workspace / "parts" / "my bracket.json"
    wait_until(part.exists, "the saved part")
    expect(tab.get_by_test_id("status")).to_have_text(
        "part saved as workspace/parts/my bracket.json")
    # The library's parts stay as shipped; the new part is listed as the user's.
    expect(tab.locator("#part-load option[value='parts:my bracket']")).to_have_text(
        "my bracket (yours)")
    assert library_hashes(builder) == shipped
    assert not list(builder.robots.glob("*bracket*")) and not list(builder.parts.glob("my*"))


# -- input checked at the field ------------------------------------------------------------
def test_numbers_are_checked_at_the_field(tabs, builder):
    tab, _ = tabs
    tab.click("#tab-part")
    tab.get_by_test_id("pt-1-z").fill("1e999")
    error = tab.get_by_test_id("part-points-error")
    expect(error).to_have_text("point 1 z: 1e999 is too large to be a number here")
    expect(tab.get_by_test_id("pt-1-z")).to_have_class("invalid")
    tab.click("#part-save")
    expect(tab.get_by_test_id("status")).to_have_text(
        "point 1 z: 1e999 is too large to be a number here")
    tab.get_by_test_id("pt-1-z").fill("abc")
    expect(error).to_have_text("point 1 z: 'abc' is not a number")
    tab.get_by_test_id("pt-1-z").fill("0.25")
    expect(error).to_be_hidden()
    # No points: the part cannot be used or saved (and the API refuses it too).
    tab.click("#part-clear")
    tab.get_by_test_id("pt-0-delete").click()
    tab.click("#part-use")
    expect(tab.get_by_test_id("status")).to_have_text(
        "a part needs at least one point: add one first")
    assert "part" not in builder.session.assembly.shapes
    assert not (builder.workspace / "parts" / "part.json").exists()

    # Limits: both blank is a joint without limits; one blank is a sentence beside them.
    tab.click("#tab-assembly")
    tab.get_by_test_id("limb-waist").click()
    tab.fill("#limb-min", "")
    tab.fill("#limb-max", "")
    tab.click("#limb-apply")
    wait_until(lambda: builder.session.assembly.limb("waist").limits is None, "no limits")
    drawn(tab, builder)  # the form refills from the new state: type after it
    tab.fill("#limb-max", "90")
    expect(tab.get_by_test_id("limb-limits-error")).to_have_text(
        "give both limits, or leave both blank for a joint without limits")
    tab.click("#limb-apply")
    expect(tab.get_by_test_id("status")).to_contain_text("give both limits")
    assert builder.session.assembly.limb("waist").limits is None
    tab.fill("#limb-min", "-90")
    tab.fill("#limb-datum", "ten")
    expect(tab.get_by_test_id("limb-datum-error")).to_have_text("datum: 'ten' is not a number")
    tab.fill("#limb-datum", "0")
    tab.click("#limb-apply")
    wait_until(lambda: builder.session.assembly.limb("waist").limits is not None, "limits")
    assert np.allclose(builder.session.assembly.limb("waist").limits,
                       [-math.pi / 2, math.pi / 2])


def test_sliders_step_from_zero_and_a_number_box_sets_the_joint(tabs, builder):
    tab, other = tabs
    slider = tab.get_by_test_id("slider-waist")
    lo, step = float(slider.get_attribute("min")), float(slider.get_attribute("step"))
    assert step == 0.1 and abs(round(lo / step) - lo / step) < 1e-9  # 0 and 30 on the grid
    slider.evaluate("s => { s.value = 30; s.dispatchEvent(new Event('input')); }")
    wait_until(lambda: builder.session.assembly.limb("waist").value == math.radians(30),
               "exactly 30 degrees")
    expect(other.get_by_test_id("joint-value-waist")).to_have_value("30.0")
    box = tab.get_by_test_id("joint-value-forearm")
    box.fill("12.5")
    box.press("Enter")
    wait_until(lambda: builder.session.assembly.limb("forearm").value == math.radians(12.5),
               "the typed value")
    expect(other.get_by_test_id("slider-forearm")).to_have_value("12.5")
    before = builder.session.current().revision
    box.fill("999")
    box.press("Enter")
    expect(tab.get_by_test_id("joint-value-forearm-error")).to_have_text(
        "forearm: 999° is outside its range [-135.21804, 135.21804]")
    box.fill("x")
    box.press("Enter")
    expect(tab.get_by_test_id("joint-value-forearm-error")).to_have_text(
        "forearm: 'x' is not a number")
    assert builder.session.current().revision == before  # nothing was sent


def test_planning_home_to_home_says_nothing_moves(tabs, builder):
    tab, _ = tabs
    tab.select_option("#motion-from", "home")
    tab.select_option("#motion-to", "home")
    tab.click("#motion-plan")
    expect(tab.get_by_test_id("motion-summary")).to_contain_text(
        "home → home (joint): nothing moves (the robot is already at the goal)")


# -- one source of truth ---------------------------------------------------------------------
def test_after_a_motion_reopening_puts_every_view_back(tabs, builder, browser):
    tab, other = tabs
    server = builder.viewer.server
    wait_until(lambda: len(server.get_clients()) >= 2, "both tabs' viser clients")
    before = set(server.get_clients())
    tab.select_option("#motion-from", "home")
    tab.select_option("#motion-to", "work")
    tab.click("#motion-plan")
    expect(tab.get_by_test_id("play")).to_be_enabled()
    player = player_of(builder.app)
    player.set_speed(10.0)
    tab.click("#play")
    wait_until(lambda: player.plan is not None and not player.status()["playing"]
               and player.status()["t"] == player.plan.duration, "the motion's end")
    end = builder.session.assembly.joint_values()
    assert "/motion/limit" in server.scene._handle_from_node_name
    for client_id in before:  # the last poses reach both tabs' 3D views
        settled_mask(builder, server.get_clients()[client_id])
    open_in(tab, builder, "library/puma")
    file_pose = load_assembly(builder.robots / "puma.json").joint_values()
    assert np.allclose(builder.session.assembly.joint_values(), file_pose)
    assert not np.allclose(end, file_pose)
    # The page's panels and the projection, in both tabs.
    for t in (tab, other):
        drawn(t, builder)
        expect(t.get_by_test_id("joint-value-forearm")).to_have_value(
            f"{math.degrees(file_pose[2]):.1f}")
        expect(t.get_by_test_id("play")).to_be_disabled()
        expect(t.get_by_test_id("motion-summary")).to_have_text("")
        xy = np.array(t.evaluate("Array.from(window.builder.state().points)")).reshape(-1, 3)
        assert np.allclose(xy, pose_of(builder.session.assembly).points, atol=1e-5)
    # viser: the motion's path and label are gone, and the open tabs show what a new one does.
    assert "/motion/limit" not in server.scene._handle_from_node_name
    fresh = new_tab(browser, builder)
    wait_until(lambda: len(set(server.get_clients()) - before) >= 1, "the new tab's client")
    clients = server.get_clients()
    new = settled_mask(builder, clients[next(iter(set(clients) - before))])
    assert new.sum() > 50
    for client_id in before:
        # same pose: 0.88 to 1 run to run (SwiftShader's thin lines); the stale pose of the
        # bug moved the whole arm, leaving far less of the thin wire in common
        assert overlap(settled_mask(builder, clients[client_id]), new) > 0.75
    fresh.context.close()


def test_leftovers_of_one_robot_never_stay_under_the_next(tabs, builder):
    tab, other = tabs
    tab.get_by_test_id("ik-samples").fill("500")
    tab.click("#ik-workspace")
    wait_until(lambda: "/ik/workspace" in builder.viewer.server.scene._handle_from_node_name,
               "the workspace cloud in 3D")
    tab.wait_for_function("window.builderIK.cloud !== null")
    open_in(other, builder, "library/scara")
    wait_until(lambda: "/ik/workspace" not in builder.viewer.server.scene._handle_from_node_name,
               "the cloud gone from 3D")
    for t in (tab, other):
        t.wait_for_function("window.builderIK.cloud === null")
        expect(t.get_by_test_id("status")).to_have_text("opened library/scara.json")
    # New has no movable joint: the IK panel says so, and opening a robot clears it.
    tab.click("#new")
    answer_unsaved(tab)
    for t in (tab, other):
        expect(t.get_by_test_id("ik-message")).to_have_text("the robot has no movable joint")
        expect(t.get_by_test_id("status")).to_have_text("new robot (not saved yet)")
    open_in(tab, builder, "library/puma")
    for t in (tab, other):
        expect(t.get_by_test_id("ik-message")).to_have_text("")
    # Import, then Undo: every tab says what the session did last.
    data = assembly_to_dict(load_assembly(builder.robots / "scara.json"))
    tab.evaluate("""text => { const dt = new DataTransfer();
        dt.items.add(new File([text], 'scara.json'));
        const i = document.getElementById('import-file'); i.files = dt.files;
        i.dispatchEvent(new Event('change')); }""", json.dumps(data))
    answer_unsaved(tab)
    for t in (tab, other):
        expect(t.get_by_test_id("status")).to_have_text("imported (not saved yet)")
    other.click("#undo")
    for t in (tab, other):
        expect(t.get_by_test_id("status")).to_have_text("undone")
        expect(t.get_by_test_id("file")).to_have_text("library/puma.json (read-only)")


# -- layout, feedback, pictures ------------------------------------------------------------------
def area(tab, selector: str) -> float:
    box = tab.locator(selector).bounding_box()
    return box["width"] * box["height"]


def test_the_robot_comes_first_and_the_status_never_moves_the_page(tabs, builder):
    tab, _ = tabs
    view = area(tab, "#viewer")
    assert view > area(tab, "#left") and view > area(tab, "#right")
    assert tab.locator("#viewer").bounding_box()["width"] >= 600
    main_before = tab.locator("main").bounding_box()
    toolbar = tab.locator("#toolbar").bounding_box()
    assert toolbar["height"] == 40
    # A long sentence: one line in the status bar, the page stays put; a click shows all.
    tab.evaluate("""text => { const dt = new DataTransfer();
        dt.items.add(new File([text], 'bad.json'));
        const i = document.getElementById('import-file'); i.files = dt.files;
        i.dispatchEvent(new Event('change')); }""",
                 json.dumps({"format": "robot-builder.assembly", "version": 1, "limbs": [
                     {"name": "x" * 60, "shape": "y" * 60}]}))
    answer_unsaved(tab)
    status = tab.get_by_test_id("status")
    expect(status).to_have_class("error")
    assert tab.locator("main").bounding_box() == main_before
    assert status.bounding_box()["height"] <= 24
    full = status.text_content()
    status.click()
    expect(status).to_have_class("error expanded")
    assert status.bounding_box()["height"] > 24 or len(full) < 120
    assert tab.locator("main").bounding_box() == main_before


def test_fit_aims_the_camera_and_the_projection_refits(tabs, builder):
    tab, _ = tabs
    server = builder.viewer.server
    wait_until(lambda: len(server.get_clients()) >= 2, "the viser clients")
    for client in server.get_clients().values():
        client.camera.look_at = np.array([5.0, 5.0, 5.0])
    builder.session.set_values({"upper_arm": -1.5, "forearm": 0.0})  # stretched up: taller
    points = pose_of(builder.session.assembly).points
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    tab.click("#fit")
    for client in server.get_clients().values():
        wait_until(lambda c=client: np.abs(c.camera.look_at - centre).max() < 1e-6,
                   "the camera to look at the robot's centre")
    drawn(tab, builder)
    # every point of the projection inside its canvas
    inside = tab.evaluate("""() => { const d = window.builder.drawn;
        const c = document.getElementById('projection');
        let ok = true;
        for (let i = 0; i < d.xy.length / 2; i++) {
          const x = c.width / 2 + (d.xy[2 * i] - d.fit.cx) * d.fit.scale;
          const y = c.height / 2 - (d.xy[2 * i + 1] - d.fit.cy) * d.fit.scale;
          if (x < 0 || y < 0 || x > c.width || y > c.height) ok = false;
        }
        return ok; }""")
    assert inside


def test_every_click_is_answered_at_once(tabs, builder):
    tab, _ = tabs
    got = tab.evaluate("""() => { document.getElementById('add-name').value = 'quick';
        const t0 = performance.now();
        document.getElementById('add-submit').click();
        return {busy: window.builder.busy(), shown: !document.getElementById('busy').hidden,
                status: document.getElementById('status').textContent,
                ms: performance.now() - t0}; }""")
    assert got["busy"] == 1 and got["shown"] and got["status"] == "adding the limb…"
    assert got["ms"] < 100
    wait_until(lambda: "quick" in builder.session.assembly.index, "the added limb")
    expect(tab.get_by_test_id("busy")).to_be_hidden()
    # the answer, or (when the new limb lands in another) the self-collision report after it
    expect(tab.get_by_test_id("status")).to_have_text(re.compile(r"^limb added$|^quick hits "))


#: Click the button ``id`` in the page and record, from the click (ms), the busy mark shown
#: or hidden ("mark") and the page's progress cursor on or off ("cursor") until the answer.
CLICK_WATCHED = """async (id) => {
  const out = [], t0 = performance.now(), busy = document.getElementById('busy');
  const seen = new MutationObserver((ms) => { for (const m of ms) out.push(m.target === busy
      ? [performance.now() - t0, 'mark', !busy.hidden]
      : [performance.now() - t0, 'cursor', document.body.classList.contains('busy')]); });
  seen.observe(document.body, { attributes: true, attributeFilter: ['class'] });
  seen.observe(busy, { attributes: true, attributeFilter: ['hidden'] });
  document.getElementById(id).click();
  while (window.builder.busy()) await new Promise((r) => setTimeout(r, 10));
  await new Promise((r) => setTimeout(r, 50));
  seen.disconnect();
  return out; }"""


def cursor_of(events: list) -> tuple[float, list]:
    """When the busy mark went (ms after the click) and the cursor's changes."""
    end = [t for t, what, on in events if what == "mark" and not on][-1]
    return end, [(t, on) for t, what, on in events if what == "cursor"]


def test_a_slow_answer_gets_the_progress_cursor_a_quick_one_does_not(tabs, builder):
    """The busy mark shows at once; the progress cursor over the whole page (restyling
    every element, ~5 ms each way) only once a request has taken 0.3 s, and it goes with
    the answer: an answer within 0.3 s never gets it."""
    import time

    tab, _ = tabs
    builder.session.set_values({"waist": 0.3})  # something to undo
    expect(tab.locator("#undo")).to_be_enabled()
    end, cursor = cursor_of(tab.evaluate(CLICK_WATCHED, "undo"))  # quick, on an idle machine
    if end < 300:
        assert cursor == [], (end, cursor)
    else:  # (a loaded machine: the cursor, if any, came at 0.3 s and went with the answer)
        assert cursor in ([], [(cursor[0][0], True), (cursor[-1][0], False)]), (end, cursor)
        assert not cursor or cursor[0][0] >= 295, (end, cursor)
    tab.route("**/api/redo", lambda route: (time.sleep(0.8), route.continue_()))
    end, cursor = cursor_of(tab.evaluate(CLICK_WATCHED, "redo"))  # slow: held 0.8 s
    tab.unroute("**/api/redo")
    assert end >= 800 and [on for _, on in cursor] == [True, False], (end, cursor)
    assert 295 <= cursor[0][0] < end <= cursor[1][0] + 1, (end, cursor)


def test_the_picture_button_downloads_the_view(tabs, builder):
    tab, _ = tabs
    with tab.expect_download() as download:
        tab.click("#picture")
    assert download.value.suggested_filename == "puma.png"
    data = Path(download.value.path()).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(data[16:20], "big") == 1200  # the PNG's width
    tab.select_option("#picture-format", "svg")
    with tab.expect_download() as download:
        tab.click("#picture")
    assert download.value.suggested_filename == "puma.svg"
    svg = Path(download.value.path()).read_text(encoding="utf-8")
    assert "<svg" in svg and "Puma" in svg  # titled
