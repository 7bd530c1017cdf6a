"""The collision check's compiled composition (app.collision.compose) against the
engine's numpy one (app.engine.pose.compose_tree, which pinocchio and yourdfpy check):
the same world transforms, to 1e-12, for every shipped robot (chains and the hexapod's
legs), a gripper with a mimic finger, example-robot-data's Panda and ANYmal, at random
joint values; and the checks' verdicts with either, the same."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.collision import check, check_transforms, collision_model
from app.collision.compose import compose_compiled
from app.engine.files import ROBOTS_DIR
from app.engine.pose import iter_pose_batch, pose_batch
from app.formats import load_assembly
from app.formats.urdf import read_urdf
from tests.engine.examples import gripper
from tests.formats.references import robots_dir, sample_values

ROBOTS = {p.stem: load_assembly(p) for p in sorted(ROBOTS_DIR.glob("*.json"))}
ROBOTS["gripper (mimic)"] = gripper()
ROBOTS["gripper (prismatic)"] = gripper(joint="prismatic")
for name, rel in (("panda", "panda_description/urdf/panda.urdf"),
                  ("anymal", "anymal_b_simple_description/robots/anymal.urdf")):
    ROBOTS[name] = read_urdf(robots_dir() / rel).assembly


def compiled_batch(assembly, q):
    return np.concatenate([T for _, T in iter_pose_batch(assembly, q,
                                                          compose=compose_compiled)])


@pytest.mark.parametrize("name", sorted(ROBOTS))
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 40))
def test_the_compiled_composition_is_the_engine_s(name, seed, n):
    a = ROBOTS[name]
    q = sample_values(a, n, seed)
    np.testing.assert_allclose(compiled_batch(a, q), pose_batch(a, q), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "anymal", "hexapod"])
def test_the_verdicts_are_those_of_the_numpy_poses(name):
    a = ROBOTS[name]
    q = sample_values(a, 60, 7)
    found = check(a, q, closest=False)
    one_by_one = [check(a, qn[None], closest=False).colliding[0] for qn in q]
    np.testing.assert_array_equal(found.colliding, np.array(one_by_one))
    # and against poses composed by the engine's numpy way, pose by pose
    model = collision_model(a)
    numpy_verdicts = [check_transforms(model, T, closest=False).colliding[0]
                      for T in pose_batch(a, q)]
    np.testing.assert_array_equal(found.colliding, np.array(numpy_verdicts))
