"""The page's status bar says "kinematics warming up" while a deferred warm-up runs (the
numpy engine answers IK meanwhile), then "kinematics ready", then nothing (web/engine.js)."""

from __future__ import annotations

import threading
import time

import pytest
import uvicorn
from playwright.sync_api import expect, sync_playwright

from app.engine.resources import ROBOTS_DIR
from app.formats import load_assembly
from app.server.main import create_app
from app.server.state import EditSession
from app.server.warmup import Warmup
from tests.server.browser import CHROMIUM_ARGS, TIMEOUT

pytestmark = pytest.mark.browser


@pytest.fixture
def served(tmp_path):
    """The app (no 3D view) over the Puma with a deferred warm-up not yet started."""
    warmup = Warmup()
    warmup.defer()
    app = create_app(EditSession(load_assembly(ROBOTS_DIR / "puma.json")), robots=ROBOTS_DIR,
                     workspace=tmp_path, warmup=warmup)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        assert thread.is_alive(), "the server did not start"
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    yield f"http://127.0.0.1:{port}/", warmup
    server.should_exit = True
    thread.join(10)


def test_the_status_bar_shows_the_warm_up_then_ready(served):
    url, warmup = served
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        tab = browser.new_page()
        tab.set_default_timeout(TIMEOUT)
        tab.goto(url, wait_until="domcontentloaded")
        badge = tab.get_by_test_id("engine-status")
        expect(badge).to_have_text("kinematics warming up…", timeout=TIMEOUT)
        assert "numpy engine" in (badge.get_attribute("title") or "")
        warmup.start()  # the kernels: compiled (or loaded) here
        expect(badge).to_have_text("kinematics ready", timeout=120_000)
        assert "compiled engine" in (badge.get_attribute("title") or "")
        expect(badge).to_be_hidden(timeout=TIMEOUT)
        browser.close()
