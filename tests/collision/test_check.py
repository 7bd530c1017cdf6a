"""Self-collision verdicts and distances against MuJoCo's ``mj_geomDistance`` on the
MJCF export of the same robot (docs/collision.md), at random poses away from grazing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.collision import check, check_transforms, collision_model
from app.engine.model import Assembly
from app.engine.pose import pose_batch
from app.formats.urdf import read_urdf
from tests.collision.references import mujoco_distances, mujoco_model
from tests.collision.robots import every_kind
from tests.formats.references import robots_dir, sample_values

#: Pairs closer than this to touching are grazing: their verdict is not compared.
GRAZE = 2e-3


def compare(a: Assembly, tmp_path: Path, n: int, seed: int, tol: float) -> tuple[int, int]:
    q = sample_values(a, n, seed)
    ours = check(a, q, exact=True)
    theirs = mujoco_distances(a, mujoco_model(a, tmp_path), q)
    clear = np.abs(theirs) > GRAZE
    assert clear.mean() > 0.8
    assert np.array_equal(ours.colliding[clear], (theirs <= 0)[clear])
    assert np.abs(ours.distance - theirs)[clear].max() < tol
    return int((theirs < -GRAZE).sum()), int((theirs > GRAZE).sum())


def test_every_primitive_kind_matches_mujoco(tmp_path):
    a = every_kind(tmp_path)
    kinds = set(collision_model(a).kinds)
    assert kinds == {"box", "cylinder", "sphere", "capsule", "file"}
    hits, misses = compare(a, tmp_path, 300, 1, 2e-4)
    assert hits > 20 and misses > 200  # both verdicts are exercised


@pytest.mark.parametrize("rel", ["panda_description/urdf/panda.urdf",
                                 "ur_description/urdf/ur5_robot.urdf",
                                 "anymal_b_simple_description/robots/anymal.urdf"])
def test_example_robot_data_matches_mujoco(tmp_path, rel):
    a = read_urdf(robots_dir() / rel).assembly
    _hits, misses = compare(a, tmp_path, 25, 2, 5e-4)
    assert misses > 0


def test_broad_phase_keeps_verdicts_and_the_closest_pair(tmp_path):
    a = every_kind(tmp_path)
    q = sample_values(a, 200, 4)
    full, fast = check(a, q, exact=True), check(a, q)
    assert np.array_equal(full.colliding, fast.colliding)
    assert np.array_equal(full.distance[fast.exact], fast.distance[fast.exact])
    assert np.all(fast.distance[~fast.exact] <= full.distance[~fast.exact] + 1e-12)  # a bound
    assert np.all(fast.distance[~fast.exact] > 0)
    best = full.distance.min(axis=1)
    assert np.allclose(fast.distance[np.arange(len(q)), fast.closest], best, atol=1e-12)
    assert 0 < fast.exact.mean() < 0.9  # the broad phase did leave pairs out
    margin = check(a, q, margin=0.05)
    assert np.all(margin.exact[full.distance < 0.05])


def test_one_pose_equals_its_row_of_a_batch_and_transforms_in(tmp_path):
    a = every_kind(tmp_path)
    q = sample_values(a, 5, 6)
    batch = check(a, q)
    def same(x: dict, y: dict) -> bool:  # the distances to rounding (a batch's sums)
        close = x["closest"]["distance"] == pytest.approx(y["closest"]["distance"], abs=1e-12)
        return close and {**x, "closest": x["closest"]["pair"]} == \
            {**y, "closest": y["closest"]["pair"]}

    for n in range(5):
        assert same(check(a, q[n]).summary(0), batch.summary(n))
    T = pose_batch(a, q)  # (composed by numpy; check's own by app.collision.compose)
    again = check_transforms(collision_model(a), T)
    np.testing.assert_allclose(again.distance, batch.distance, rtol=0, atol=1e-12)
    assert np.array_equal(again.colliding, batch.colliding)
    assert same(check_transforms(collision_model(a), T[0]).summary(0), batch.summary(0))


def test_allowed_pairs_are_never_checked(tmp_path):
    a = every_kind(tmp_path, allowed_collisions=[["base", "ball"]])
    names = collision_model(a).pair_names
    assert ("base", "ball") not in names and ("base", "cyl") not in names  # limb/parent
    assert ("base", "cap") in names
    b = every_kind(tmp_path)
    assert ("base", "ball") in collision_model(b).pair_names
    assert len(collision_model(b).pairs) == len(names) + 1


def test_never_colliding_part_has_no_pairs(tmp_path):
    a = every_kind(tmp_path)
    shapes = dict(a.shapes)
    from app.engine.model import Shape
    s = shapes["cap"]
    shapes["cap"] = Shape.create("cap", s.points, s.lines, collision=[])
    b = a.with_shapes(shapes)
    assert "cap" not in collision_model(b).colliding_limbs
    assert all("cap" not in p for p in collision_model(b).pair_names)


def test_a_batch_cut_in_chunks_gives_the_same_answer(tmp_path, monkeypatch):
    import sys

    checking = sys.modules["app.collision.check"]  # the package's `check` is the function
    a = every_kind(tmp_path)
    q = sample_values(a, 40, 12)
    whole = check(a, q)
    monkeypatch.setattr(checking, "CHUNK_PAIRS", len(collision_model(a).geom_a) * 7)
    cut = check(a, q)
    for f in ("distance", "exact", "colliding", "closest"):
        assert np.array_equal(getattr(whole, f), getattr(cut, f))
