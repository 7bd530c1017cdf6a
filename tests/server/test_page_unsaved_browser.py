"""Unsaved work is never lost silently, in a real browser (Playwright + Debian's Chromium):
Open, New and Import ask first (Save, Discard, Cancel) when there are unsaved changes;
a page whose server restarts says so, connects again, shows the new server's state
(status, panels, the 3D view's viser client) and offers back the unsaved changes the
journal kept ("Restore unsaved changes to tri-arm?")."""

from __future__ import annotations

import json
import shutil
import socket

import pytest
from playwright.sync_api import expect

from app.formats import load_assembly
from app.server.run import Builder
from tests.server.browser import (
    REPO,
    TIMEOUT,
    running_builder,
    wait_until,
)

pytestmark = pytest.mark.browser
VIEWPORT = {"width": 1280, "height": 800}
expect.set_options(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    sources = [REPO / "robots" / f"{name}.json" for name in ("puma", "scara")]
    yield from running_builder(tmp_path_factory, sources, parts=REPO / "parts")


def new_tab(browser, url, revision):
    context = browser.new_context(viewport=VIEWPORT)
    tab = context.new_page()
    tab.set_default_timeout(TIMEOUT)
    tab.errors = []
    tab.on("pageerror", lambda e: tab.errors.append(str(e)))
    tab.goto(url, wait_until="domcontentloaded")
    tab.wait_for_function("r => window.builder && window.builder.drawn.revision >= r",
                          arg=revision)
    return tab


def test_open_new_and_import_ask_before_dropping_unsaved_changes(builder, browser):
    session = builder.session
    session.commit(lambda _: load_assembly(builder.robots / "puma.json"), file="library/puma",
                   history=False, origin="open")
    tab = new_tab(browser, builder.url, session.current().revision)
    dialog = tab.get_by_test_id("unsaved")
    try:
        # Nothing unsaved: New asks nothing.
        tab.click("#new")
        wait_until(lambda: session.file is None, "the new robot")
        expect(dialog).to_be_hidden()
        # Unsaved: New asks; Cancel keeps the robot and its undo, and says so.
        session.commit(lambda _: load_assembly(builder.robots / "puma.json"),
                       file="library/puma", history=False, origin="open")
        session.set_values({"waist": 0.3})
        expect(tab.get_by_test_id("dirty")).to_be_visible()
        revision = session.current().revision
        tab.click("#new")
        expect(dialog).to_be_visible()
        expect(tab.get_by_test_id("unsaved-text")).to_contain_text("has unsaved changes")
        tab.get_by_test_id("unsaved-cancel").click()
        expect(dialog).to_be_hidden()
        expect(tab.get_by_test_id("status")).to_contain_text(
            "starting a new robot cancelled: the unsaved changes are kept")
        assert session.current().revision == revision and session.current().can_undo

        # Open asks too; Discard opens the other robot.
        tab.select_option("#robot-select", "library/scara")
        tab.click("#open")
        expect(dialog).to_be_visible()
        tab.get_by_test_id("unsaved-discard").click()
        wait_until(lambda: session.file == "library/scara", "scara opened")

        # Import asks; Save keeps the changes in the workspace, then imports.
        session.set_values({session.assembly.joint_names[0]: 0.2})
        expect(tab.get_by_test_id("dirty")).to_be_visible()
        data = json.loads((builder.robots / "puma.json").read_text())
        data["name"] = "imported puma"
        tab.set_input_files("#import-file", [{"name": "p.json", "mimeType": "application/json",
                                              "buffer": json.dumps(data).encode()}])
        expect(dialog).to_be_visible()
        expect(tab.get_by_test_id("unsaved-text")).to_contain_text("before importing p.json")
        tab.get_by_test_id("unsaved-save").click()
        saved = builder.workspace / "robots" / "scara.json"
        wait_until(saved.exists, "the save into the workspace")
        wait_until(lambda: session.assembly.name == "imported puma", "the import")
        scara = load_assembly(saved)
        assert scara.limb(scara.joint_names[0]).value == pytest.approx(0.2)

        # Open while unsaved, then Escape: as Cancel.
        session.set_values({"waist": -0.1})
        tab.select_option("#robot-select", "library/puma")
        tab.click("#open")
        expect(dialog).to_be_visible()
        tab.keyboard.press("Escape")
        expect(dialog).to_be_hidden()
        expect(tab.get_by_test_id("status")).to_contain_text("cancelled")
        assert session.assembly.name == "imported puma"
        assert not tab.errors, tab.errors
    finally:
        tab.context.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_restarted_server_is_shown_and_its_unsaved_changes_offered_back(
        tmp_path, browser):
    robots, workspace = tmp_path / "robots", tmp_path / "workspace"
    robots.mkdir()
    (workspace / "robots").mkdir(parents=True)
    shutil.copy(REPO / "robots" / "puma.json", robots / "puma.json")
    shutil.copy(REPO / "robots" / "scara.json", workspace / "robots" / "tri-arm.json")
    port = free_port()

    def start(file: str) -> Builder:
        where, name = file.split("/")
        folder = robots if where == "library" else workspace / "robots"
        return Builder(load_assembly(folder / f"{name}.json"), file=file, port=port,
                       robots=robots, parts=REPO / "parts", workspace=workspace).start()

    first = start("workspace/tri-arm")
    running = [first]
    joint = first.session.assembly.joint_names[0]
    tab = new_tab(browser, first.url, first.session.current().revision)
    try:
        first.session.set_values({joint: 0.25})
        wait_until((workspace / "journal" / "unsaved.json").exists, "the journal")
        expect(tab.get_by_test_id("dirty")).to_be_visible()
        running.pop().stop()
        expect(tab.get_by_test_id("status")).to_contain_text("the server is not answering")

        second = start("library/puma")  # the restart opens another robot
        running.append(second)
        status = tab.get_by_test_id("status")
        expect(status).to_contain_text("connected again: the server holds library/puma.json")
        expect(tab.get_by_test_id("file")).to_have_text("library/puma.json (read-only)")
        expect(tab.get_by_test_id("restore")).to_be_visible()
        expect(tab.get_by_test_id("restore-text")).to_contain_text(
            "Restore unsaved changes to tri-arm?")
        # the 3D view follows the new server: its viser client connects to the new viser
        wait_until(lambda: len(second.viewer.server.get_clients()) >= 1,
                   "the 3D view on the new server")

        tab.get_by_test_id("restore-yes").click()
        wait_until(lambda: second.session.file == "workspace/tri-arm"
                   and second.session.assembly.limb(joint).value == pytest.approx(0.25),
                   "the restored changes")
        expect(status).to_contain_text("restored the unsaved changes to workspace/tri-arm.json")
        expect(tab.get_by_test_id("dirty")).to_be_visible()
        expect(tab.get_by_test_id(f"slider-{joint}")).to_be_attached()
        assert second.session.current().dirty and second.session.current().can_undo
        assert not tab.errors, tab.errors
    finally:
        tab.context.close()
        for b in running:
            b.stop()
