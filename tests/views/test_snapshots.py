"""Every robot in robots/ rendered headless in two views, as PNG and SVG, against
golden files under tests/snapshots/ (refresh: ``--update-snapshots``)."""

import math

import pytest

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.views.projection import View
from app.views.render import render_png, render_svg
from tests.snapshots import check_snapshot, png_difference, svg_difference

ROBOTS = sorted(p.name.removesuffix(".json") for p in ROBOTS_DIR.glob("*.json"))
VIEWS = {
    "perspective": View(
        "perspective", distance=3.0, azimuth=math.radians(-35), elevation=math.radians(20)
    ),
    "front": View("front"),
}


def test_the_library_has_the_robots_the_brief_names():
    assert {"puma", "scara", "hexapod", "arm7", "gantry"} <= set(ROBOTS)


@pytest.mark.parametrize("view", sorted(VIEWS))
@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_snapshot(robot, view, request):
    update = request.config.getoption("--update-snapshots")
    assembly = load_assembly(ROBOTS_DIR / f"{robot}.json")
    options = dict(view=VIEWS[view], width=480, height=360)
    check_snapshot(f"{robot}-{view}.svg", render_svg(assembly, **options), update)
    check_snapshot(f"{robot}-{view}.png", render_png(assembly, **options), update)


def test_rendering_is_deterministic():
    a = load_assembly(ROBOTS_DIR / "puma.json")
    assert render_png(a, width=200, height=150) == render_png(a, width=200, height=150)
    assert render_svg(a) == render_svg(a)


def test_the_comparison_catches_a_moved_joint():
    """The tolerance is loose enough for rounding, tight enough for a 5° change."""
    a = load_assembly(ROBOTS_DIR / "puma.json")
    name = a.joint_names[1]
    b = a.with_values({name: a.limb(name).value + math.radians(5)})
    opts = dict(view=VIEWS["perspective"], width=480, height=360)
    assert svg_difference(render_svg(a, **opts), render_svg(b, **opts)) > 1
    mean, share = png_difference(render_png(a, **opts), render_png(b, **opts))
    assert share > 0.005 or mean > 1.5
