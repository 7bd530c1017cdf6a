"""Chains: D-H, modified D-H and ETS files, forward kinematics against the
Robotics Toolbox (tests/data, made by bench/make_fk_reference.py) and the book's
matrices, and chain <-> assembly conversions on library robots and random trees."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.engine.errors import ModelError
from app.engine.files import ROBOTS_DIR
from app.engine.pose import limb_transforms, pose_batch
from app.formats import load_assembly
from app.kinematics.chain import (
    FORMAT,
    assembly_to_chain,
    chain_from_dict,
    chain_to_assembly,
    chain_to_dict,
    forward,
    load_chain,
)
from tests.helpers import assemblies, assert_close

DATA = Path(__file__).parents[1] / "data"
REFERENCE = json.loads((DATA / "kinematics_reference.json").read_text())["robots"]
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_forward_matches_robotics_toolbox(name):
    ref = REFERENCE[name]
    chain = load_chain(ROBOTS_DIR / name)
    q = np.array(ref["q"])
    assert_close(forward(chain, q)[0], ref["transform"], atol=1e-12)  # batched
    for qi, Ti in zip(q, ref["transform"], strict=True):  # one at a time
        assert_close(chain.forward(qi), Ti, atol=1e-12)


def dh_matrix_of_the_book(theta, d, l, alpha):
    """The D-H matrix printed in 9.3.2, typed in as printed."""
    c, s, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[c, -s * ca, s * sa, l * c], [s, c * ca, -c * sa, l * s], [0, sa, ca, d], [0, 0, 0, 1]]
    )


def craig_matrix(theta, d, a, alpha):
    """Craig's modified D-H link transform, written out by hand."""
    c, s, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[c, -s, 0, a], [s * ca, c * ca, -sa, -sa * d], [s * sa, c * sa, ca, ca * d], [0, 0, 0, 1]]
    )


@given(st.floats(-3, 3), st.floats(-1, 1), st.floats(-1, 1), st.floats(-3, 3), st.floats(-1, 1))
@settings(max_examples=50, deadline=None)
def test_one_link_is_the_printed_matrix(q, d, a, alpha, offset):
    link = {"d": d, "a": a, "alpha": alpha, "offset": offset}
    dh = chain_from_dict({"format": FORMAT, "convention": "dh", "links": [link]})
    assert_close(dh.forward([q]), dh_matrix_of_the_book(q + offset, d, a, alpha), atol=1e-12)
    mdh = chain_from_dict({"format": FORMAT, "convention": "mdh", "links": [link]})
    assert_close(mdh.forward([q]), craig_matrix(q + offset, d, a, alpha), atol=1e-12)
    slide = {"theta": offset, "a": a, "alpha": alpha, "joint": "prismatic", "offset": d}
    pr = chain_from_dict({"format": FORMAT, "convention": "dh", "links": [slide]})
    assert_close(pr.forward([q]), dh_matrix_of_the_book(offset, q + d, a, alpha), atol=1e-12)


def test_base_and_tool_go_before_and_after():
    base = [[0, -1, 0, 0.1], [1, 0, 0, 0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]]
    tool = [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0.05], [0, 0, 0, 1]]
    link = {"d": 0.2, "a": 0.3, "alpha": 0.4}
    chain = chain_from_dict(
        {"format": FORMAT, "convention": "dh", "links": [link], "base": base, "tool": tool}
    )
    expect = np.array(base) @ dh_matrix_of_the_book(0.7, 0.2, 0.3, 0.4) @ np.array(tool)
    assert_close(chain.forward([0.7]), expect, atol=1e-12)


def test_book_puma_chain_moves_as_the_hinge_built_puma():
    """robots/puma_book.chain.json (ETS of 9.3.1) against robots/puma.json (parts and
    hinges, built by another hand): the gripper's tip point and orientation."""
    chain = load_chain(ROBOTS_DIR / "puma_book.chain.json")
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    assert chain.joint_names == puma.joint_names
    q = np.random.default_rng(1).uniform(-1.5, 1.5, (50, 6))
    T = pose_batch(puma, q)[:, puma.index["gripper"]]
    tip = puma.shapes[puma.limb("gripper").shape].points[-1]
    T[:, :3, 3] += T[:, :3, :3] @ tip
    assert_close(chain.forward(q), T, atol=1e-12)
    assert_close(chain.limits, puma.joint_limits())


def test_ets_variables_in_first_appearance_order():
    chain = chain_from_dict(
        {
            "format": FORMAT,
            "convention": "ets",
            "transforms": [{"rz": "b"}, {"tx": 1.0}, {"tz": "a"}],
            "limits": {"a": [0, 0.5]},
        }
    )
    assert chain.joint_names == ("b", "a")
    assert list(chain.prismatic) == [False, True]
    assert_close(chain.limits, [[-np.inf, np.inf], [0, 0.5]])
    # rz(b) then tx 1 then tz(a): the point (cos b, sin b, a)
    assert_close(chain.forward([0.3, 0.2])[:3, 3], [math.cos(0.3), math.sin(0.3), 0.2])


def random_transform(rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    t = rng.uniform(-math.pi, math.pi)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K  # Rodrigues
    T[:3, 3] = rng.normal(size=3) * 0.2
    return T.tolist()


def random_chain(rng, convention):
    links = []
    for _ in range(rng.integers(1, 8)):
        slide = rng.random() < 0.3
        link = {
            "a": rng.normal() * 0.3,
            "alpha": rng.uniform(-3.2, 3.2),
            "offset": rng.normal(),
            "joint": "prismatic" if slide else "revolute",
            "limits": [-2.0 - rng.random(), 2.0 + rng.random()],
        }
        link["theta" if slide else "d"] = rng.normal() * 0.3
        links.append(link)
    return chain_from_dict(
        {
            "format": FORMAT,
            "convention": convention,
            "links": links,
            "base": random_transform(rng),
            "tool": random_transform(rng),
        }
    )


@pytest.mark.parametrize("convention", ["dh", "mdh"])
def test_chain_opens_as_an_assembly_that_moves_the_same(convention):
    rng = np.random.default_rng(7 if convention == "dh" else 8)
    for _ in range(40):
        chain = random_chain(rng, convention)
        assembly = chain_to_assembly(chain)
        assert assembly.joint_names == chain.joint_names
        assert_close(assembly.joint_limits(), chain.limits)
        q = rng.uniform(-2, 2, (6, chain.dof))
        last = assembly.limbs[-1]
        assert_close(assembly.shapes[last.shape].points[-1], [0, 0, 0])  # the tool point
        assert_close(pose_batch(assembly, q)[:, -1], chain.forward(q), atol=1e-12)


def test_chain_files_open_like_any_assembly():
    for name in ("puma560.chain.json", "panda.chain.json", "puma_book.chain.json"):
        assembly = load_assembly(ROBOTS_DIR / name)
        chain = load_chain(ROBOTS_DIR / name)
        q = np.clip(np.full(chain.dof, 0.3), chain.limits[:, 0], chain.limits[:, 1])
        assert_close(limb_transforms(assembly, q)[-1], chain.forward(q), atol=1e-12)


def path_tool(assembly, limb):
    point = assembly.shapes[assembly.limb(limb).shape].points[-1]
    return point


@pytest.mark.parametrize(
    "robot", ["puma.json", "arm7.json", "hexapod.json", "scara.json", "gantry.json"]
)
def test_assembly_path_written_as_an_ets_chain(robot):
    assembly = load_assembly(ROBOTS_DIR / robot)
    rng = np.random.default_rng(3)
    lim = assembly.joint_limits()
    q = rng.uniform(np.maximum(lim[:, 0], -2), np.minimum(lim[:, 1], 2), (8, len(lim)))
    T = pose_batch(assembly, q)
    leaves = [lb.name for lb in assembly.limbs if not assembly.children(lb.name)]
    for leaf in leaves:
        point = path_tool(assembly, leaf)
        chain = chain_from_dict(
            json.loads(json.dumps(chain_to_dict(assembly_to_chain(assembly, leaf, point))))
        )
        cols = [assembly.joint_names.index(n) for n in chain.joint_names]
        expect = T[:, assembly.index[leaf]].copy()
        expect[:, :3, 3] += expect[:, :3, :3] @ point
        assert_close(chain.forward(q[:, cols]), expect, atol=1e-12)


@given(assemblies(max_limbs=8), st.integers(0, 2**31))
@SETTINGS
def test_random_tree_paths_written_as_ets_chains(assembly, seed):
    movable = [lb.name for lb in assembly.limbs if lb.movable]
    if not movable:
        return
    rng = np.random.default_rng(seed)
    limb = assembly.limbs[rng.integers(1, len(assembly.limbs))].name
    path, name = [], limb
    while name is not None:
        path.append(name)
        name = assembly.limb(name).parent
    if not any(assembly.limb(n).movable for n in path):
        with pytest.raises(ModelError, match="no movable joint"):
            assembly_to_chain(assembly, limb)
        return
    point = rng.normal(size=3)
    chain = chain_from_dict(chain_to_dict(assembly_to_chain(assembly, limb, point)))
    q = rng.uniform(-3, 3, (4, len(assembly.joint_names)))
    cols = [assembly.joint_names.index(n) for n in chain.joint_names]
    T = pose_batch(assembly, q)[:, assembly.index[limb]]
    T[:, :3, 3] += T[:, :3, :3] @ point
    assert_close(chain.forward(q[:, cols]), T, atol=1e-12)


def test_dict_round_trip_keeps_the_motion():
    rng = np.random.default_rng(11)
    for _ in range(20):
        chain = random_chain(rng, "dh")
        again = chain_from_dict(json.loads(json.dumps(chain_to_dict(chain))))
        q = rng.uniform(-3, 3, (5, chain.dof))
        assert_close(again.forward(q), chain.forward(q), atol=1e-12)
        assert_close(again.limits, chain.limits)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"convention": "xyz"}, "convention must be one of dh, mdh, ets"),
        ({"format": "other"}, "format must be 'robot-builder.chain'"),
        ({"version": 2}, "version 2 is not supported"),
        ({"links": []}, "links must be a non-empty list"),
        ({"links": [{"d": 1, "colour": 2}]}, "link 1: unknown field 'colour'"),
        ({"links": [{"d": "x"}]}, "link 1: d must be a number"),
        ({"links": [{"d": float("nan")}]}, "link 1: d is not a finite number"),
        ({"links": [{"joint": "ball"}]}, "link 1: unknown joint type 'ball'"),
        ({"links": [{"joint": "prismatic", "d": 1}]}, "link 1: a prismatic link has no constant d"),
        ({"links": [{"theta": 1}]}, "link 1: a revolute link has no constant theta"),
        ({"links": [{"limits": [1, -1]}]}, "link 1: limits [1, -1] has the lower above"),
        ({"links": [{"limits": [1]}]}, "link 1: limits must be [lower, upper]"),
        ({"links": [{"name": "j"}, {"name": "j"}]}, "joint name 'j' appears twice"),
        ({"base": [[1, 0], [0, 1]]}, "base must be a 4x4 list of numbers"),
        (
            {"tool": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
            "tool must have a rotation block",
        ),
        ({"extra": 1}, "chain: unknown field 'extra'"),
        ({"home": [0.1]}, "home must be an object of joint variable -> value"),
        ({"home": {"q9": 0.1}}, "home: 'q9' is not a joint variable of the chain (q1)"),
        ({"home": {"q1": "up"}}, "home: q1 must be a number, not 'up'"),
        ({"home": {"q1": float("inf")}}, "home: q1 is not a finite number"),
        (
            {"links": [{"d": 0.5, "limits": [-1, 1]}], "home": {"q1": 2}},
            "home: q1 = 2 is outside its limits [-1, 1]",
        ),
    ],
)
def test_bad_dh_chains_are_refused_with_a_sentence(change, message):
    data = {"format": FORMAT, "version": 1, "convention": "dh", "links": [{"d": 0.5}], **change}
    with pytest.raises(ModelError, match=re.escape(message)):
        chain_from_dict(data)


@pytest.mark.parametrize(
    ("transforms", "limits", "message"),
    [
        ([], None, "transforms must be a non-empty list"),
        ([{"rq": 1}], None, "transform 0: unknown elementary transform 'rq'"),
        ([{"rz": 1, "tz": 2}], None, "transform 0 must be one of tx"),
        ([{"rz": "q"}, {"tz": "q"}], None, "transform 1: joint variable 'q' appears twice"),
        ([{"rz": ""}], None, "transform 0: a joint variable needs a non-empty name"),
        ([{"rz": 0.5}], None, "a chain needs at least one joint variable"),
        ([{"rz": "q"}], {"p": [0, 1]}, "limits: 'p' is not a joint variable"),
        ([{"rz": "q"}], [0, 1], "limits must be an object"),
    ],
)
def test_bad_ets_chains_are_refused_with_a_sentence(transforms, limits, message):
    data = {"format": FORMAT, "convention": "ets", "transforms": transforms}
    if limits is not None:
        data["limits"] = limits
    with pytest.raises(ModelError, match=message):
        chain_from_dict(data)


def test_a_chain_opens_at_its_home():
    """``home`` names the pose the chain opens at (a joint it leaves out opens at 0, or at
    its limit nearest 0) and is the assembly's keyframe "home"; without one every joint
    opens at 0 clipped to its limits. It survives the ets round trip."""
    data = {"format": FORMAT, "convention": "dh", "home": {"q2": 0.8},
            "links": [{"d": 0.5, "limits": [0.2, 1]}, {"a": 0.4}, {"a": 0.3}]}
    chain = chain_from_dict(data)
    assert_close(chain.home, [0.2, 0.8, 0.0], atol=0)
    assembly = chain_to_assembly(chain)
    assert_close(assembly.joint_values(), [0.2, 0.8, 0.0], atol=0)
    assert assembly.keyframes == {"home": {"q1": 0.2, "q2": 0.8, "q3": 0.0}}
    again = chain_from_dict(json.loads(json.dumps(chain_to_dict(chain))))
    assert_close(again.home, chain.home, atol=0)
    assert_close(chain.with_limits([[0, 1], [-0.5, 0.5], [-1, 1]]).home, [0.2, 0.5, 0.0])
    plain = chain_from_dict({k: v for k, v in data.items() if k != "home"})
    assert plain.home is None
    assert_close(chain_to_assembly(plain).joint_values(), [0.2, 0.0, 0.0], atol=0)
    assert chain_to_assembly(plain).keyframes == {}


@pytest.mark.parametrize("name", ["puma560.chain.json", "puma_book.chain.json"])
def test_the_puma_chain_files_open_at_their_home(name):
    """The shipped Puma chains name a working pose (q = 0 lines up their wrist axes)."""
    data = json.loads((ROBOTS_DIR / name).read_text())
    assembly = load_assembly(ROBOTS_DIR / name)
    q = dict(zip(assembly.joint_names, assembly.joint_values(), strict=True))
    assert {k: q[k] for k in data["home"]} == data["home"]
    assert assembly.keyframes["home"] == q


def test_an_assembly_path_as_a_chain_opens_where_the_assembly_stood():
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    chain = assembly_to_chain(puma, "gripper")
    assert_close(chain.home, puma.joint_values(), atol=0)
    assert_close(chain_to_assembly(chain).joint_values(), puma.joint_values(), atol=0)


def test_bad_joint_values_are_refused():
    chain = load_chain(ROBOTS_DIR / "puma560.chain.json")
    with pytest.raises(ModelError, match=r"expected 6 joint values \(q1, q2"):
        chain.forward([0.0, 1.0])
    with pytest.raises(ModelError, match="finite"):
        chain.forward([0, 0, 0, 0, 0, np.inf])


def test_load_chain_names_the_file(tmp_path):
    path = tmp_path / "bad.chain.json"
    path.write_text(json.dumps({"format": FORMAT, "convention": "dh", "links": "no"}))
    with pytest.raises(ModelError, match=r"bad\.chain\.json: links must be"):
        load_chain(path)
    with pytest.raises(ModelError, match=r"bad\.chain\.json: links must be"):
        load_assembly(path)


@pytest.mark.parametrize("name", ["puma560.chain.json", "panda.chain.json", "puma_book.chain.json"])
def test_small_and_large_batches_agree(name):
    """A handful of configurations go through 4x4 products, a large batch column by
    column (app.kinematics.chain.SMALL_BATCH): the same poses, joint axes and origins."""
    chain = load_chain(ROBOTS_DIR / name)
    q = np.random.default_rng(5).uniform(-3, 3, (300, chain.dof))
    big = forward(chain, q, with_axes=True)
    for k in range(0, 300, 37):
        one = forward(chain, q[k], with_axes=True)
        for a, b in zip(big, one, strict=True):
            assert_close(a[k], b, atol=1e-14)


def test_other_limits_are_checked():
    chain = load_chain(ROBOTS_DIR / "puma560.chain.json")
    wide = chain.with_limits(np.tile([-np.pi, np.pi], (6, 1)))
    assert_close(wide.limits[:, 1], np.full(6, np.pi))
    assert_close(wide.forward(np.full(6, 0.3)), chain.forward(np.full(6, 0.3)))
    with pytest.raises(ModelError, match="limits must be 6 pairs"):
        chain.with_limits([[0, 1]])
    with pytest.raises(ModelError, match="each lower at or below its upper"):
        chain.with_limits(np.tile([1.0, -1.0], (6, 1)))
