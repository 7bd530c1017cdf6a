"""Where the page frames the 3D view from (docs/builder.md, "The 3D view in a process of
its own"): the other loopback name than the page's (127.0.0.1 <-> localhost), another
site, so that Chromium runs viser's WebGL in a process of its own; the page's own origin
for any other name, and whenever an access token guards the server (its cookie belongs
to the page's host only). viser's pages may be framed by those two origins only.

In a real Chromium (Playwright, Debian's /usr/bin/chromium): the page at 127.0.0.1
frames viser from localhost, viser's canvas is drawn there, and the frame is a target of
its own (an out-of-process iframe, as Chromium's DevTools protocol lists it).
"""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from playwright.sync_api import expect

from app.formats import load_assembly
from app.server.guard import other_loopback
from app.server.main import create_app
from app.server.run import Builder
from app.server.state import EditSession
from app.server.viewer import Viewer
from tests.server.browser import REPO, TIMEOUT, fresh_tab, running_builder

PUMA = REPO / "robots" / "puma.json"


@pytest.mark.parametrize(("host", "other"), [
    ("127.0.0.1:8000", "localhost:8000"),
    ("localhost:8000", "127.0.0.1:8000"),
    ("LOCALHOST:8000", "127.0.0.1:8000"),
    ("127.0.0.1", "localhost"),
    ("[::1]:8000", None),
    ("192.168.1.7:8000", None),
    ("evil.example:8000", None),
    ("", None),
])
def test_other_loopback_swaps_the_two_loopback_names_only(host, other):
    assert other_loopback(host) == other


@pytest.fixture
def viewer():
    v = Viewer(EditSession(load_assembly(PUMA)), port=0, own_site=True)
    try:
        yield v
    finally:
        v.close()


def get_at(viewer, tmp_path, base: str, path: str):
    """GET ``path`` of the app over ``viewer``, the page at ``base`` (its Host)."""
    app = create_app(viewer.session, viewer=viewer, workspace=tmp_path,
                     hosts={"127.0.0.1", "localhost", "::1"})
    with TestClient(app, base_url=base) as client:
        return client.get(path)


@pytest.mark.parametrize(("base", "address"), [
    ("http://127.0.0.1:8000", "http://localhost:8000/viser/"),
    ("http://localhost:8000", "http://127.0.0.1:8000/viser/"),
    ("http://[::1]:8000", "/viser/"),
])
def test_the_page_is_told_the_other_loopback_name(viewer, tmp_path, base, address):
    answer = get_at(viewer, tmp_path, base, "/api/view/address")
    assert answer.status_code == 200, answer.text
    assert answer.json() == {"address": address}


@pytest.mark.parametrize(("base", "framers"), [
    ("http://127.0.0.1:8000", "frame-ancestors 'self' http://localhost:8000"),
    ("http://localhost:8000", "frame-ancestors 'self' http://127.0.0.1:8000"),
    ("http://[::1]:8000", "frame-ancestors 'self'"),
])
def test_only_the_builder_page_may_frame_viser(viewer, tmp_path, base, framers):
    answer = get_at(viewer, tmp_path, base, "/viser/")
    assert answer.status_code == 200
    assert answer.headers["content-security-policy"] == framers


def test_a_viewer_not_on_a_site_of_its_own_is_framed_from_the_page_origin(tmp_path):
    v = Viewer(EditSession(load_assembly(PUMA)), port=0)
    try:
        with TestClient(create_app(v.session, viewer=v, workspace=tmp_path),
                        base_url="http://127.0.0.1:8000") as client:
            assert client.get("/api/view/address").json() == {"address": "/viser/"}
    finally:
        v.close()


@pytest.mark.parametrize(("token", "own_site"), [(None, True), ("a-token", False)])
def test_the_server_frames_from_the_other_name_unless_a_token_guards_it(tmp_path, token,
                                                                        own_site):
    b = Builder(load_assembly(PUMA), port=0, token=token, workspace=tmp_path)
    try:
        assert b.viewer.own_site is own_site
    finally:
        b.viewer.close()


@pytest.fixture(scope="module")
def builder(tmp_path_factory):
    yield from running_builder(tmp_path_factory, [PUMA])


@pytest.mark.browser
def test_the_3d_view_is_framed_from_localhost_in_a_process_of_its_own(builder, browser):
    assert builder.url.startswith("http://127.0.0.1:")
    with fresh_tab(builder, browser) as page:
        frame = page.locator("#viewer")
        expect(frame).to_have_attribute("src", f"http://localhost:{builder.port}/viser/",
                                        timeout=TIMEOUT)
        viser = page.frame_locator("#viewer")
        expect(viser.locator("canvas").first).to_be_visible(timeout=TIMEOUT)
        # an out-of-process iframe is a target of its own in Chromium's DevTools protocol
        cdp = page.context.new_cdp_session(page)
        targets = cdp.send("Target.getTargets")["targetInfos"]
        frames = [t for t in targets if t["type"] == "iframe"]
        assert any(t["url"].startswith(f"http://localhost:{builder.port}/viser/")
                   for t in frames), targets
