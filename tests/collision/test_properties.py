"""Properties of the checks (hypothesis): moving the whole robot rigidly changes no
verdict or distance; the broad phase's bound never exceeds the exact distance."""

from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.collision import check_transforms, collision_model
from app.engine.pose import pose_batch
from app.engine.transforms import rotation_about_axis
from tests.collision.robots import every_kind


@cache
def robot():
    return every_kind(Path(tempfile.mkdtemp()))


angles = st.floats(-2.6, 2.6, allow_nan=False)
unit = st.floats(-1, 1, allow_nan=False)


@settings(max_examples=25, deadline=None)
@given(q=st.lists(angles, min_size=5, max_size=5), axis=st.tuples(unit, unit, unit),
       turn=st.floats(-3.1, 3.1), shift=st.tuples(unit, unit, unit))
def test_a_rigid_motion_of_the_whole_robot_changes_nothing(q, axis, turn, shift):
    a = robot()
    if np.linalg.norm(axis) < 1e-3:
        axis = (0.0, 0.0, 1.0)
    M = np.eye(4)
    M[:3, :3] = rotation_about_axis(np.array(axis) / np.linalg.norm(axis), turn)
    M[:3, 3] = shift
    T = pose_batch(a, np.array([q]))
    model = collision_model(a)
    here = check_transforms(model, T, exact=True)
    there = check_transforms(model, M @ T, exact=True)
    assert np.abs(here.distance - there.distance).max() < 1e-7
    assert np.array_equal(here.colliding[np.abs(here.distance) > 1e-6],
                          there.colliding[np.abs(here.distance) > 1e-6])
    fast = check_transforms(model, T)
    assert np.all(fast.distance <= here.distance + 1e-9)  # a bound, or exact
    assert abs(fast.closest_pair(0)[1] - here.distance.min()) < 1e-12
