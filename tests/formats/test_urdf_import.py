"""URDF in: real robots nobody here wrote (example-robot-data) against yourdfpy's and
pinocchio's forward kinematics, files written for the tests, and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.cli.main import main
from app.engine.errors import ModelError
from app.engine.files import mesh_path
from app.engine.pose import pose_batch
from app.formats import load_assembly
from app.formats.urdf import link_frames, matrix_rpy, parse_urdf, read_urdf, rpy_matrix
from app.server.scene import joint_ranges
from tests.formats.references import (
    Pinocchio,
    missing_mimic_values,
    real_urdfs,
    robots_dir,
    sample_values,
    yourdfpy_frames,
)
from tests.helpers import assert_close

DATA = Path(__file__).parents[1] / "data" / "urdf"
#: example-robot-data files that are not robots to open (ur3.urdf is an empty <robot>).
EMPTY = {"ur_description/urdf/ur3.urdf"}


def joint_names_of(a):
    return {lb.name: lb.joint_name for lb in a.limbs}


def check_against_references(path: Path, samples: int = 4, seed: int = 0) -> float:
    """Import ``path``, pose it at random values within the limits, and return the
    largest difference of any link frame from yourdfpy's and pinocchio's."""
    imported = read_urdf(path)
    a = imported.assembly
    links = [lb.name for lb in a.limbs]
    names = joint_names_of(a)
    held = missing_mimic_values(path, imported)  # yourdfpy holds these at their offset
    pinocchio = Pinocchio(path)
    worst = 0.0
    for q in sample_values(a, samples, seed):
        posed = a.with_values(dict(zip(a.joint_names, q, strict=True)) | held)
        T = pose_batch(posed, posed.joint_values())[0]
        by_joint = {names[lb.name]: lb.value for lb in posed.limbs if lb.moves}
        for reference in (yourdfpy_frames(path, by_joint, links),
                          pinocchio.frames(by_joint, links)):
            worst = max(worst, float(np.abs(T - reference).max()))
    return worst


@pytest.mark.parametrize("name", [n for n in real_urdfs() if n not in EMPTY])
def test_every_real_robot_agrees_with_yourdfpy_and_pinocchio(name):
    assert check_against_references(robots_dir() / name) <= 1e-9


def test_the_real_robots_cover_arms_grippers_legs_wheels_and_mimics():
    names = set(real_urdfs())
    for must in ("ur_description/urdf/ur5_robot.urdf", "panda_description/urdf/panda.urdf",
                 "solo_description/robots/solo12.urdf", "anymal_b_simple_description/robots/"
                 "anymal.urdf", "tiago_description/robots/tiago.urdf",
                 "pr2_description/urdf/pr2.urdf"):
        assert must in names
    pr2 = read_urdf(robots_dir() / "pr2_description/urdf/pr2.urdf").assembly
    assert len(pr2.mimics) == 10 and len(pr2.limbs) == 82
    tiago = read_urdf(robots_dir() / "tiago_description/robots/tiago.urdf").assembly
    assert {"wheel_left_link", "wheel_right_link"} <= set(tiago.joint_names)
    assert tiago.limb("wheel_left_link").limits is None  # continuous


def test_a_mimic_of_a_missing_joint_is_a_warning_and_a_free_joint():
    imported = read_urdf(robots_dir() / "alex_description/urdf/alex_psyonic_hands.urdf")
    assert "joint 'Left_index_q2' mimics joint 'index_q1', which the robot does not have; " \
           "it is imported as a free joint" in imported.warnings
    assert imported.assembly.limb_name("Left_index_q2") in imported.assembly.joint_names


def test_an_empty_robot_is_refused_by_name():
    with pytest.raises(ModelError, match="has no links"):
        read_urdf(robots_dir() / "ur_description/urdf/ur3.urdf")


def test_panda_finger_mimic_and_joint_names():
    a = read_urdf(robots_dir() / "panda_description/urdf/panda.urdf").assembly
    assert a.limb("panda_rightfinger").mimic.limb == "panda_leftfinger"
    assert "panda_rightfinger" not in a.joint_names
    b = a.with_values({"panda_finger_joint1": 0.03, "panda_joint2": -0.5})
    assert b.limb("panda_rightfinger").value == pytest.approx(0.03)
    assert b.limb("panda_link2").value == -0.5
    sliders = {j["name"]: j["joint_name"] for j in joint_ranges(a)}
    assert sliders["panda_link1"] == "panda_joint1" and "panda_rightfinger" not in sliders


def test_real_meshes_resolve_through_package_paths_and_load():
    imported = read_urdf(robots_dir() / "solo_description/robots/solo12.urdf")
    assert imported.warnings == []
    items = [m for s in imported.assembly.shapes.values() for m in s.mesh]
    assert items and all(m.kind == "file" for m in items)
    for m in items[:3]:
        mesh = trimesh.load(mesh_path(m), force="mesh")
        assert len(mesh.vertices) > 0


# -- rotations -------------------------------------------------------------------
@pytest.mark.parametrize("pitch", [0.3, math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-9, 3.0])
def test_rpy_round_trips_to_the_same_matrix_even_at_gimbal_lock(pitch):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(1)
    for roll, yaw in rng.uniform(-math.pi, math.pi, (20, 2)):
        R = rpy_matrix((roll, pitch, yaw))
        # URDF rpy is extrinsic x, y, z (scipy's lower-case "xyz")
        assert_close(R, Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix(), atol=1e-15)
        assert_close(rpy_matrix(matrix_rpy(R)), R, atol=2e-15)


# -- files written for the tests ---------------------------------------------------
@pytest.mark.parametrize("name", ["gripper.urdf", "rover.urdf", "twisted.urdf"])
def test_urdfs_written_for_the_tests_agree_with_the_references(name):
    assert check_against_references(DATA / name, samples=6) <= 1e-9


def test_our_own_frames_from_the_file_match_the_assembly():
    path = DATA / "twisted.urdf"
    robot = parse_urdf(path.read_bytes())
    a = read_urdf(path).assembly
    names = joint_names_of(a)
    for q in sample_values(a, 5, seed=3):
        posed = a.with_joint_vector(q)
        F = link_frames(robot, {names[lb.name]: lb.value for lb in posed.limbs if lb.moves})
        T = pose_batch(posed, q)[0]
        assert_close(T, np.array([F[lb.name] for lb in a.limbs]), atol=1e-12)


def test_a_missing_mesh_is_a_warning_naming_it_and_the_robot_opens(tmp_path, capsys):
    out = tmp_path / "rover.json"
    assert main(["import", str(DATA / "rover.urdf"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: link 'chassis': visual 1: mesh 'package://rover/meshes/lidar.stl' " \
           "was not found" in err
    a = load_assembly(out)
    chassis = a.shapes["chassis"].mesh
    assert [m.kind for m in chassis] == ["file", "box"]  # the found mesh and the box
    assert mesh_path(chassis[0]).resolve() == (DATA / "meshes" / "chassis.stl").resolve()
    written = json.loads(out.read_text())["shapes"]["chassis"]["mesh"][0]["file"]
    assert not Path(written).is_absolute()  # relative to the file that names it
    assert (out.parent / written).resolve() == (DATA / "meshes" / "chassis.stl").resolve()
    wheel = a.shapes["left_wheel"].mesh[0]
    assert wheel.kind == "cylinder" and wheel.size == (0.1, 0.05)


def test_import_writes_where_asked_and_joint_names_work_with_set(tmp_path, capsys):
    out = tmp_path / "g.json"
    assert main(["import", str(DATA / "gripper.urdf"), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["pose", str(out), "--set", "finger_joint=0.02", "--compact"]) == 0
    pose = json.loads(capsys.readouterr().out)
    frames = {lb["name"]: np.array(lb["transform"]) for lb in pose["limbs"]}
    a = load_assembly(out).with_values({"left_finger": 0.02})
    assert_close(frames["right_finger"], pose_batch(a, a.joint_values())[0][
        a.index["right_finger"]], atol=1e-12)
    # a URDF opens wherever a robot file does
    assert main(["check", str(DATA / "gripper.urdf")]) == 0


BAD = {
    "not XML": ("<robot name='x'><link name='a'>", "is not XML"),
    "no robot": ("<model name='x'/>", "has no <robot> element (its root element is <model>)"),
    "two roots": ("<robot name='x'><link name='a'/><link name='b'/></robot>",
                  "links 'a' and 'b' are both roots"),
    "missing parent": (
        "<robot name='x'><link name='a'/><joint name='j' type='fixed'><parent link='z'/>"
        "<child link='a'/></joint></robot>",
        "joint 'j' names parent link 'z', which the robot does not have"),
    "missing child": (
        "<robot name='x'><link name='a'/><joint name='j' type='fixed'><parent link='a'/>"
        "<child link='z'/></joint></robot>",
        "joint 'j' names child link 'z', which the robot does not have"),
    "cycle": (
        "<robot name='x'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='ab' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='bc' type='fixed'><parent link='b'/><child link='c'/></joint>"
        "<joint name='cb' type='fixed'><parent link='c'/><child link='b'/></joint></robot>",
        "link 'b' is the child of two joints, 'ab' and 'cb'"),
    "ring": (
        "<robot name='x'><link name='a'/><link name='b'/>"
        "<joint name='ab' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='ba' type='fixed'><parent link='b'/><child link='a'/></joint></robot>",
        "the joints form a cycle"),
    "NaN": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<origin xyz='0 nan 0'/><parent link='a'/><child link='b'/></joint></robot>",
        "joint 'j': origin xyz has a non-finite number ('0 nan 0')"),
    "floating": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='free' type='floating'>"
        "<parent link='a'/><child link='b'/></joint></robot>",
        "joint 'free' is floating; only revolute, continuous, prismatic and fixed joints"),
    "planar": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='flat' type='planar'>"
        "<parent link='a'/><child link='b'/></joint></robot>",
        "joint 'flat' is planar"),
    "bad rpy": (
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='fixed'>"
        "<origin rpy='0 1'/><parent link='a'/><child link='b'/></joint></robot>",
        "joint 'j': origin rpy must be 3 numbers, not '0 1'"),
    "mimic of a fixed": (
        "<robot name='x'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='ab' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='bc' type='revolute'><parent link='b'/><child link='c'/>"
        "<mimic joint='ab'/></joint></robot>",
        "joint 'bc' mimics joint 'ab', which is fixed"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_is_one_sentence_exit_1_and_nothing_written(case, tmp_path, capsys):
    text, sentence = BAD[case]
    src = tmp_path / "bad.urdf"
    src.write_text(text)
    out = tmp_path / "out.json"
    out.write_text("old")
    assert main(["import", str(src), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert sentence in err and err.count("\n") == 1, err
    assert str(src) in err
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.urdf", "out.json"]


def test_an_unknown_input_format_is_refused_and_nothing_written(tmp_path, capsys):
    src = tmp_path / "robot.sdf"
    src.write_text("<sdf/>")
    out = tmp_path / "out.json"
    assert main(["import", str(src), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "cannot import" in err and "robot-builder reads .urdf" in err
    assert not out.exists()
    # and a good URDF to an unknown output extension writes nothing either
    assert main(["import", str(DATA / "gripper.urdf"), "--out", str(tmp_path / "g.dae")]) == 1
    assert "cannot export to" in capsys.readouterr().err
    assert not (tmp_path / "g.dae").exists()
