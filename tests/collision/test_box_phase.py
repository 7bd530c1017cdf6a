"""The compiled broad phase (app.collision.broad) and the verdicts-only check: on the
every-kind robot (boxes, cylinders, spheres, capsules, a hull, line capsules), the
Panda's hulls and ANYmal's primitives (the pairs find_pairs proposes allowed, as
bench/collision.py does), at random poses (hypothesis), every geometry
separated pair's bound is at most its exact distance (coal's, every pair computed,
no filter) and every overlapping one's at most 0, so no colliding pair and no pair
within the margin is ever dropped; the
boxes part pairs the spheres could not; the verdicts equal the unfiltered check's."""

from __future__ import annotations

from functools import cache

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.collision import check, check_transforms, collision_model, find_pairs
from app.collision.broad import broad_phase
from app.collision.geometry import CollisionModel
from app.engine.pose import pose_batch
from app.formats.urdf import read_urdf
from tests.collision.robots import every_kind
from tests.formats.references import robots_dir, sample_values

ROBOTS = {"panda": "panda_description/urdf/panda.urdf",
          "anymal": "anymal_b_simple_description/robots/anymal.urdf"}


@cache
def robot(which: str, folder: str):
    if which == "every kind":
        from pathlib import Path
        return every_kind(Path(folder))
    a = read_urdf(robots_dir() / ROBOTS[which]).assembly
    return a.with_allowed_collisions([p.pair for p in find_pairs(a, 200)])  # as the bench


def bounds(model: CollisionModel, T, margin=0.0, boxes=True, tight=True):
    return broad_phase(model, T, margin, boxes, tight=tight)[0]


def exact_pairs(model: CollisionModel, T) -> np.ndarray:
    """(N, P) coal's signed distance of every geometry pair at every pose (no filter)."""
    W = T[:, model.owner] @ model.local
    out = np.empty((len(T), len(model.geom_a)))
    request = coal.DistanceRequest()
    for n in range(len(T)):
        for p, (a, b) in enumerate(zip(model.geom_a.tolist(), model.geom_b.tolist(),
                                       strict=True)):
            result = coal.DistanceResult()
            out[n, p] = coal.distance(
                model.geometries[a], coal.Transform3s(W[n, a, :3, :3], W[n, a, :3, 3]),
                model.geometries[b], coal.Transform3s(W[n, b, :3, :3], W[n, b, :3, 3]),
                request, result)
    return out


@pytest.mark.parametrize("which", ["every kind", "panda", "anymal"])
@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), margin=st.sampled_from([0.0, 0.01, 0.05]))
def test_the_broad_phase_never_drops_a_pair_it_must_keep(tmp_path_factory, which, seed,
                                                         margin):
    a = robot(which, str(tmp_path_factory.getbasetemp()))
    model = collision_model(a)
    q = sample_values(a, 12, seed)
    T = pose_batch(a, q)
    d = exact_pairs(model, T)
    for boxes, tight in ((False, True), (True, True), (True, False)):
        b = bounds(model, T, margin, boxes, tight)
        apart = d > 0  # coal's depth of a deep overlap is not a reference (a sphere deep
        # in a cylinder is measured to its side only), the verdict is
        assert np.all(b[apart] <= d[apart] + 1e-9)  # a lower bound, pair by pair
        assert np.all(b[d <= margin] <= margin)  # so every pair within the margin is kept
    # the unfiltered check's verdicts, and with a margin its exact pairs
    limb = np.minimum.reduceat(d, model.starts, axis=1)
    assert np.array_equal(check(a, q, closest=False).colliding, limb <= 0)
    found = check(a, q, margin=margin)
    assert np.array_equal(found.colliding, limb <= 0)
    assert np.allclose(found.distance[limb <= margin], limb[limb <= margin], atol=1e-9)
    assert np.all(found.exact[limb <= margin])


@pytest.mark.parametrize("which", ["every kind", "panda"])
def test_the_boxes_part_pairs_the_spheres_keep(tmp_path, which):
    a = robot(which, str(tmp_path))
    model = collision_model(a)
    T = pose_batch(a, sample_values(a, 60, 7))
    spheres, both = bounds(model, T, boxes=False), bounds(model, T)
    assert np.all(both >= spheres)
    assert np.sum((spheres <= 0) & (both > 0)) > 0  # pairs only the boxes part


@pytest.mark.parametrize("which", ["every kind", "panda", "anymal"])
def test_verdicts_only_equal_the_full_check(tmp_path, which):
    a = robot(which, str(tmp_path))
    q = sample_values(a, 150, 3)
    full = check(a, q, exact=True)
    hit = full.colliding.any(axis=1)
    assert hit.any() and not hit.all()
    for boxes in (True, False):
        bare = check(a, q, closest=False, boxes=boxes)
        assert np.array_equal(bare.colliding, full.colliding)
        apart = full.distance > 0  # (coal's depth of a deep overlap is no reference)
        assert np.all(bare.distance[apart] <= full.distance[apart] + 1e-9)  # a lower bound
        assert np.all(bare.distance[full.colliding] <= 0)
        assert not bare.exact.any()
        assert np.all(bare.closest[~hit] == -1)
        assert full.colliding[hit, bare.closest[hit]].all()  # a colliding pair
    assert check(a, q, boxes=False).closest.tolist() == check(a, q).closest.tolist()
    T = pose_batch(a, q)
    one = [check_transforms(collision_model(a), T[n], closest=False) for n in range(5)]
    assert [o.colliding[0].tolist() for o in one] == full.colliding[:5].tolist()
