"""Joint torques, mass matrix and gravity torques against pinocchio (RNEA, CRBA, on the
URDF export and on the original file) and MuJoCo (mj_inverse on the MJCF export), on
our own robots and on example-robot-data's, to 1e-9; the compiled kernels against the
numpy reference."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.dynamics import compiled, reference
from app.dynamics.torques import gravity_torques, joint_torques, mass_matrix, massless_limbs
from app.dynamics.tree import merged, tree_of
from app.engine.errors import ModelError
from app.engine.inertia import Inertial, inertia_six
from app.engine.model import Shape
from app.formats.urdf import read_urdf
from app.formats.urdf_export import assembly_to_urdf, urdf_joint_names
from tests.dynamics.references import bare, mujoco_dynamics, pinocchio_dynamics
from tests.dynamics.robots import massless_link, walker
from tests.formats.references import robots_dir, sample_values
from tests.helpers import assemblies, assert_close

GRAVITY = (0.3, -0.2, -9.81)
REAL = ["ur_description/urdf/ur5_robot.urdf", "panda_description/urdf/panda.urdf",
        "solo_description/robots/solo12.urdf", "baxter_description/urdf/baxter.urdf"]


def states(assembly, n=6, seed=0):
    rng = np.random.default_rng(seed)
    q = sample_values(assembly, n, seed)
    J = q.shape[1]
    return q, rng.uniform(-2, 2, (n, J)), rng.uniform(-3, 3, (n, J))


def ours(assembly, q, qd, qdd, gravity=GRAVITY, payload=True):
    return (joint_torques(assembly, q, qd, qdd, gravity=gravity, payload=payload),
            mass_matrix(assembly, q, payload=payload),
            gravity_torques(assembly, q, gravity=gravity, payload=payload))


@pytest.mark.parametrize("payload", [True, False])
def test_walker_against_pinocchio_on_the_urdf_export(payload):
    a = walker()
    model = pin.buildModelFromXML(assembly_to_urdf(a))
    q, qd, qdd = states(a)
    want = pinocchio_dynamics(model, a, tree_of(a, payload=payload), urdf_joint_names(a),
                              q, qd, qdd, GRAVITY, payload=payload)
    for got, ref, what in zip(ours(a, q, qd, qdd, payload=payload), want,
                              ("tau", "M", "g"), strict=True):
        assert_close(got, ref, atol=1e-9, what=what)
    assert np.abs(want[0]).max() > 1.0  # the figures are not trivially zero


def test_walker_against_mujoco_on_the_mjcf_export():
    a = walker(payload=False)
    q, qd, qdd = states(a, seed=3)
    want = mujoco_dynamics(a.with_gravity(GRAVITY), tree_of(a), q, qd, qdd)
    for got, ref, what in zip(ours(a, q, qd, qdd), want, ("tau", "M", "g"), strict=True):
        assert_close(got, ref, atol=1e-9, what=what)


def test_a_payload_is_a_point_mass_on_its_limb():
    with_, without = walker(), walker(payload=False)
    q = sample_values(with_, 4, 7)
    g = gravity_torques(with_, q) - gravity_torques(without, q)
    # only the joints that carry the wrist (mast, wrist and its parents) feel it
    names = with_.joint_names
    for leg in ("hip_l", "knee_l", "hip_r", "knee_r", "finger_a"):
        assert_close(g[:, names.index(leg)], np.zeros(len(q)), atol=1e-12)
    assert np.abs(g[:, names.index("mast")]).min() > 1.0


@pytest.mark.parametrize("path", REAL)
def test_real_robots_against_pinocchio_on_the_original_file(path):
    """Reads the original URDF's inertials (origin rpy turned) as pinocchio does; the
    inertials the import refused (with a warning) are taken out of the original too."""
    file = robots_dir() / path
    imported = read_urdf(file)
    a = imported.assembly
    dropped = {w.split("'")[1] for w in imported.warnings if "without its mass" in w}
    root = ET.parse(file).getroot()
    for link in root.findall("link"):
        if link.get("name") in dropped:
            link.remove(link.find("inertial"))
    model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    names = {lb.name: lb.joint_name for lb in a.limbs if lb.moves}
    q, qd, qdd = states(a, n=4, seed=1)
    want = pinocchio_dynamics(model, a, tree_of(a), names, q, qd, qdd, GRAVITY)
    for got, ref, what in zip(ours(a, q, qd, qdd), want, ("tau", "M", "g"), strict=True):
        assert_close(got, ref, atol=1e-9, what=f"{path} {what}")
    assert np.abs(want[2]).max() > 0.1


@pytest.mark.parametrize("path", REAL[:3])
def test_real_robots_against_mujoco_and_their_own_export(path):
    a = read_urdf(robots_dir() / path).assembly
    q, qd, qdd = states(a, n=3, seed=2)
    got = ours(a, q, qd, qdd, gravity=None)
    for ref, what in zip(mujoco_dynamics(bare(a), tree_of(a), q, qd, qdd), ("tau", "M", "g"),
                         strict=True):
        assert_close(got[("tau", "M", "g").index(what)], ref, atol=1e-9, what=f"mujoco {what}")
    model = pin.buildModelFromXML(assembly_to_urdf(bare(a)))
    want = pinocchio_dynamics(model, a, tree_of(a), urdf_joint_names(a), q, qd, qdd,
                              a.gravity)
    for g_, w_, what in zip(got, want, ("tau", "M", "g"), strict=True):
        assert_close(g_, w_, atol=1e-9, what=f"export {what}")


def test_compiled_equals_the_reference_over_a_batch():
    a = walker()
    tree = tree_of(a)
    q, qd, qdd = states(a, n=500, seed=5)
    assert_close(compiled.rnea(tree, q, qd, qdd, GRAVITY),
                 reference.rnea(tree, q, qd, qdd, GRAVITY), atol=1e-11)
    assert_close(compiled.rnea(tree, q[:3], qd[:3], qdd[:3], GRAVITY),  # the serial path
                 reference.rnea(tree, q[:3], qd[:3], qdd[:3], GRAVITY), atol=1e-11)
    assert_close(compiled.mass_matrix(tree, q), reference.mass_matrix(tree, q), atol=1e-11)


def test_properties_of_the_equation_of_motion():
    """τ(q, 0, q̈) = M q̈ + g; M symmetric positive definite; no gravity, no motion: 0;
    the torque is linear in q̈ and quadratic in q̇ (C(q, λq̇) = λ² ...)."""
    a = walker()
    q, qd, qdd = states(a, n=20, seed=9)
    M, g = mass_matrix(a, q), gravity_torques(a, q)
    assert_close(joint_torques(a, q, None, qdd), np.einsum("nij,nj->ni", M, qdd) + g)
    assert_close(M, np.swapaxes(M, 1, 2), atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    assert_close(joint_torques(a, q, gravity=(0, 0, 0)), np.zeros(q.shape), atol=1e-12)
    c1 = joint_torques(a, q, qd) - g
    c3 = joint_torques(a, q, 3 * qd) - g
    assert_close(c3, 9 * c1, atol=1e-9)


def test_a_massless_limb_is_named_and_mujoco_accepts_it():
    a = massless_link()
    assert massless_limbs(a) == ("a",)
    q, qd, qdd = states(a, seed=4)
    want = mujoco_dynamics(a, tree_of(a), q, qd, qdd)  # MuJoCo's mass floor: 1e-12 kg
    for got, ref in zip(ours(a, q, qd, qdd, gravity=None), want, strict=True):
        assert_close(got, ref, atol=1e-9)


def test_bad_states_are_refused_with_a_sentence():
    a = walker()
    J = len(a.joint_names)
    with pytest.raises(ModelError, match="q must have 7 values per sample"):
        joint_torques(a, np.zeros((2, J + 1)))
    with pytest.raises(ModelError, match="qd has a non-finite number"):
        joint_torques(a, np.zeros((2, J)), np.full((2, J), np.nan))
    with pytest.raises(ModelError, match="qdd has 3 samples and q has 2"):
        joint_torques(a, np.zeros((2, J)), None, np.zeros((3, J)))
    with pytest.raises(ModelError, match="gravity must be 3 finite numbers"):
        joint_torques(a, gravity=(0, 0))


def test_the_one_sample_solver_equals_the_batch_and_checks_its_input():
    a = walker()
    tree = tree_of(a)
    solve = compiled.InverseDynamics(tree, GRAVITY)
    q, qd, qdd = states(a, n=3, seed=11)
    for s in range(3):
        assert_close(solve(q[s], qd[s], qdd[s]),
                     reference.rnea(tree, q[s], qd[s], qdd[s], GRAVITY)[0], atol=1e-11)
    assert_close(solve(list(q[0])), compiled.rnea(tree, q[0], None, None, GRAVITY)[0],
                 atol=0.0)  # a list goes the checked way
    readonly = q[1].copy()
    readonly.flags.writeable = False
    for other in (np.repeat(q[1], 2)[::2], q[1].astype(np.float32), readonly,
                  np.round(q[1]).astype(np.int64), q[1:2]):  # strided, dtypes, read-only, 2-d
        assert_close(solve(other, qd[1], qdd[1]),
                     reference.rnea(tree, other, qd[1], qdd[1], GRAVITY)[0], atol=1e-11)
    bad = qd[0].copy()
    bad[2] = np.inf
    with pytest.raises(ModelError, match="qd has a non-finite number"):
        solve(q[0], bad)
    with pytest.raises(ModelError, match="q must have 7 values"):
        solve(np.zeros(3))



@pytest.mark.parametrize("robot", ["walker", "walker without payload", "massless link"])
def test_the_one_sample_path_on_legs_prismatic_mimic_and_payload(robot):
    """InverseDynamics runs its own kernel on the merged tree (the fixed tool merged into
    the wrist, what no joint carries left out): each sample against the numpy reference on
    the robot's own tree, with rates given and left out, in any order of calls (its
    workspace is reused), each result a fresh array."""
    a = {"walker": walker, "walker without payload": lambda: walker(payload=False),
         "massless link": massless_link}[robot]()
    tree = tree_of(a)
    solve = compiled.InverseDynamics(tree, GRAVITY)
    q, qd, qdd = states(a, n=8, seed=21)
    want = reference.rnea(tree, q, qd, qdd, GRAVITY)
    got = [solve(q[s], qd[s], qdd[s]) for s in range(8)]
    for s in (7, 0, 3):  # again, out of order
        assert_close(solve(q[s], qd[s], qdd[s]), want[s], atol=1e-11)
    assert_close(np.array(got), want, atol=1e-11)
    assert len({id(x) for x in got}) == 8
    assert_close(solve(q[2]), reference.gravity_torques(tree, q[2:3], GRAVITY)[0], atol=1e-11)
    assert_close(solve(q[2], None, qdd[2]), reference.rnea(tree, q[2], None, qdd[2], GRAVITY)[0],
                 atol=1e-11)
    assert np.abs(want).max() > 1.0 or robot == "massless link"


def test_the_merged_tree_has_the_same_dynamics_from_fewer_bodies():
    a = walker()
    tree = tree_of(a)
    lean = merged(tree)
    assert len(lean.parent) == len(tree.parent) - 1  # the tool, fixed to the wrist
    assert (lean.names, lean.free) == (tree.names, tree.free)
    assert lean.mass.sum() == pytest.approx(tree.mass.sum() - tree.mass[a.index["body"]])
    q, qd, qdd = states(a, n=10, seed=22)
    assert_close(reference.rnea(lean, q, qd, qdd, GRAVITY),
                 reference.rnea(tree, q, qd, qdd, GRAVITY), atol=1e-11)
    assert_close(reference.mass_matrix(lean, q), reference.mass_matrix(tree, q), atol=1e-11)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(assemblies(max_limbs=7), st.integers(0, 2**16))
def test_random_trees_against_pinocchio(assembly, seed):
    """Random trees (revolute, prismatic, fixed; random hinges, datums and values), every
    part given a random valid mass: ours (compiled and numpy) against pinocchio."""
    rng = np.random.default_rng(seed)
    shapes = {}
    for name, s in assembly.shapes.items():
        A = rng.normal(size=(3, 3))
        I = A @ A.T + 0.05 * np.eye(3)  # positive definite; the triangle from a body:
        moments = np.linalg.eigvalsh(I)
        if moments[0] + moments[1] < moments[2]:
            I = I + (moments[2] - moments[0] - moments[1]) * np.eye(3)
        inertial = Inertial.explicit(name, rng.uniform(0.1, 3), rng.uniform(-0.5, 0.5, 3),
                                     inertia_six(I))
        shapes[name] = Shape.create(name, s.points, s.lines, inertial=inertial)
    a = assembly.with_shapes(shapes)
    if not a.joint_names:
        return
    tree = tree_of(a)
    q, qd, qdd = states(a, n=3, seed=seed)
    got = compiled.rnea(tree, q, qd, qdd, GRAVITY)
    assert_close(got, reference.rnea(tree, q, qd, qdd, GRAVITY), atol=1e-10)
    solve = compiled.InverseDynamics(tree, GRAVITY)  # the one-sample path, merged tree
    assert_close(np.array([solve(q[s], qd[s], qdd[s]) for s in range(len(q))]), got, atol=1e-10)
    model = pin.buildModelFromXML(assembly_to_urdf(a))
    want = pinocchio_dynamics(model, a, tree, urdf_joint_names(a), q, qd, qdd, GRAVITY)
    assert_close(got, want[0], atol=1e-9)
    assert_close(compiled.mass_matrix(tree, q), want[1], atol=1e-9)
