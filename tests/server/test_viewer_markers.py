"""The 3D view's world axes and points follow the robot's size (app.server.viewer
marker_scale): a 0.2 m robot is not hidden under 0.5 m axes and 2 cm balls; a robot of
0.5 m or more keeps the full size."""

from __future__ import annotations

import numpy as np
import pytest

from app.engine.files import ROBOTS_DIR
from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import pose
from app.formats import load_assembly
from app.server.state import EditSession
from app.server.viewer import MARKER_EXTENT, Viewer, marker_scale


def small_robot(height: float) -> Assembly:
    post = Shape.create("post", np.array([[0, 0, 0], [0, 0, height], [0.05 * height, 0, height]]),
                        [[0, 1], [1, 2]])
    return Assembly.create("small", {"post": post}, [
        Limb("base", "post"),
        Limb("arm", "post", "base", (1, 2), (0, 1), "revolute", 0.3, 0.0)])


def point_sizes(viewer: Viewer) -> list[float]:
    h = viewer.server.scene._handle_from_node_name
    return [h[n].point_size for n in h if n.endswith("/points")]


@pytest.mark.parametrize("height", [0.1, 0.2])
def test_a_small_robot_gets_small_axes_and_points(height):
    a = small_robot(height)
    viewer = Viewer(EditSession(a), port=0)
    try:
        axes = viewer.server.scene.world_axes
        extent = np.ptp(pose(a).points, axis=0).max()
        assert 0.99 * height < extent < 2.5 * height
        k = marker_scale(pose(a).points)
        assert k == pytest.approx(extent / MARKER_EXTENT)
        assert axes.axes_length == pytest.approx(0.5 * k)
        assert axes.axes_length <= extent + 1e-9  # the axes no longer dwarf the robot
        sizes = point_sizes(viewer)
        assert sizes and max(sizes) == pytest.approx(0.02 * k)
        viewer.session.commit(lambda _: load_assembly(ROBOTS_DIR / "puma.json"), history=False)
        assert axes.axes_length == pytest.approx(0.5)  # the Puma: full size again
        assert max(point_sizes(viewer)) == pytest.approx(0.02)
    finally:
        viewer.close()


def test_the_world_axes_origin_sphere_follows_the_robot_too():
    """viser sizes a frame's origin sphere (yellow, twice the axes' radius) once, when the
    frame is made: for a 0.2 m robot it stayed 5 cm across over 1 cm thin axes."""
    viewer = Viewer(EditSession(small_robot(0.2)), port=0)
    try:
        axes = viewer.server.scene.world_axes
        assert axes.origin_radius == pytest.approx(2 * axes.axes_radius)
        assert axes.origin_radius < 0.025 / 2  # under half the full size
        viewer.session.commit(lambda _: load_assembly(ROBOTS_DIR / "puma.json"), history=False)
        assert axes.origin_radius == pytest.approx(0.025)  # the Puma: full size again
    finally:
        viewer.close()
