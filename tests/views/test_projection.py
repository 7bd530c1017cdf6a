"""Projections against the book's formulas, worked by hand."""

import numpy as np
import pytest

from app.engine.errors import ModelError
from app.views.projection import View, project
from tests.helpers import assert_close

P = np.array([[1.0, 2.0, 3.0], [-0.5, 0.0, 0.25], [0.0, -6.0, 1.0]])


def test_orthographic_views():
    assert_close(project(P, View("front"))[0], P[:, [0, 2]])
    assert_close(project(P, View("side"))[0], P[:, [1, 2]])
    assert_close(project(P, View("top"))[0], P[:, [0, 1]])


def test_perspective_is_the_books_formula_and_hides_what_is_behind_the_eye():
    xy, visible = project(P, View("perspective", distance=5))
    assert visible.tolist() == [True, True, False]  # y + r = -1 for the last point
    assert_close(xy[0], [1 / 7, 3 / 7])
    assert_close(xy[1], [-0.5 / 5, 0.25 / 5])
    assert np.isnan(xy[2]).all()


def test_a_point_on_the_eye_plane_is_not_drawn():
    assert not project([[0, -5, 0]], View("perspective", distance=5))[1][0]


def test_turning_the_view():
    # azimuth 90°: Rz turns +x onto +y, which the front view does not show
    xy, _ = project([[1, 0, 0]], View("front", azimuth=np.pi / 2))
    assert_close(xy[0], [0, 0], atol=1e-15)
    # elevation 90°: Rx turns +z onto -y (towards the eye): seen from above
    xy, _ = project([[0, 1, 0]], View("front", elevation=np.pi / 2))
    assert_close(xy[0], [0, 1], atol=1e-15)


def test_bad_views():
    with pytest.raises(ModelError, match="view must be one of"):
        View("isometric")
    with pytest.raises(ModelError, match="distance must be positive"):
        View("perspective", distance=0)
    with pytest.raises(ModelError, match="azimuth must be a finite"):
        View("front", azimuth=float("nan"))
