"""The ready-made library: every part and robot loads, and each robot moves as it claims.

Dimensions, hinge point indices and joint sign conventions are those written in
docs/library.md; the expected positions here are derived by hand from them
(the Puma from the book's chain of elementary transforms, 9.3.1), not from the
engine's own formulas.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.engine.files import FORMAT, PARTS_DIR, ROBOTS_DIR, load_shape
from app.engine.model import Assembly
from app.engine.pose import pose as pose_of
from app.formats import load_assembly
from app.kinematics.chain import load_chain
from tests.helpers import assert_close

PART_FILES = sorted(PARTS_DIR.glob("*.json"))
ROBOT_FILES = sorted(
    p
    for p in ROBOTS_DIR.glob("*.json")
    if json.loads(p.read_text()).get("format", FORMAT) == FORMAT
)
LIBRARY_ROBOTS = ("puma", "scara", "hexapod", "arm7", "gantry")

GRIPPER_TIP = 19  # gripper point at (0.12, 0, 0): the tool point (docs/library.md)
FOOT = 11  # leg_segment point at its far end: the foot of a tibia

# Puma dimensions (docs/library.md): shoulder height h, sideways offset a, upper
# arm l, forearm m, tool length from the wrist centre.
H, A, L, M, TOOL = 0.66, 0.15, 0.432, 0.432, 0.12


def robot(name: str) -> Assembly:
    return load_assembly(ROBOTS_DIR / f"{name}.json")


def limb_points(assembly: Assembly, q, limb: str) -> np.ndarray:
    return pose_of(assembly, np.asarray(q, dtype=float)).points_of(assembly.index[limb])


def values_within_limits(assembly: Assembly):
    """A hypothesis strategy for a joint vector inside every joint's limits."""
    return st.tuples(*(st.floats(lo, hi) for lo, hi in assembly.joint_limits())).map(np.array)


# -- every file ----------------------------------------------------------------
def test_the_library_has_its_parts_and_robots():
    assert len(PART_FILES) >= 8
    names = {p.stem for p in ROBOT_FILES}
    assert set(LIBRARY_ROBOTS) <= names


@pytest.mark.parametrize("path", PART_FILES, ids=lambda p: p.stem)
def test_part_loads_with_lines_and_a_colour(path: Path):
    shape = load_shape(path)
    assert len(shape.points) >= 2 and len(shape.lines) >= 1
    assert shape.color is not None


@pytest.mark.parametrize("path", ROBOT_FILES, ids=lambda p: p.stem)
def test_robot_loads_and_poses(path: Path):
    assert np.all(np.isfinite(pose_of(load_assembly(path)).points))


@pytest.mark.parametrize("name", LIBRARY_ROBOTS)
def test_library_robot_stands_above_the_ground(name: str):
    assert pose_of(robot(name)).points[:, 2].min() >= -1e-9, "a point is below the ground"


@pytest.mark.parametrize("name", LIBRARY_ROBOTS)
def test_library_robot_uses_library_parts_and_limits_every_joint(name: str):
    data = json.loads((ROBOTS_DIR / f"{name}.json").read_text())
    assert "shapes" not in data, "library robots take their shapes from parts/"
    assembly = robot(name)
    assert set(assembly.shapes) <= {p.stem for p in PART_FILES}
    assert np.all(np.isfinite(assembly.joint_limits()))


@pytest.mark.parametrize(
    ("name", "revolute", "prismatic"),
    [("puma", 6, 0), ("scara", 3, 1), ("hexapod", 18, 0), ("arm7", 7, 0), ("gantry", 0, 3)],
)
def test_joint_count_and_types(name: str, revolute: int, prismatic: int):
    assembly = robot(name)
    kinds = [assembly.limb(j).joint for j in assembly.joint_names]
    assert kinds.count("revolute") == revolute
    assert kinds.count("prismatic") == prismatic
    assert len(kinds) == revolute + prismatic


# -- Puma: the book's chain of elementary transforms (9.3.1) -----------------------
def _rot(axis: str, t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    R = {
        "x": [[1, 0, 0], [0, c, -s], [0, s, c]],
        "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]],
    }[axis]
    T = np.eye(4)
    T[:3, :3] = R
    return T


def _move(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def book_puma(q) -> np.ndarray:
    """Tz(h)·Rz(q1)·Ty(a)·Ry(q2)·Tx(l)·Ry(q3)·Tx(m)·Rx(q4)·Ry(q5)·Rx(q6)·Tx(tool)."""
    q1, q2, q3, q4, q5, q6 = q
    chain = [
        _move(z=H),
        _rot("z", q1),
        _move(y=A),
        _rot("y", q2),
        _move(x=L),
        _rot("y", q3),
        _move(x=M),
        _rot("x", q4),
        _rot("y", q5),
        _rot("x", q6),
        _move(x=TOOL),
    ]
    out = np.eye(4)
    for T in chain:
        out = out @ T
    return out


def test_puma_at_zero_is_straight_out_along_x():
    pose = pose_of(robot("puma"), np.zeros(6))
    tip = pose.points_of(robot("puma").index["gripper"])[GRIPPER_TIP]
    assert_close(tip, [L + M + TOOL, A, H])


PUMA = robot("puma")


@settings(max_examples=60, deadline=None)
@given(values_within_limits(PUMA))
def test_puma_tip_follows_the_book_chain(q):
    pose = pose_of(PUMA, q)
    expected = book_puma(q)
    gripper = PUMA.index["gripper"]
    assert_close(pose.points_of(gripper)[GRIPPER_TIP], expected[:3, 3], what="tip position")
    # the gripper is drawn along +x from its mount, so its orientation is the chain's too
    assert_close(pose.transforms[gripper][:3, :3], expected[:3, :3], what="gripper rotation")


@pytest.mark.parametrize(
    ("q", "tip"),
    [
        # waist a quarter turn: the arm points along +y, the offset a along -x
        ([np.pi / 2, 0, 0, 0, 0, 0], [-A, L + M + TOOL, H]),
        # shoulder +90°: Ry turns +x to -z, the arm hangs straight down
        ([0, np.pi / 2, 0, 0, 0, 0], [0, A, H - (L + M + TOOL)]),
        # shoulder -90° (up), elbow +90° (forearm level again, pointing +x)
        ([0, -np.pi / 2, np.pi / 2, 0, 0, 0], [M + TOOL, A, H + L]),
        # wrist pitch +90°: the tool points down from the wrist centre
        ([0, 0, 0, 0, np.pi / 2, 0], [L + M, A, H - TOOL]),
        # wrist roll then pitch: Ry(90°) turns the tool to -z, Rx(90°) turns -z to +y
        ([0, 0, 0, np.pi / 2, np.pi / 2, 0], [L + M, A + TOOL, H]),
    ],
)
def test_puma_tip_at_hand_worked_poses(q, tip):
    pose = pose_of(PUMA, np.array(q, dtype=float))
    assert_close(pose.points_of(PUMA.index["gripper"])[GRIPPER_TIP], tip)


# -- SCARA ------------------------------------------------------------------------------
SCARA = robot("scara")


@settings(max_examples=40, deadline=None)
@given(values_within_limits(SCARA), st.floats(-0.1, 0.1))
def test_scara_lift_moves_the_tool_only_vertically(q, lift):
    i = SCARA.joint_names.index("lift")
    q2 = q.copy()
    q2[i] = lift
    before = limb_points(SCARA, q, "wrist")[GRIPPER_TIP]
    after = limb_points(SCARA, q2, "wrist")[GRIPPER_TIP]
    assert_close(after - before, [0, 0, lift - q[i]])


@settings(max_examples=40, deadline=None)
@given(values_within_limits(SCARA), st.floats(-3.14, 3.14))
def test_scara_wrist_turns_the_tool_about_a_vertical_line_through_the_tip(q, wrist):
    i = SCARA.joint_names.index("wrist")
    q2 = q.copy()
    q2[i] = wrist
    before, after = limb_points(SCARA, q, "wrist"), limb_points(SCARA, q2, "wrist")
    assert_close(after[GRIPPER_TIP], before[GRIPPER_TIP])
    assert_close(after[:, 2], before[:, 2], what="heights keep under a turn about vertical")


def test_scara_arms_turn_about_vertical_axes_at_their_ends():
    # arm1 turns about the z axis through the base, arm2 about a vertical line 0.35 m out
    tip0 = limb_points(SCARA, np.zeros(4), "wrist")[GRIPPER_TIP]
    assert_close(tip0[:2], [0.7, 0.0])
    tip1 = limb_points(SCARA, [np.pi / 2, 0, 0, 0], "wrist")[GRIPPER_TIP]
    assert_close(tip1, [0.0, 0.7, tip0[2]])
    tip2 = limb_points(SCARA, [0, np.pi / 2, 0, 0], "wrist")[GRIPPER_TIP]
    assert_close(tip2, [0.35, 0.35, tip0[2]])


# -- hexapod ---------------------------------------------------------------------------
HEXAPOD = robot("hexapod")
LEGS = ("front_left", "middle_left", "rear_left", "rear_right", "middle_right", "front_right")


def test_hexapod_has_six_three_joint_legs_on_the_body():
    assert sorted(HEXAPOD.children("body")) == sorted(f"{leg}_coxa" for leg in LEGS)
    for leg in LEGS:
        assert HEXAPOD.children(f"{leg}_coxa") == (f"{leg}_femur",)
        assert HEXAPOD.children(f"{leg}_femur") == (f"{leg}_tibia",)
        assert HEXAPOD.children(f"{leg}_tibia") == ()


def feet(q=None) -> np.ndarray:
    pose = pose_of(HEXAPOD, q)
    return np.array([pose.points_of(HEXAPOD.index[f"{leg}_tibia"])[FOOT] for leg in LEGS])


def test_hexapod_stands_on_six_feet_on_the_ground():
    f = feet()
    assert_close(f[:, 2], np.zeros(6), atol=1e-6, what="foot heights")
    # the feet are spread evenly: same radius, 60 degrees apart, starting at 30 degrees
    radius = np.hypot(f[:, 0], f[:, 1])
    assert_close(radius, np.full(6, radius[0]), atol=1e-6)
    angles = np.degrees(np.arctan2(f[:, 1], f[:, 0])) % 360
    assert_close(angles, [30, 90, 150, 210, 270, 330], atol=1e-4)
    assert radius[0] > 0.25


def test_hexapod_coxa_swings_the_leg_about_its_vertical_hip_axis():
    q = HEXAPOD.joint_values()
    q2 = q.copy()
    q2[HEXAPOD.joint_names.index("front_left_coxa")] += 0.4
    f, f2 = feet(q), feet(q2)
    assert_close(f2[1:], f[1:], what="other feet")
    hip = np.array([0.12 * np.cos(np.radians(30)), 0.12 * np.sin(np.radians(30))])
    c, s = np.cos(0.4), np.sin(0.4)
    expected_xy = hip + np.array([[c, -s], [s, c]]) @ (f[0, :2] - hip)
    assert_close(f2[0, :2], expected_xy, atol=1e-9)
    assert_close(f2[0, 2], f[0, 2])


# -- seven-axis arm ----------------------------------------------------------------------
ARM7 = robot("arm7")


def test_arm7_axes_alternate_roll_and_pitch_on_a_vertical_line_at_zero():
    pose = pose_of(ARM7, np.zeros(7))
    axes = []
    for name in ARM7.joint_names:
        limb = ARM7.limb(name)
        p0, p1 = pose.points_of(ARM7.index[limb.parent])[list(limb.parent_points)]
        axes.append((p0, (p1 - p0) / np.linalg.norm(p1 - p0)))
    expected = [[0, 0, 1], [0, 1, 0]] * 3 + [[0, 0, 1]]
    assert_close([d for _, d in axes], expected)
    assert_close([p[:2] for p, _ in axes], np.zeros((7, 2)), what="axes on the z axis")
    assert_close([p[2] for p, _ in axes[1::2]], [0.34, 0.74, 1.14], what="pitch heights")
    tip = pose.points_of(ARM7.index["a7"])[GRIPPER_TIP]
    assert_close(tip, [0, 0, 1.34 + TOOL])


def twist_jacobian(assembly: Assembly, q, tool_limb: str) -> np.ndarray:
    """(6, J): each revolute axis (unit w through p, from the posed hinge points) moves
    the tool point at w x (tip - p) and turns it at w."""
    pose = pose_of(assembly, q)
    tip = pose.points_of(assembly.index[tool_limb])[GRIPPER_TIP]
    columns = []
    for name in assembly.joint_names:
        limb = assembly.limb(name)
        p0, p1 = pose.points_of(assembly.index[limb.parent])[list(limb.parent_points)]
        w = (p1 - p0) / np.linalg.norm(p1 - p0)
        columns.append(np.concatenate([np.cross(w, tip - p0), w]))
    return np.array(columns).T


@pytest.mark.parametrize("q", [None, [0.3, 0.8, -0.5, 1.1, 0.4, -0.7, 0.2]])
def test_arm7_is_redundant_one_motion_keeps_the_tool_still(q):
    q = ARM7.joint_values() if q is None else np.array(q)
    jac = twist_jacobian(ARM7, q, "a7")
    assert np.linalg.matrix_rank(jac, tol=1e-6) == 6
    null = np.linalg.svd(jac)[2][-1]  # the one direction the tool does not feel
    eps = 1e-4
    before = pose_of(ARM7, q)
    after = pose_of(ARM7, q + eps * null)
    g = ARM7.index["a7"]
    assert np.linalg.norm(after.transforms[g] - before.transforms[g]) < 1e-6
    elbow = ARM7.index["a4"]
    assert np.linalg.norm(after.transforms[elbow] - before.transforms[elbow]) > 1e-5


# -- gantry ---------------------------------------------------------------------------------
GANTRY = robot("gantry")
SLIDES = {"bridge": [1, 0, 0], "carriage": [0, 1, 0], "quill": [0, 0, 1]}
MOVED_BY = {
    "bridge": ("bridge", "carriage", "quill", "gripper"),
    "carriage": ("carriage", "quill", "gripper"),
    "quill": ("quill", "gripper"),
}


@settings(max_examples=30, deadline=None)
@given(values_within_limits(GANTRY), values_within_limits(GANTRY), st.sampled_from(sorted(SLIDES)))
def test_gantry_each_slide_moves_exactly_along_its_axis(q, other, slide):
    k = GANTRY.joint_names.index(slide)
    q2 = q.copy()
    q2[k] = other[k]
    shift = (q2[k] - q[k]) * np.array(SLIDES[slide], dtype=float)
    for limb in (lb.name for lb in GANTRY.limbs):
        before, after = limb_points(GANTRY, q, limb), limb_points(GANTRY, q2, limb)
        moved = shift if limb in MOVED_BY[slide] else np.zeros(3)
        assert_close(after - before, np.broadcast_to(moved, before.shape), what=limb)


def test_gantry_tool_point_is_the_slide_values_plus_the_home_offset():
    tips = [limb_points(GANTRY, q, "gripper")[GRIPPER_TIP] for q in ([0, 0, 0], [0.7, 0.6, -0.15])]
    # home: x 0.1 + 0.1 quill offset, y 0.1, z rail 0.6 + 0.03 - 0.35 quill - 0.12 tool
    assert_close(tips[0], [0.2, 0.1, 0.16])
    assert_close(tips[1] - tips[0], [0.7, 0.6, -0.15])


def test_puma_matches_the_shipped_book_chain():
    """robots/puma_book.chain.json (the book's chain, entered as printed) and the
    assembly agree on the tool transform and on the joint limits."""
    chain = load_chain(ROBOTS_DIR / "puma_book.chain.json")
    assert chain.joint_names == PUMA.joint_names
    assert_close(chain.limits, PUMA.joint_limits())
    q = np.random.default_rng(7).uniform(*PUMA.joint_limits().T, size=(20, 6))
    gripper = PUMA.index["gripper"]
    for row in q:
        T = pose_of(PUMA, row).transforms[gripper] @ _move(x=TOOL)
        assert_close(chain.forward(row), T)


def test_gantry_carriage_and_tool_stay_inside_the_frame_at_every_corner_of_travel():
    limits = GANTRY.joint_limits()
    corners = np.array(np.meshgrid(*limits, indexing="ij")).reshape(3, -1).T
    for q in corners:
        pose = pose_of(GANTRY, q)
        for limb in ("carriage", "quill", "gripper"):
            p = pose.points_of(GANTRY.index[limb])
            assert p[:, 0].min() >= 0 and p[:, 0].max() <= 1.0, (limb, q)
            assert p[:, 1].min() >= 0 and p[:, 1].max() <= 0.8, (limb, q)
            assert p[:, 2].min() >= 0, (limb, q)


def documented_hinges() -> list[tuple[str, str, int, int]]:
    """(part, label, primary, secondary) for every row of docs/library.md's hinge tables."""
    text = (PARTS_DIR.parent / "docs" / "library.md").read_text(encoding="utf-8")
    rows, part = [], None
    for line in text.splitlines():
        heading = re.match(r"### `(\w+)` \(", line)
        if heading:
            part = heading.group(1)
        row = re.match(r"\| (.+) \| \[(\d+), (\d+)\] \|$", line)
        if row and part:
            rows.append((part, row.group(1), int(row.group(2)), int(row.group(3))))
    return rows


def test_docs_list_a_hinge_for_every_part():
    assert {part for part, *_ in documented_hinges()} == {p.stem for p in PART_FILES}


@pytest.mark.parametrize(
    ("part", "label", "i", "j"),
    [pytest.param(*row, id=f"{row[0]}-{row[2]}-{row[3]}") for row in documented_hinges()],
)
def test_documented_hinge_runs_along_the_axis_its_label_names(part, label, i, j):
    ((sign, axis),) = re.findall(r"([+-])([xyz])\b", label)
    expected = np.zeros(3)
    expected["xyz".index(axis)] = 1.0 if sign == "+" else -1.0
    points = load_shape(PARTS_DIR / f"{part}.json").points
    d = points[j] - points[i]
    assert_close(d / np.linalg.norm(d), expected, what=f"{part} {label}")


def documented_joints() -> list[tuple[str, list[str]]]:
    """(robot, cells) for every row of docs/library.md's joint tables."""
    text = (PARTS_DIR.parent / "docs" / "library.md").read_text(encoding="utf-8")
    rows, name = [], None
    for line in text.splitlines():
        heading = re.match(r"### `robots/(\w+)\.json`", line)
        if heading:
            name = heading.group(1)
        cells = [c.strip() for c in line.strip("|").split("|")]
        if name and len(cells) == 7 and cells[2] in ("revolute", "prismatic", "fixed"):
            rows.append((name, cells))
    return rows


def test_docs_list_every_joint_of_every_library_robot():
    for name in LIBRARY_ROBOTS:
        documented = [cells[0] for robot_name, cells in documented_joints() if robot_name == name]
        assert documented == [lb.name for lb in robot(name).limbs if lb.parent is not None]


@pytest.mark.parametrize(
    ("name", "cells"), [pytest.param(n, c, id=f"{n}-{c[0]}") for n, c in documented_joints()]
)
def test_documented_joint_matches_the_file(name, cells):
    limb = robot(name).limb(cells[0])
    assert [cells[1], cells[2]] == [limb.shape, limb.joint]
    hinge = re.fullmatch(r"(\w+) \[(\d+), (\d+)\] -> \[(\d+), (\d+)\]", cells[3])
    assert hinge.group(1) == limb.parent
    assert [int(g) for g in hinge.groups()[1:]] == [*limb.parent_points, *limb.points]
    if limb.joint != "fixed":
        lo, hi = (float(x) for x in re.fullmatch(r"\[(.+), (.+)\]", cells[5]).groups())
        assert_close([lo, hi], limb.limits)
        value = re.fullmatch(r"([-\d.e]+)(?: \(([-\d.e]+)\))?", cells[6])
        assert_close(float(value.group(1)), limb.value, atol=5e-4)
        assert_close(float(value.group(2) or 0.0), limb.datum, atol=5e-4)
