"""Screenshots of the builder for the docs: docs/builder-1280x800.png and
docs/builder-1920x1080.png, taken in Debian's headless Chromium by Playwright.

    .venv/bin/python scripts/screenshots.py

The real server on free ports opens the Puma from the shipped library, with a
throwaway workspace (nothing is saved); the waist is selected in the limb tree, the
3D view is given a few seconds to draw (SwiftShader, no GPU).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ["ROBOT_BUILDER_WORKSPACE"] = tempfile.mkdtemp(prefix="robot-builder-shots-")

from playwright.sync_api import sync_playwright  # noqa: E402

from app.engine.files import ROBOTS_DIR  # noqa: E402
from app.formats import load_assembly  # noqa: E402
from app.server.run import Builder  # noqa: E402
from tests.server.test_browser import CHROMIUM_ARGS  # noqa: E402

SIZES = ((1280, 800), (1920, 1080))


def main() -> None:
    b = Builder(load_assembly(ROBOTS_DIR / "puma.json"), file="library/puma", port=0).start()
    try:
        with sync_playwright() as p:
            chromium = p.chromium.launch(executable_path="/usr/bin/chromium",
                                         args=CHROMIUM_ARGS)
            for width, height in SIZES:
                page = chromium.new_page(viewport={"width": width, "height": height})
                page.goto(b.url)
                page.wait_for_function("window.builder && window.builder.drawn.revision >= 0")
                page.get_by_test_id("limb-waist").click()
                page.wait_for_timeout(6000)  # viser's client loads and draws the scene
                # viser warns of software WebGL (no GPU here): close its notice
                notice = page.frame_locator("#viewer").locator("[class*=closeButton]")
                if notice.count():
                    notice.first.click()
                    page.wait_for_timeout(800)
                out = REPO / "docs" / f"builder-{width}x{height}.png"
                page.screenshot(path=str(out))
                print(f"wrote {out.relative_to(REPO)}")
                page.close()
            chromium.close()
    finally:
        b.stop()


if __name__ == "__main__":
    main()
