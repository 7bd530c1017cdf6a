"""Coordinated joint-space moves: every limit kept, all axes together, at rest at
both ends; durations against closed forms worked out here; keyframe sequences
and export."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.engine.csv_table import csv_column, csv_name_unit, joint_units
from app.engine.errors import ModelError
from app.engine.files import assembly_to_dict, save_assembly
from app.engine.resources import ROBOTS_DIR
from app.engine.tolerances import TOL as TOLERANCES
from app.formats import assembly_from_dict, load_assembly
from app.motion.coordinated import axis_limits, plan_joint_move, plan_motion, plan_move
from app.motion.trajectory import rest_to_rest
from tests.helpers import assert_close
from tests.motion_robots import planar_arm

TOL = 1e-9
TOL_LENGTH = TOLERANCES.length


def trapezoid_time(d: float, v: float, a: float) -> float:
    """Minimum rest-to-rest time over distance d: cruise if v²/a <= d, else a triangle."""
    return d / v + v / a if v * v / a <= d else 2 * math.sqrt(d / a)


def assert_within_limits(plan, limits, *, jerk: bool):
    """Mean-value bounds between samples (exact for a continuous velocity and, with
    jerk, acceleration) and the sampled values themselves."""
    dt = np.diff(plan.times)[:, None]
    v, a, j = limits.T
    slack = 1 + TOL
    assert np.all(np.abs(np.diff(plan.positions, axis=0)) <= v * dt * slack + TOL)
    assert np.all(np.abs(np.diff(plan.velocities, axis=0)) <= a * dt * slack + TOL)
    assert np.all(np.abs(plan.velocities) <= v * slack)
    assert np.all(np.abs(plan.accelerations) <= a * slack)
    if jerk:
        assert np.all(np.abs(np.diff(plan.accelerations, axis=0)) <= j * dt * slack + TOL)
    # velocities are the derivative of the positions (trapezoid rule, kinks allowed)
    mean_v = (plan.velocities[1:] + plan.velocities[:-1]) / 2
    assert np.all(np.abs(np.diff(plan.positions, axis=0) / dt - mean_v) <= a * dt + TOL)


joint_count = st.integers(1, 6)


@st.composite
def moves(draw):
    n = draw(joint_count)
    value = st.floats(-3, 3)
    q0 = np.array(draw(st.lists(value, min_size=n, max_size=n)))
    q1 = np.array(draw(st.lists(value, min_size=n, max_size=n)))
    lim = np.array([[draw(st.floats(0.1, 5)), draw(st.floats(0.1, 20)), draw(st.floats(0.5, 200))]
                    for _ in range(n)])
    return q0, q1, lim


@settings(max_examples=80, deadline=None)
@given(move=moves(), profile=st.sampled_from(["trapezoid", "scurve"]))
def test_every_joint_move_keeps_every_limit_and_all_axes_arrive_together(move, profile):
    q0, q1, lim = move
    names = [f"j{i}" for i in range(len(q0))]
    plan = plan_joint_move(names, q0, q1, lim, profile=profile, dt=0.005)
    assert_close(plan.positions[0], q0, atol=TOL)
    assert_close(plan.positions[-1], q1, atol=TOL)
    assert_close(plan.velocities[[0, -1]], np.zeros((2, len(q0))), atol=TOL)
    if profile == "scurve":
        assert_close(plan.accelerations[[0, -1]], np.zeros((2, len(q0))), atol=TOL)
    assert_within_limits(plan, lim, jerk=profile == "scurve")
    # One straight line in joint space: every axis the same share of its way.
    delta = q1 - q0
    moving = np.abs(delta) > 1e-6
    if moving.any():
        share = (plan.positions[:, moving] - q0[moving]) / delta[moving]
        assert_close(share, np.repeat(share[:, :1], moving.sum(), axis=1), atol=1e-7)
        # nobody arrives early: each moving axis is still short of its goal before the end
        assert np.all(share[:-1] < 1 - 1e-12)
        # the move is no shorter than the slowest axis alone would need
        alone = max(trapezoid_time(abs(d), v, a) for d, (v, a, _) in
                    zip(delta[moving], lim[moving], strict=True))
        assert plan.duration >= alone * (1 - 1e-9)


@settings(max_examples=60, deadline=None)
@given(move=moves())
def test_trapezoid_duration_is_the_fastest_for_the_tightest_axis_limits(move):
    q0, q1, lim = move
    delta = np.abs(q1 - q0)
    moving = delta > TOL_LENGTH  # shorter moves ride along and limit nothing
    plan = plan_joint_move(["j"] * len(q0), q0, q1, lim)
    if not moving.any():
        assert plan.duration == 0
        return
    V = np.min(lim[moving, 0] / delta[moving])
    A = np.min(lim[moving, 1] / delta[moving])
    assert plan.duration == pytest.approx(trapezoid_time(1.0, V, A), rel=1e-9)


@settings(max_examples=80, deadline=None)
@given(move=moves(), profile=st.sampled_from(["trapezoid", "scurve"]))
def test_the_limiting_axis_is_at_its_limit(move, profile):
    q0, q1, lim = move
    plan = plan_joint_move(["j"] * len(q0), q0, q1, lim, profile=profile, dt=0.01)
    for kind, column, values in (("speed", 0, plan.velocities),
                                 ("acceleration", 1, plan.accelerations)):
        rows = np.flatnonzero(plan.limit_kind[:-1] == kind)  # at the end, at rest
        who = plan.limiting[rows]
        assert np.all(np.abs(values[rows, who]) >= lim[who, column] * (1 - 1e-6))


def test_one_axis_trapezoid_and_s_curve_against_hand_worked_times():
    lim = np.array([[2.0, 4.0, 8.0]])
    # 3 rad at 2 rad/s, 4 rad/s²: 0.5 s up, 0.5 s down, 1 m covered there, 1 s cruise
    plan = plan_joint_move(["j"], [0.0], [3.0], lim)
    assert plan.duration == pytest.approx(3 / 2 + 2 / 4)
    i = np.searchsorted(plan.times, 0.25)
    assert plan.velocities[i, 0] == pytest.approx(4 * plan.times[i])
    # S-curve reaching every limit: T = D/V + V/A + A/J
    assert plan_joint_move(["j"], [0.0], [3.0], lim, profile="scurve").duration == (
        pytest.approx(3 / 2 + 2 / 4 + 4 / 8))
    # jerk alone limits a short move: T = (32 D / J)^(1/3)
    short = rest_to_rest(0.01, 100.0, 100.0, 8.0)
    assert short.duration == pytest.approx((32 * 0.01 / 8) ** (1 / 3))
    # a very large jerk limit tends to the trapezoid
    assert rest_to_rest(3.0, 2.0, 4.0, 1e9).duration == pytest.approx(2.0, rel=1e-6)


def test_a_move_to_where_it_already_is_takes_no_time():
    plan = plan_joint_move(["a", "b"], [1.0, 2.0], [1.0, 2.0], np.ones((2, 3)))
    assert plan.duration == 0 and len(plan.times) == 1
    assert plan.limiting_names() == [None]


def test_limits_come_from_the_drives():
    arm = planar_arm()
    lim = axis_limits(arm)
    for k, name in enumerate(arm.joint_names):
        d = arm.limb(name).drive
        assert lim[k, 0] == pytest.approx(d.speed_fraction * d.figures()["top_speed"])
        assert lim[k, 1] == pytest.approx((1 - d.speed_fraction) * d.figures()["max_acceleration"])
    # a gear of 100 on a 6000 rpm motor: 60 rpm = 2 pi rad/s at the joint, half of it planned
    assert lim[0, 0] == pytest.approx(math.pi)


def test_keyframe_sequence_stops_at_each_keyframe():
    arm = planar_arm()
    plan = plan_motion(arm, ["a", "b", "c"], profile="scurve")
    one = plan_move(arm, "a", "b", profile="scurve")
    two = plan_move(arm, "b", "c", profile="scurve")
    assert plan.duration == pytest.approx(one.duration + two.duration)
    assert [(s.start, s.goal) for s in plan.segments] == [("a", "b"), ("b", "c")]
    for s, name in zip(plan.segments, ["b", "c"], strict=True):
        k = np.flatnonzero(np.isclose(plan.times, s.t1))[0]
        assert_close(plan.positions[k], arm.keyframe(name), atol=TOL)
        assert_close(plan.velocities[k], np.zeros(2), atol=TOL)
    assert np.all(np.diff(plan.times) > 0)
    assert_within_limits(plan, axis_limits(arm), jerk=True)


def test_csv_and_json_export_hold_the_samples():
    arm = planar_arm()
    plan = plan_move(arm, "a", "b")
    rows = list(csv.reader(io.StringIO(plan.to_csv())))
    assert rows[0] == ["time [s]", "shoulder_position [rad]", "elbow_position [rad]",
                       "shoulder_velocity [rad/s]", "elbow_velocity [rad/s]", "limiting", "limit"]
    assert len(rows) == len(plan.times) + 1
    table = np.array([[float(x) for x in r[:5]] for r in rows[1:]])
    assert_close(table[:, 0], plan.times, atol=0)
    assert_close(table[:, 1:3], plan.positions, atol=0)
    assert_close(table[:, 3:5], plan.velocities, atol=0)
    assert {r[5] for r in rows[1:]} <= {"shoulder", "elbow"}
    data = json.loads(json.dumps(plan.to_dict(), allow_nan=False))
    assert data["format"] == "robot-builder.motion"
    assert data["joints"] == ["shoulder", "elbow"]
    assert data["limits"]["elbow"]["jerk"] is None  # a trapezoid has no jerk limit
    assert_close(data["positions"], plan.positions, atol=0)
    assert data["segments"][0]["start"] == "a" and data["segments"][0]["t1"] == plan.duration


@pytest.mark.parametrize("linear", [False, True])
def test_csv_units_follow_each_joints_kind(linear):
    """SCARA: a prismatic lift among revolute joints; its column says metres, the
    others radians, in joint and straight-line moves and joined keyframe sequences."""
    scara = load_assembly(ROBOTS_DIR / "scara.json")
    kind = "linear" if linear else "joint"
    plan = plan_motion(scara, [("pick", kind), ("place", kind), ("pick", kind)])
    header = next(csv.reader(io.StringIO(plan.to_csv())))
    units = dict(map(csv_name_unit, header))
    joints = {lb.name: lb.joint for lb in scara.limbs if lb.movable}
    assert set(joints.values()) == {"revolute", "prismatic"}
    assert units.pop("time") == "s"
    for name, joint in joints.items():
        position = "m" if joint == "prismatic" else "rad"
        assert units.pop(f"{name}_position") == position
        assert units.pop(f"{name}_velocity") == f"{position}/s"
    assert units == {"limiting": None, "limit": None}
    assert joint_units(scara) == tuple(
        "m" if joints[n] == "prismatic" else "rad" for n in scara.joint_names)
    # the JSON export says the same (it said no unit at all)
    said = json.loads(json.dumps(plan.to_dict()))["units"]
    assert said["time"] == "s" and ("tool" in said) == linear
    for name, joint in joints.items():
        u = "m" if joint == "prismatic" else "rad"
        assert (said["positions"][name], said["velocities"][name],
                said["accelerations"][name]) == (u, f"{u}/s", f"{u}/s^2")
        assert said["limits"][name] == {"speed": f"{u}/s", "acceleration": f"{u}/s^2",
                                        "jerk": f"{u}/s^3"}


def test_a_plan_of_bare_joint_names_has_no_csv():
    plan = plan_joint_move(["a", "b"], [0.0, 0.0], [1.0, 1.0], np.ones((2, 3)))
    with pytest.raises(ModelError, match="does not know its joints' units"):
        plan.to_csv()
    assert plan.to_dict()["units"] == {"time": "s"}  # no joint unit it does not know


@given(st.text(min_size=1, max_size=20), st.sampled_from(["s", "rad", "m/s", "m^3"]))
def test_a_csv_header_reads_back_as_its_name_and_unit(name, unit):
    """Any name, spaces and brackets included, comes back with its unit; a bare
    name (no unit) comes back alone unless it ends like a unit itself."""
    assert csv_name_unit(csv_column(name, unit)) == (name, unit)
    if not name.endswith("]"):
        assert csv_name_unit(csv_column(name, None)) == (name, None)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda a: plan_move(a, "a", "nowhere"), "no keyframe 'nowhere'"),
        (lambda a: plan_move(a, "a", "b", profile="sine"), "unknown profile 'sine'"),
        (lambda a: plan_move(a, "a", [0.0]), "a pose must be 2 finite joint values"),
        (lambda a: plan_motion(a, ["a"]), "at least two keyframes"),
        (lambda a: plan_motion(a, [("a", "joint"), ("b", "fly")]), "unknown kind 'fly'"),
        (lambda a: plan_move(a, "a", "b", dt=0), "dt must be above zero"),
        (lambda a: plan_move(a, "a", "b", limits=np.ones((3, 3))), "limits must be 2 rows"),
    ],
)
def test_bad_requests_are_refused_with_a_sentence(call, words):
    with pytest.raises(ModelError) as e:
        call(planar_arm())
    assert words in str(e.value)


def test_a_joint_without_a_drive_needs_default_limits():
    arm = planar_arm()
    bare = arm.with_limbs([l if l.name != "elbow" else l.__class__(**{**vars(l), "drive": None})
                           for l in arm.limbs])
    with pytest.raises(ModelError, match="limb 'elbow' has no drive"):
        axis_limits(bare)
    lim = axis_limits(bare, speed=1.0, acceleration=2.0)
    assert lim[1].tolist() == [1.0, 2.0, 4 * 2.0**2 / 1.0]
    assert lim[0].tolist() == axis_limits(arm)[0].tolist()


def test_keyframes_outside_limits_or_on_unknown_limbs_are_refused():
    with pytest.raises(ModelError, match="keyframe 'x': 'wrist' is not a movable limb"):
        planar_arm(keyframes={"x": {"wrist": 0.0}})
    arm = planar_arm()
    limited = arm.with_keyframes({"ok": {"elbow": 0.5}}).with_limbs(
        [l if l.name != "elbow" else l.__class__(**{**vars(l), "limits": (-1.0, 1.0)})
         for l in arm.limbs])
    with pytest.raises(ModelError,
                       match=r"keyframe 'far': limb 'elbow' value 2 rad \(114.6°\) is outside"):
        limited.with_keyframes({"far": {"elbow": 2.0}})
    assert limited.keyframe("ok").tolist() == [0.0, 0.5]  # shoulder keeps its value


def test_drives_and_keyframes_survive_a_save_and_load(tmp_path):
    arm = planar_arm()
    save_assembly(arm, tmp_path / "arm.json")
    again = load_assembly(tmp_path / "arm.json", library=None)
    assert again.keyframes == arm.keyframes
    assert [lb.drive for lb in again.limbs] == [lb.drive for lb in arm.limbs]
    data = json.loads((tmp_path / "arm.json").read_text())
    assert data["keyframes"]["b"] == {"shoulder": 1.2, "elbow": 0.4}
    assert data["limbs"][1]["drive"]["mechanism"] == "gear"


def test_an_unknown_field_in_a_drive_or_a_bad_keyframes_block_names_the_limb(tmp_path):
    data = assembly_to_dict(planar_arm())
    data["limbs"][2]["drive"]["turbo"] = True
    with pytest.raises(ModelError, match="limb 'elbow': drive: unknown field 'turbo'"):
        assembly_from_dict(data, library=None)
    data = assembly_to_dict(planar_arm())
    data["keyframes"] = ["a", "b"]
    with pytest.raises(ModelError, match="keyframes must be an object of named poses"):
        assembly_from_dict(data, library=None)
    data = assembly_to_dict(planar_arm())
    data["limbs"][1]["drive"]["mechanism"] = "screw"
    data["limbs"][1]["drive"]["lead"] = 0.005
    with pytest.raises(ModelError, match="limb 'shoulder': drive mechanism 'screw' does not suit"):
        assembly_from_dict(data, library=None)


def test_removing_a_joint_drops_it_from_the_keyframes():
    arm = planar_arm()
    fewer = arm.with_limbs(arm.limbs[:2])
    assert fewer.keyframes["b"] == {"shoulder": 1.2}
    assert arm.keyframes["b"] == {"shoulder": 1.2, "elbow": 0.4}  # the old one is untouched
