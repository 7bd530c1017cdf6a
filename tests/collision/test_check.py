"""Self-collision verdicts and distances against MuJoCo's ``mj_geomDistance`` on the
MJCF export of the same robot (docs/collision.md), at random poses away from grazing."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.collision import check, check_transforms, collision_model
from app.engine.model import Assembly
from app.engine.pose import pose_batch
from app.formats.mjcf import joint_name, mjcf_string
from app.formats.urdf import read_urdf
from tests.collision.robots import every_kind
from tests.formats.references import robots_dir, sample_values

#: Pairs closer than this to touching are grazing: their verdict is not compared.
GRAZE = 2e-3


def mujoco_model(a: Assembly, folder: Path) -> mujoco.MjModel:
    text, files = mjcf_string(a, mesh_dir="m")
    for rel, data in files.items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_bytes(data)
    (folder / "robot.xml").write_text(text)
    return mujoco.MjModel.from_xml_path(str(folder / "robot.xml"))


def mujoco_distances(a: Assembly, model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """(N, K) the signed distance of each checked pair (min over the bodies' colliding
    geoms) from mj_geomDistance."""
    data = mujoco.MjData(model)
    pairs = collision_model(a).pairs
    body = {i: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, lb.name)
            for i, lb in enumerate(a.limbs)}
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    geoms = {i: np.flatnonzero((model.geom_bodyid == b) & collides) for i, b in body.items()}
    out = np.empty((len(q), len(pairs)))
    for n, qn in enumerate(q):
        b = a.with_joint_vector(qn)
        for i, lb in enumerate(b.limbs):
            if lb.moves:
                j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint_name(b, i))
                data.qpos[model.jnt_qposadr[j]] = lb.value
        mujoco.mj_kinematics(model, data)
        for k, (i, j) in enumerate(pairs):
            out[n, k] = min(mujoco.mj_geomDistance(model, data, int(g), int(h), 10.0, None)
                            for g in geoms[i] for h in geoms[j])
    return out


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
    for n in range(5):
        one = check(a, q[n])
        assert one.summary(0) == batch.summary(n)
    T = pose_batch(a, q)
    again = check_transforms(collision_model(a), T)
    assert np.array_equal(again.distance, batch.distance)
    assert check_transforms(collision_model(a), T[0]).summary(0) == batch.summary(0)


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
