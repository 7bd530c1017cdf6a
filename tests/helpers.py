"""Shared test helpers: one ``assert_close`` and random trees for hypothesis."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from app.engine.model import Assembly, Limb, Shape


def assert_close(actual, expected, *, atol: float = 1e-9, rtol: float = 0.0, what: str = ""):
    """Arrays equal within ``atol`` (float64 work: 1e-9 unless the test says otherwise)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what} shape {actual.shape} != {expected.shape}"
    np.testing.assert_allclose(actual, expected, atol=atol, rtol=rtol, err_msg=what)


coords = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def shapes(draw, min_points: int = 3, max_points: int = 5) -> Shape:
    n = draw(st.integers(min_points, max_points))
    pts = np.array(draw(st.lists(st.tuples(coords, coords, coords), min_size=n, max_size=n)))
    # keep hinge points well apart so the hinge direction is well defined
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(n)
    assume(d.min() > 0.05)
    lines = [[i, i + 1] for i in range(n - 1)]
    return Shape.create("s", pts, lines)


@st.composite
def assemblies(draw, max_limbs: int = 10, joints=("revolute", "prismatic", "fixed")) -> Assembly:
    """Random trees: every limb hangs on an earlier one, random hinges and values."""
    n = draw(st.integers(2, max_limbs))
    shape_list = [draw(shapes()) for _ in range(n)]
    limbs = [Limb(name="l0", shape="s0")]
    for i in range(1, n):
        parent = draw(st.integers(0, i - 1))
        pp = draw(st.permutations(range(len(shape_list[parent].points))))[:2]
        own = draw(st.permutations(range(len(shape_list[i].points))))[:2]
        joint = draw(st.sampled_from(joints))
        value = draw(st.floats(-3.0, 3.0))
        datum = draw(st.floats(-1.0, 1.0))
        limbs.append(Limb(f"l{i}", f"s{i}", f"l{parent}", tuple(pp), tuple(own), joint,
                          value, datum))
    return Assembly.create("random", {f"s{i}": s for i, s in enumerate(shape_list)}, limbs)


def joint_vectors(assembly: Assembly, n: int, seed: int = 0) -> np.ndarray:
    """(n, J) random joint values in [-pi, pi] (revolute) or [-1, 1] m (prismatic)."""
    rng = np.random.default_rng(seed)
    kinds = [assembly.limb(j).joint for j in assembly.joint_names]
    scale = np.array([np.pi if k == "revolute" else 1.0 for k in kinds])
    return rng.uniform(-1, 1, (n, len(kinds))) * scale
