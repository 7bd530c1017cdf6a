"""Motors from the motion, hand-worked on a planar two-link arm: the torques of the
closed-form 2R dynamics along a planned move, through each gear (ratio, efficiency,
rotor inertia) to the motor, against the torque–speed line; an overload found at its
time and joint; the command's table, JSON and exit code."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli.main import main
from app.engine.files import assembly_from_dict, assembly_to_dict
from app.motion.coordinated import plan_motion
from app.motion.loads import motion_loads
from tests.helpers import assert_close

L1, L2, LC1, LC2, M1, M2, I1, I2, G = 0.5, 0.4, 0.25, 0.2, 3.0, 2.0, 0.02, 0.01, 9.81
MOTOR = {"voltage": 48, "stall_torque": 2.0, "no_load_rpm": 3000, "resistance": 1.0,
         "rotor_inertia": 1e-4}


def link(length: float, lc: float, m: float, inertia: float) -> dict:
    """Points 0, 1: the hinge (along y); 2, 3: the next hinge at ``length`` along x."""
    return {"points": [[0, 0, 0], [0, 1, 0], [length, 0, 0], [length, 1, 0]],
            "lines": [[0, 2]],
            "inertial": {"mass": m, "com": [lc, 0, 0],
                         "inertia": [inertia, inertia, inertia, 0, 0, 0]}}


def arm(stall: float = 2.0, sized: bool = True) -> object:
    """Both joints about +y; R_y(q) x = cos q x + sin q (-z), so in the plane
    (x, -z) the angles are the textbook's, and gravity +z is 'down' (-e2). ``sized``:
    each drive's load is above the joint's largest inertia (1.2 and 0.09 kg m², the
    rest left for the coupling) and its standing torque the largest gravity torque
    (what the planner keeps within); otherwise a token load and no gravity, the way
    a drive sized axis by axis is."""
    motor = dict(MOTOR, stall_torque=stall)
    load1, stand1 = (2.0, 21.1) if sized else (0.1, 0.0)
    load2, stand2 = (0.2, 3.93) if sized else (0.02, 0.0)
    return assembly_from_dict({
        "name": "two-link", "gravity": [0, 0, G],
        "shapes": {"base": {"points": [[0, 0, 0], [0, 1, 0]], "lines": [[0, 1]]},
                   "upper": link(L1, LC1, M1, I1), "fore": link(L2, LC2, M2, I2)},
        "limbs": [
            {"name": "base", "shape": "base"},
            {"name": "upper", "shape": "upper", "parent": "base", "parent_points": [0, 1],
             "points": [0, 1], "drive": {"motor": motor, "ratio": 50, "efficiency": 0.8,
                                         "load": load1, "standing": stand1}},
            {"name": "fore", "shape": "fore", "parent": "upper", "parent_points": [2, 3],
             "points": [0, 1], "drive": {"motor": MOTOR, "ratio": 30, "efficiency": 0.9,
                                         "load": load2, "standing": stand2}},
        ],
        "keyframes": {"a": {"upper": -0.3, "fore": 0.2}, "b": {"upper": 1.1, "fore": 1.4}},
    }, library=None)


def textbook(q, qd, qdd):
    """τ of the planar 2R arm (masses at lc along each link, inertias I about them)."""
    q1, q2 = q.T
    c1, c2, s2, c12 = np.cos(q1), np.cos(q2), np.sin(q2), np.cos(q1 + q2)
    m11 = M1 * LC1**2 + I1 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    h = M2 * L1 * LC2 * s2
    d1, d2 = qd.T
    a1, a2 = qdd.T
    t1 = m11 * a1 + m12 * a2 - h * (2 * d1 * d2 + d2**2) + (M1 * LC1 + M2 * L1) * G * c1 \
        + M2 * LC2 * G * c12
    t2 = m12 * a1 + m22 * a2 + h * d1**2 + M2 * LC2 * G * c12
    return np.column_stack([t1, t2]), np.column_stack([m11, np.full_like(m11, m22)])


def test_the_two_link_report_by_hand():
    a = arm()
    plan = plan_motion(a, ["a", "b"], dt=0.002)
    report = motion_loads(a, plan)
    tau, mjj = textbook(plan.positions, plan.velocities, plan.accelerations)
    assert_close(report.torques, tau, atol=1e-9)
    ratio, eta = np.array([50.0, 30.0]), np.array([0.8, 0.9])
    motor_tau = tau / (ratio * eta) + 1e-4 * plan.accelerations * ratio
    motor_speed = plan.velocities * ratio
    assert_close(report.motor_torques, motor_tau, atol=1e-9)
    assert_close(report.motor_speeds, motor_speed, atol=1e-9)
    w0 = 3000 * 2 * np.pi / 60
    line = 2.0 * (1 - np.abs(motor_speed) / w0)
    t = plan.times
    for k, j in enumerate(report.joints):
        assert j.peak_torque == pytest.approx(np.abs(tau[:, k]).max(), abs=1e-9)
        assert j.rms_torque == pytest.approx(
            np.sqrt(np.trapezoid(tau[:, k] ** 2, t) / t[-1]), abs=1e-9)
        assert j.motor_peak_torque == pytest.approx(np.abs(motor_tau[:, k]).max(), abs=1e-9)
        assert j.motor_peak_speed == pytest.approx(np.abs(motor_speed[:, k]).max(), abs=1e-9)
        assert j.torque_margin == pytest.approx((line - np.abs(motor_tau))[:, k].min(), abs=1e-9)
        assert j.speed_margin == pytest.approx(w0 - np.abs(motor_speed[:, k]).max(), abs=1e-9)
        assert j.inertia_ratio == pytest.approx(
            mjj[:, k].max() / ratio[k] ** 2 / eta[k] / 1e-4, rel=1e-9)
        assert j.first_overload is None
    assert not report.overloaded and report.massless == ()  # the base stands on the world


def test_a_weak_motor_overloads_where_gravity_needs_more():
    """Holding the arm out at 'a' needs (m1 lc1 + m2 l1) g cos q1 + ... ≈ 15 N m at the
    shoulder; 0.2 N m x 50 x 0.8 = 8 N m does not hold it: an overload from the start."""
    a = arm(stall=0.2, sized=False)
    plan = plan_motion(a, ["a", "b"], dt=0.002)
    report = motion_loads(a, plan)
    assert report.first_overload == (0.0, "upper")
    assert report.joints[0].torque_margin < 0 and report.joints[1].first_overload is None
    # the overload ends once the arm is high enough (cos q1 small): the first time is 0
    over = np.abs(report.motor_torques[:, 0]) > 0.2 * (1 - np.abs(report.motor_speeds[:, 0])
                                                      / (3000 * 2 * np.pi / 60))
    assert over[0] and not over.all()


def test_the_command(tmp_path, capsys):
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(assembly_to_dict(arm())))
    assert main(["loads", str(path), "--from", "a", "--to", "b"]) == 0
    out = capsys.readouterr().out
    assert "no joint is overloaded" in out and "upper" in out
    weak = tmp_path / "weak.json"
    weak.write_text(json.dumps(assembly_to_dict(arm(stall=0.2, sized=False))))
    assert main(["loads", str(weak), "--from", "a", "--to", "b", "--json"]) == 2
    data = json.loads(capsys.readouterr().out)
    assert data["overloaded"] and data["first_overload"] == {"time": 0.0, "joint": "upper"}
    assert main(["loads", str(weak), "--from", "a", "--to", "nowhere"]) == 1
    assert "no keyframe 'nowhere'" in capsys.readouterr().err
