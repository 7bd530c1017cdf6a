"""Reach maps (app.kinematics.reach, reach_run) against independent references:
the Robotics Toolbox's forward kinematics and ik_LM, FK sampling, and the
closed form of a planar arm's reachability index; the reach sphere as a
bound; the orientations; resuming an interrupted job."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spatialmath import SE3

from app.engine.errors import ModelError
from app.kinematics.chain import chain_to_assembly
from app.kinematics.ik import random_q
from app.kinematics.jacobian import Tool, kinematics
from app.kinematics.reach import (
    make_grid,
    map_voxels,
    reach_sphere,
    sphere_orientations,
    within_reach,
)
from app.kinematics.reach_run import MapJob, chunk_folder, load_map, run_map
from tests.kinematics.reach_chains import (
    ARM3,
    ARM3_LIMITS,
    ARM6,
    ARM6_LIMITS,
    chain,
    toolbox_robot,
)


@pytest.fixture(scope="module")
def arm3_map():
    kin = kinematics(chain(ARM3, ARM3_LIMITS))
    grid = make_grid(0.1, (-1.1, -1.1, -0.8), (1.1, 1.1, 1.4))
    coords = within_reach(grid, reach_sphere(kin))
    return kin, grid, coords, map_voxels(kin, grid, coords)


def test_reach_sphere_bounds_every_configuration():
    for steps, limits in ((ARM3, ARM3_LIMITS), (ARM6, ARM6_LIMITS)):
        kin = kinematics(chain(steps, limits))
        s = reach_sphere(kin)
        p = kin.forward(random_q(kin, 20000, np.random.default_rng(3)))[:, 0, :3, 3]
        d = np.linalg.norm(p - s.centre, axis=1)
        assert d.max() <= s.radius + 1e-12
        assert d.max() > 0.97 * s.radius  # a bound, but not a loose one (links stretch out)


def test_reach_sphere_of_a_slide_adds_its_travel():
    kin = kinematics(chain([{"rz": "q1"}, {"tx": "q2"}, {"tx": 0.2}], {"q2": [-0.1, 0.5]}))
    s = reach_sphere(kin)
    assert s.radius == pytest.approx(0.7)
    free = kinematics(chain([{"rz": "q1"}, {"tx": "q2"}]))
    with pytest.raises(ModelError, match="prismatic joint without limits"):
        reach_sphere(free)


def test_claimed_voxels_are_reached_by_the_toolbox_forward_kinematics(arm3_map):
    _, grid, coords, vm = arm3_map
    robot = toolbox_robot(ARM3, ARM3_LIMITS)
    hit = vm.index > 0
    assert 0.2 < hit.mean() < 0.9  # some reached, some not: the test can fail both ways
    centres = grid.centres(coords)[hit]
    reached = np.asarray(robot.ets().fkine(vm.q[hit]).A)[:, :3, 3]
    assert np.abs(reached - centres).max() < 1e-6  # precision 1: no voxel claimed unreached
    lim = np.array([ARM3_LIMITS[n] for n in ("q1", "q2", "q3")])
    assert np.all((vm.q[hit] >= lim[:, 0] - 1e-12) & (vm.q[hit] <= lim[:, 1] + 1e-12))
    assert np.all(np.isnan(vm.q[~hit])) and np.all(vm.manipulability[~hit] == 0)


def test_recall_against_the_toolbox_ik(arm3_map):
    _, grid, coords, vm = arm3_map
    robot = toolbox_robot(ARM3, ARM3_LIMITS).ets()
    np.random.seed(5)  # the toolbox draws its random starts from numpy's global state
    rows = np.random.default_rng(5).choice(len(coords), 250, replace=False)
    found = []
    for c in grid.centres(coords[rows]):
        sol = robot.ik_LM(SE3(*c).A, ilimit=60, slimit=80, tol=1e-14, mask=[1, 1, 1, 0, 0, 0],
                          joint_limits=True)
        found.append(bool(sol.success) and np.linalg.norm(robot.fkine(sol.q).A[:3, 3] - c) < 1e-6)
    found = np.array(found)
    assert found.sum() > 40
    ours = vm.index[rows] > 0
    assert ours[found].mean() >= 0.97  # recall against the toolbox
    # what we reach and the toolbox does not is checked by FK above; it should be rare
    assert (ours & ~found).sum() <= 0.05 * found.sum()


def test_recall_against_fk_sampling(arm3_map):
    """Voxels wholly inside the sampled cloud (a sample in the voxel and in all
    26 around it) have their centre reached."""
    kin, grid, coords, vm = arm3_map
    p = kin.forward(random_q(kin, 400_000, np.random.default_rng(7)))[:, 0, :3, 3]
    cell = np.round((p - grid.origin) / grid.voxel).astype(int)
    occupied = np.zeros(np.array(grid.shape) + 2, dtype=bool)
    inside = np.all((cell >= 0) & (cell < grid.shape), axis=1)
    occupied[tuple((cell[inside] + 1).T)] = True
    solid = np.ones_like(occupied)
    for d in np.ndindex(3, 3, 3):
        solid[1:-1, 1:-1, 1:-1] &= occupied[d[0] : d[0] + grid.shape[0],
                                            d[1] : d[1] + grid.shape[1],
                                            d[2] : d[2] + grid.shape[2]]
    solid = solid[1:-1, 1:-1, 1:-1]
    interior = solid[tuple(coords.T)]
    assert interior.sum() > 200
    assert (vm.index[interior] > 0).mean() >= 0.99
    # and what the map reaches, sampling comes near: a claimed voxel has samples in or next to it
    near = np.zeros(grid.shape, dtype=bool)
    occ = occupied[1:-1, 1:-1, 1:-1]
    for d in np.ndindex(3, 3, 3):
        shifted = np.zeros(np.array(grid.shape) + 2, dtype=bool)
        shifted[d[0] : d[0] + grid.shape[0], d[1] : d[1] + grid.shape[1],
                d[2] : d[2] + grid.shape[2]] = occ
        near |= shifted[1:-1, 1:-1, 1:-1]
    assert near[tuple(coords[vm.index > 0].T)].all()


def test_planar_arm_index_against_its_closed_form():
    """A planar 3R arm (unlimited joints), orientations turned about z: the tool can
    take turn phi at p exactly when its wrist p - l3·(cos phi, sin phi) is in the
    annulus |l1 - l2| <= r <= l1 + l2."""
    l1, l2, l3 = 0.5, 0.35, 0.2
    steps = [{"rz": "q1"}, {"tx": l1}, {"rz": "q2"}, {"tx": l2}, {"rz": "q3"}, {"tx": l3}]
    kin = kinematics(chain(steps))
    M = 24
    phi = 2 * np.pi * np.arange(M) / M
    c, s = np.cos(phi), np.sin(phi)
    R = np.zeros((M, 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
    grid = make_grid(0.05, (-1.1, -1.1, -0.01), (1.1, 1.1, 0.01))
    assert grid.shape[2] == 1
    coords = within_reach(grid, reach_sphere(kin))
    vm = map_voxels(kin, grid, coords, R)
    p = grid.centres(coords)[:, None, :2]
    wrist = np.linalg.norm(p - l3 * np.stack([c, s], -1)[None], axis=-1)  # (n, M)
    margin = np.minimum(np.abs(wrist - (l1 - l2)), np.abs(wrist - (l1 + l2)))
    inside = (wrist >= l1 - l2) & (wrist <= l1 + l2)
    sure, unsure = inside & (margin > 1e-6), margin <= 1e-6
    low, high = sure.sum(axis=1) / M, (sure | unsure).sum(axis=1) / M
    assert 0.1 < (vm.index == 1).mean() < 0.9  # some voxels take every turn, others some
    assert np.all(vm.index >= low - 1e-12) and np.all(vm.index <= high + 1e-12)
    assert (vm.manipulability[vm.index > 0] > 0).all()


def test_orientation_map_against_the_toolbox():
    """A 6-axis arm's index over 8 orientations: every (voxel, orientation) the
    toolbox's ik_LM solves, the map counts (recall), within one miss a voxel."""
    steps, limits = ARM6, ARM6_LIMITS
    kin = kinematics(chain(steps, limits))
    grid = make_grid(0.2, (-0.9, -0.9, -0.5), (0.9, 0.9, 1.1))
    coords = within_reach(grid, reach_sphere(kin))
    R = sphere_orientations(8)
    vm = map_voxels(kin, grid, coords, R)
    robot = toolbox_robot(steps, limits).ets()
    np.random.seed(2)
    rows = np.random.default_rng(2).choice(len(coords), 25, replace=False)
    counts = []
    for c in grid.centres(coords[rows]):
        n = 0
        for Rk in R:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = Rk, c
            sol = robot.ik_LM(T, ilimit=60, slimit=40, tol=1e-14, joint_limits=True)
            n += bool(sol.success) and np.abs(robot.fkine(sol.q).A - T).max() < 1e-6
        counts.append(n / len(R))
    counts = np.array(counts)
    assert (counts > 0).sum() >= 10
    assert np.all(vm.index[rows] >= counts - 1 / len(R) - 1e-12)
    assert np.mean(vm.index[rows] >= counts - 1e-12) >= 0.9


def test_sphere_orientations_are_rotations_spread_evenly():
    R = sphere_orientations(50)
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1)
    z = R[:, :, 2]
    assert np.linalg.norm(z.mean(axis=0)) < 0.02  # spread over the whole sphere
    cos = np.clip(z @ z.T - 2 * np.eye(50), -1, 1)
    nearest = np.degrees(np.arccos(cos.max(axis=1)))
    assert nearest.min() > 20 and nearest.max() < 35  # evenly: about 4 pi / 50 sr each
    assert np.array_equal(R, sphere_orientations(50))
    with pytest.raises(ModelError, match="number of orientations"):
        sphere_orientations(0)


def test_an_assembly_tool_maps_like_its_chain():
    c = chain(ARM3, ARM3_LIMITS)
    a = chain_to_assembly(c)
    kin_a = kinematics(a, Tool())
    kin_c = kinematics(c)
    assert reach_sphere(kin_a).radius == pytest.approx(reach_sphere(kin_c).radius)
    grid = make_grid(0.2, (-1, -1, -0.7), (1, 1, 1.3))
    coords = within_reach(grid, reach_sphere(kin_c))
    assert np.array_equal(map_voxels(kin_a, grid, coords).index > 0,
                          map_voxels(kin_c, grid, coords).index > 0)


def test_a_tool_on_no_joint_has_no_reach():
    a = chain_to_assembly(chain(ARM3, ARM3_LIMITS))
    with pytest.raises(ModelError, match="no movable joint"):
        reach_sphere(kinematics(a, Tool(a.limbs[0].name)))


class Stop(Exception):
    pass


def test_an_interrupted_job_resumes_from_its_chunks(tmp_path):
    job = MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=300)
    assert job.chunks >= 4
    seen = []

    def stop_after_two(done, total):
        seen.append(done)
        if done >= 2 * 300:
            raise KeyboardInterrupt

    out = tmp_path / "m.npz"
    with pytest.raises(KeyboardInterrupt):
        run_map(job, out, progress=stop_after_two)
    folder = chunk_folder(out, job)
    assert sorted(p.name for p in folder.iterdir()) == ["chunk-000000.npz", "chunk-000001.npz"]
    assert not out.exists()
    again = []
    rerun = MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=300)
    assert rerun.key == job.key
    run_map(rerun, out, progress=lambda d, t: again.append(d))
    assert again[0] == 600 and len(again) == job.chunks - 2 + 1  # only the rest was solved
    assert not folder.exists()
    whole = tmp_path / "whole.npz"
    run_map(MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=300), whole)
    assert out.read_bytes() == whole.read_bytes()
    m = load_map(out)
    assert m.settings["voxel"] == 0.15 and m.centers.shape == (len(m.index), 3)


def test_other_settings_or_robots_do_not_share_chunks():
    base = MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=300)
    limits = dict(ARM3_LIMITS, q3=[-2.0, 2.0])
    assert base.key != MapJob(chain(ARM3, limits), voxel=0.15, chunk=300).key
    assert base.key != MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=200).key
    assert base.key != MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, chunk=300, seed=1).key
    assert base.key != MapJob(chain(ARM3, ARM3_LIMITS), voxel=0.15, orientations=4).key


def test_a_broken_map_file_is_refused(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ModelError, match="is not a reach map"):
        load_map(bad)
    with pytest.raises(ModelError, match="no such map file"):
        load_map(tmp_path / "none.npz")


_STEP = st.sampled_from(["rx", "ry", "rz", "tx", "ty", "tz"])


@st.composite
def random_chain(draw):
    """Random chains of 1-6 joints (turns and slides with limits) between random offsets."""
    steps, limits = [], {}
    for j in range(draw(st.integers(1, 6))):
        for _ in range(draw(st.integers(0, 2))):
            axis = draw(st.sampled_from(["tx", "ty", "tz"]))
            steps.append({axis: draw(st.floats(-0.5, 0.5))})
            steps.append({draw(st.sampled_from(["rx", "ry", "rz"])): draw(st.floats(-3, 3))})
        kind = draw(_STEP)
        name = f"q{j + 1}"
        steps.append({kind: name})
        if kind[0] == "t":
            lo = draw(st.floats(-0.4, 0.3))
            limits[name] = [lo, lo + draw(st.floats(0.01, 0.4))]
    steps.append({"tx": draw(st.floats(-0.3, 0.3))})
    return chain(steps, limits)


@settings(max_examples=60, deadline=None)
@given(random_chain(), st.integers(0, 2**32 - 1))
def test_no_configuration_leaves_the_reach_sphere(c, seed):
    kin = kinematics(c)
    s = reach_sphere(kin)
    q = random_q(kin, 2000, np.random.default_rng(seed))
    q[:, kin.prismatic] = np.where(  # the slides' ends, where the bound is tightest
        np.random.default_rng(seed).random((2000, int(kin.prismatic.sum()))) < 0.5,
        kin.limits[kin.prismatic, 0], kin.limits[kin.prismatic, 1])
    p = kin.forward(q)[:, 0, :3, 3]
    assert np.linalg.norm(p - s.centre, axis=1).max() <= s.radius + 1e-9
