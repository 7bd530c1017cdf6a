"""Fixtures of the server tests: the API tests' temporary library (``folders``), the
import tests' client over a library of tests/data/arm.json (``import_api``), and the
browser tests' Chromium (``browser``, one per module) and fresh tab on the module's
``builder`` (``page``; each browser test module defines its own ``builder``, most with
tests.server.browser.running_builder)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest
from fastapi.testclient import TestClient

from app.formats import load_assembly
from app.server.main import create_app
from app.server.state import EditSession

DATA = Path(__file__).parents[1] / "data"
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def folders(tmp_path):
    """A library (robots/ with tests/data/arm.json and the Puma's chain file, parts/ with
    one part) and a workspace not yet made, under ``tmp_path``."""
    robots, parts = tmp_path / "robots", tmp_path / "parts"
    robots.mkdir()
    parts.mkdir()
    shutil.copy(DATA / "arm.json", robots / "arm.json")
    (parts / "tri.json").write_text(
        json.dumps({"points": [[0, 0, 0], [0, 0.1, 0], [0.3, 0, 0]], "lines": [[0, 1], [0, 2]]})
    )
    shutil.copy(REPO / "robots" / "puma560.chain.json", robots / "puma560.chain.json")
    workspace = tmp_path / "workspace"
    return SimpleNamespace(robots=robots, parts=parts, workspace=workspace,
                           ws_robots=workspace / "robots", ws_parts=workspace / "parts")


@pytest.fixture
def import_api(tmp_path):
    """A TestClient on a builder editing tests/data/arm.json (opened as library/arm from a
    library of it alone, no parts) with its ``session``, ``workspace`` and ``shipped``
    (robots, parts) folders."""
    robots, parts = tmp_path / "robots", tmp_path / "parts"
    robots.mkdir()
    parts.mkdir()
    shutil.copy(DATA / "arm.json", robots / "arm.json")
    session = EditSession(load_assembly(robots / "arm.json"), file="library/arm")
    app = create_app(session, robots=robots, parts=parts, workspace=tmp_path / "workspace")
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        client.workspace = tmp_path / "workspace"
        client.shipped = (robots, parts)
        yield client


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright  # only the browser tests load it

    from tests.server.browser import CHROMIUM_ARGS

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture
def page(builder, browser):
    """A fresh tab on the arm robot (opened anew, so every test starts from the file)."""
    from tests.server.browser import fresh_tab

    with fresh_tab(builder, browser, "arm", size=(1500, 900), accept_downloads=True) as tab:
        yield tab
