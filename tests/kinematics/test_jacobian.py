"""The geometric Jacobian against finite differences of forward kinematics and
the Robotics Toolbox's jacob0; manipulability against a hand formula; tools."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.engine.errors import ModelError
from app.engine.files import ROBOTS_DIR
from app.engine.pose import pose_batch
from app.formats import load_assembly
from app.kinematics.chain import FORMAT, chain_from_dict, load_chain
from app.kinematics.jacobian import (
    Tool,
    dexterity,
    jacobian,
    kinematics,
    manipulability,
    parse_tool,
)
from tests.helpers import assemblies, assert_close

_REFERENCE_FILE = Path(__file__).parents[1] / "data" / "kinematics_reference.json"
REFERENCE = json.loads(_REFERENCE_FILE.read_text())[
    "robots"
]


def skew_vee(M):
    return np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / 2


def finite_difference(frame, q, h=1e-6):
    """Central differences of a tool frame function q -> (4, 4): linear rows from
    the position, angular rows from dR R^T (its skew part is [w]x dt)."""
    J = np.zeros((6, len(q)))
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = h
        Tp, Tm = frame(q + dq), frame(q - dq)
        J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, j] = skew_vee((Tp[:3, :3] - Tm[:3, :3]) @ frame(q)[:3, :3].T) / (2 * h)
    return J


@pytest.mark.parametrize("name", ["puma560.chain.json", "panda.chain.json", "puma_book.chain.json"])
def test_chain_jacobian_against_finite_differences(name):
    chain = load_chain(ROBOTS_DIR / name)
    rng = np.random.default_rng(0)
    for q in rng.uniform(-2, 2, (10, chain.dof)):
        assert_close(jacobian(chain, q), finite_difference(chain.forward, q), atol=1e-8)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_chain_jacobian_matches_the_toolbox(name):
    ref = REFERENCE[name]
    chain = load_chain(ROBOTS_DIR / name)
    assert_close(jacobian(chain, np.array(ref["q"])), ref["jacobian"], atol=1e-12)


def tool_frame(assembly, limb, point):
    def frame(q):
        T = pose_batch(assembly, q)[0, assembly.index[limb]]
        T = T.copy()
        T[:3, 3] += T[:3, :3] @ point
        return T

    return frame


@pytest.mark.parametrize(
    ("robot", "limb"),
    [
        ("puma.json", "gripper"),
        ("arm7.json", "a7"),
        ("hexapod.json", "middle_left_tibia"),
        ("scara.json", None),
        ("gantry.json", None),
    ],
)
def test_assembly_jacobian_against_finite_differences(robot, limb):
    assembly = load_assembly(ROBOTS_DIR / robot)
    tool = Tool(limb)
    i, point = tool.resolve(assembly)
    lim = assembly.joint_limits()
    rng = np.random.default_rng(1)
    for q in rng.uniform(np.maximum(lim[:, 0], -2), np.minimum(lim[:, 1], 2), (5, len(lim))):
        J = jacobian(assembly, q, tool)
        assert_close(
            J, finite_difference(tool_frame(assembly, assembly.limbs[i].name, point), q), atol=1e-8
        )


@given(assemblies(max_limbs=8), st.integers(0, 2**31))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_tree_jacobian_against_finite_differences(assembly, seed):
    rng = np.random.default_rng(seed)
    limb = assembly.limbs[rng.integers(len(assembly.limbs))].name
    point = int(rng.integers(len(assembly.shapes[assembly.limb(limb).shape].points)))
    q = rng.uniform(-2, 2, len(assembly.joint_names))
    local = assembly.shapes[assembly.limb(limb).shape].points[point]
    J = jacobian(assembly, q, f"{limb}:{point}")
    assert J.shape == (6, len(assembly.joint_names))
    assert_close(J, finite_difference(tool_frame(assembly, limb, local), q), atol=1e-7)


def test_joints_off_the_path_have_zero_columns():
    hexapod = load_assembly(ROBOTS_DIR / "hexapod.json")
    J = jacobian(hexapod, hexapod.joint_values(), "front_left_tibia")
    on = [n.startswith("front_left") for n in hexapod.joint_names]
    assert np.all(J[:, ~np.array(on)] == 0)
    assert np.all(np.abs(J[:, np.array(on)]).max(axis=0) > 0)


def test_batched_jacobian_equals_one_at_a_time():
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    q = np.random.default_rng(2).uniform(-1, 1, (7, 6))
    batch = jacobian(puma, q)
    for k in range(7):
        assert_close(batch[k], jacobian(puma, q[k]), atol=1e-15)


def two_link(l1=0.7, l2=0.4):
    return chain_from_dict(
        {
            "format": FORMAT,
            "convention": "ets",
            "transforms": [{"rz": "q1"}, {"tx": l1}, {"rz": "q2"}, {"tx": l2}],
        }
    )


@given(st.floats(-3, 3), st.floats(-3, 3))
@settings(max_examples=40, deadline=None)
def test_manipulability_of_a_planar_arm_is_l1_l2_sin_q2(q1, q2):
    """Yoshikawa's measure of the tool point of a planar two-link arm: |det J| = l1 l2 |sin q2|."""
    w = manipulability(two_link(), [q1, q2], position_only=True)
    assert math.isclose(w, 0.7 * 0.4 * abs(math.sin(q2)), abs_tol=1e-12)


def test_singularities_are_flagged():
    puma = load_chain(ROBOTS_DIR / "puma560.chain.json")
    wrist = dexterity(puma, [0.2, 0.5, -0.3, 0.4, 0.0, 0.1])  # q5 = 0: wrist axes in line
    assert wrist.singular and wrist.manipulability < 1e-12
    ok = dexterity(puma, [0.2, 0.5, -0.3, 0.4, 0.6, 0.1])
    assert not ok.singular and ok.condition < 1e3 and ok.manipulability > 1e-3
    straight = dexterity(two_link(), [0.3, 0.0], position_only=True)  # elbow straight
    assert straight.singular and straight.condition > 1e12
    batch = dexterity(puma, [[0.2, 0.5, -0.3, 0.4, 0.0, 0.1], [0.2, 0.5, -0.3, 0.4, 0.6, 0.1]])
    assert list(batch.singular) == [True, False]


def test_tool_parsing_and_defaults():
    assert parse_tool("gripper") == Tool("gripper", None)
    assert parse_tool("gripper:3") == Tool("gripper", 3)
    assert parse_tool(" a:b:2 ") == Tool("a:b", 2)
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    i, point = Tool().resolve(puma)
    assert puma.limbs[i].name == "gripper"
    assert_close(point, puma.shapes[puma.limb("gripper").shape].points[-1])
    assert kinematics(puma, ["waist:0", "gripper"]).tools == ("waist:0", "gripper:19")


@pytest.mark.parametrize(
    ("tool", "message"),
    [
        ("nope", "tool: there is no limb 'nope'"),
        ("gripper:99", "tool: point 99 is out of range for limb 'gripper' (20 points)"),
        ("gripper:-1", "tool: point -1 is out of range"),
        (":3", "tool ':3' must be written LIMB or LIMB:POINT"),
    ],
)
def test_bad_tools_are_refused(tool, message):
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)")):
        kinematics(puma, tool)


@given(assemblies(max_limbs=8), st.integers(0, 2**31))
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_several_tools_are_posed_as_the_assembly_is(assembly, seed):
    """Each tool's frames and Jacobian columns, whichever limbs carry the tools (a
    root without a joint above it among them), match posing the assembly hinge by
    hinge (app.engine.pose) and finite differences of it, in one batch of configurations."""
    rng = np.random.default_rng(seed)
    picks = rng.integers(len(assembly.limbs), size=3)
    limbs = [assembly.limbs[i].name for i in picks]
    points = [assembly.shapes[assembly.limb(n).shape].points[-1] for n in limbs]
    kin = kinematics(assembly, limbs)
    q = rng.uniform(-2, 2, (4, len(assembly.joint_names)))
    T, jac = kin.forward_jacobian(q)
    assert T.shape == (4, 3, 4, 4) and jac.shape == (4, 3, 6, len(assembly.joint_names))
    assert_close(kin.forward(q), T, atol=1e-15)
    for k, (limb, point) in enumerate(zip(limbs, points, strict=True)):
        frame = tool_frame(assembly, limb, point)
        for n in (0, 3):
            assert_close(T[n, k], frame(q[n]), atol=1e-10)
            assert_close(jac[n, k], finite_difference(frame, q[n]), atol=1e-7)
