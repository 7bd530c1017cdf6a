"""The workspace cloud against a planar arm worked by hand."""

import itertools
import math

import numpy as np
import pytest

from app.engine.errors import ModelError
from app.kinematics.chain import FORMAT, chain_from_dict
from app.kinematics.workspace import colours, workspace_points

L1, L2 = 0.7, 0.4


def arm():
    return chain_from_dict(
        {
            "format": FORMAT,
            "convention": "ets",
            "transforms": [{"rz": "q1"}, {"tx": L1}, {"rz": "q2"}, {"tx": L2}],
            "limits": {"q1": [-1.0, 2.0], "q2": [0.2, 2.5]},
        }
    )


def test_planar_arm_cloud_and_its_manipulability():
    ws = workspace_points(arm(), 3000, position_only=True, rng=1)
    q1, q2 = ws.q[:, 0], ws.q[:, 1]
    assert np.all((q1 >= -1.0) & (q1 <= 2.0) & (q2 >= 0.2) & (q2 <= 2.5))
    x = L1 * np.cos(q1) + L2 * np.cos(q1 + q2)
    y = L1 * np.sin(q1) + L2 * np.sin(q1 + q2)
    assert np.allclose(ws.points, np.stack([x, y, np.zeros_like(x)], -1), atol=1e-12)
    assert np.allclose(ws.manipulability, L1 * L2 * np.abs(np.sin(q2)), atol=1e-12)
    r = np.linalg.norm(ws.points, axis=1)  # law of cosines: r^2 = l1^2 + l2^2 + 2 l1 l2 cos q2
    assert np.allclose(r**2, L1**2 + L2**2 + 2 * L1 * L2 * np.cos(q2), atol=1e-12)


def test_progress_is_reported_per_batch():
    seen = []
    workspace_points(arm(), 10000, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (10000, 10000) and len(seen) == math.ceil(10000 / 4096)
    assert all(a < b for (a, _), (b, _) in itertools.pairwise(seen))


def test_colour_ramp_runs_from_dark_blue_to_yellow():
    c = colours(np.array([0.0, 0.5, 1.0]))
    assert tuple(c[0]) == (68, 1, 84) and tuple(c[-1]) == (253, 231, 37)
    assert tuple(colours(np.array([2.0, 2.0]))[0]) == (68, 1, 84)  # one value: the low end


@pytest.mark.parametrize("samples", [0, -5, 2.5, True, 10**9])
def test_bad_sample_counts_are_refused(samples):
    with pytest.raises(ModelError, match="samples must be a whole number"):
        workspace_points(arm(), samples)
