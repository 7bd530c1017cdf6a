"""Fit's camera distance (app.server.viewer fit_distance, Viewer.fit_camera): the robot's
bounding sphere, 15 % bigger, just fits the narrower of the camera's vertical and
horizontal fields of view, for a 3 cm robot as for the Puma (no floor at 0.1 m)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import pose
from app.server.state import EditSession
from app.server.viewer import FIT_MARGIN, MIN_FIT_RADIUS, Viewer, fit_distance


@given(st.floats(0.01, 100.0), st.floats(math.radians(10), math.radians(120)),
       st.floats(0.2, 5.0))
def test_the_sphere_just_fits_the_narrower_field_of_view(radius, fov, aspect):
    d = fit_distance(radius, fov, aspect)
    # the cone from the eye tangent to the sphere, against the two half-angles
    cone = math.asin(FIT_MARGIN * radius / d)
    horizontal = math.atan(math.tan(fov / 2) * aspect)
    assert cone == pytest.approx(min(fov / 2, horizontal), rel=1e-9)


def test_a_point_gets_the_smallest_sphere():
    assert fit_distance(0.0, math.radians(75), 1.0) == fit_distance(MIN_FIT_RADIUS,
                                                                   math.radians(75), 1.0)


def post(height: float) -> Assembly:
    shape = Shape.create("post", np.array([[0, 0, 0], [0, 0, height], [0.5 * height, 0, height]]),
                         [[0, 1], [1, 2]])
    return Assembly.create("post", {"post": shape}, [Limb("base", "post")])


@pytest.mark.parametrize("height", [0.03, 0.2, 2.0])
def test_the_initial_camera_frames_a_robot_of_any_size(height):
    a = post(height)
    viewer = Viewer(EditSession(a), port=0)
    try:
        look_at, eye = viewer.fit_camera()
        points = pose(a).points
        lo, hi = points.min(axis=0), points.max(axis=0)
        assert np.allclose(look_at, (lo + hi) / 2)
        radius = np.linalg.norm(hi - lo) / 2
        fov = viewer.server.initial_camera.fov
        distance = np.linalg.norm(eye - look_at)
        assert distance == pytest.approx(FIT_MARGIN * radius / math.sin(fov / 2))
        assert distance / height == pytest.approx(
            FIT_MARGIN * math.hypot(1, 0.5) / 2 / math.sin(fov / 2))  # in proportion
        assert np.allclose(viewer.server.initial_camera.position, eye)
    finally:
        viewer.close()
