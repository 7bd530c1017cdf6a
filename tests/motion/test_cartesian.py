"""Straight-line moves of the tool: on the line by forward kinematics at every
sample (a hand-worked planar arm, and the Puma posed by app.engine.pose), every axis
within its limits, slowed near a singularity and refused through one."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from app.engine.errors import ModelError
from app.engine.files import ROBOTS_DIR
from app.engine.pose import pose_batch
from app.engine.rotations import rotation_vector
from app.formats import load_assembly
from app.motion.cartesian import LinearOptions, plan_linear_move
from app.motion.coordinated import axis_limits, plan_move
from tests.helpers import assert_close
from tests.motion_robots import planar_arm, planar_ik, planar_tip

# The planner aims at 98% of each limit; sampled finite differences may add a little.
FD_SLACK = 1.01


def distance_from_segment(points, a, b):
    d = (b - a) / np.linalg.norm(b - a)
    rel = points - a
    along = rel @ d
    assert np.all(along >= -1e-9) and np.all(along <= np.linalg.norm(b - a) + 1e-9)
    return np.linalg.norm(rel - np.outer(along, d), axis=1)


def check_limits(plan, limits, *, jerk=False):
    dt = np.diff(plan.times)[:, None]
    v, a, j = limits.T
    assert np.all(np.abs(plan.velocities) <= v * (1 + 1e-9))
    assert np.all(np.abs(plan.accelerations) <= a * FD_SLACK)
    assert np.all(np.abs(np.diff(plan.positions, axis=0)) <= v * dt * FD_SLACK)
    assert np.all(np.abs(np.diff(plan.velocities, axis=0)) <= a * dt * FD_SLACK)
    if jerk:
        assert np.all(np.abs(np.diff(plan.accelerations, axis=0)) <= j * dt * FD_SLACK)
    # velocities are the derivative of positions
    mean_v = (plan.velocities[1:] + plan.velocities[:-1]) / 2
    assert np.all(np.abs(np.diff(plan.positions, axis=0) / dt - mean_v) <= a * dt + 1e-9)


def check_line(plan, tip, q0, q1):
    """The tool by hand at every sample: on the segment, from start to goal, at rest."""
    points = tip(plan.positions)
    a, b = tip(q0)[0], tip(q1)[0]
    assert np.max(distance_from_segment(points, a, b)) < 1e-9
    assert_close(points[[0, -1]], np.stack([a, b]), atol=1e-9)
    assert_close(plan.tool, points, atol=1e-9)
    assert_close(plan.positions[[0, -1]], np.stack([q0, q1]), atol=1e-9)
    assert_close(plan.velocities[[0, -1]], np.zeros((2, len(q0))), atol=1e-9)
    # the tool never turns back along the line
    along = (points - a) @ (b - a)
    assert np.all(np.diff(along) >= -1e-12)


@pytest.mark.parametrize("profile", ["trapezoid", "scurve"])
def test_planar_arm_tool_stays_on_its_line_within_limits(profile):
    arm = planar_arm()
    q0, q1 = np.array(planar_ik(1.2, -0.6)), np.array(planar_ik(1.2, 0.6))
    plan = plan_move(arm, q0, q1, linear=True, profile=profile)
    check_line(plan, planar_tip, q0, q1)
    check_limits(plan, axis_limits(arm), jerk=profile == "scurve")


def test_the_limiting_axis_changes_along_the_line_and_is_at_its_limit():
    arm = planar_arm()
    q0, q1 = np.array(planar_ik(1.2, -0.6)), np.array(planar_ik(1.2, 0.6))
    plan = plan_move(arm, q0, q1, linear=True)
    lim = axis_limits(arm)
    runs = [r for r in plan.limiting_runs() if r[2] is not None]
    assert {who for _, _, who, _ in runs} == {"shoulder", "elbow"}
    assert {kind for *_, kind in runs} == {"speed", "acceleration"}
    # the phase-plane speed is the greatest allowed: where speed limits, an axis is at it
    rows = np.flatnonzero(plan.limit_kind == "speed")
    who = plan.limiting[rows]
    assert np.all(np.abs(plan.velocities[rows, who]) >= 0.95 * lim[who, 0])
    # and faster than the S-curve's constant limits
    assert plan.duration < plan_move(arm, q0, q1, linear=True, profile="scurve").duration


@settings(max_examples=12, deadline=None)
@given(
    r0=st.floats(0.5, 1.7), a0=st.floats(-math.pi, math.pi),
    r1=st.floats(0.5, 1.7), a1=st.floats(-math.pi, math.pi),
    profile=st.sampled_from(["trapezoid", "scurve"]),
    speeds=st.tuples(st.floats(0.2, 5), st.floats(0.2, 5)),
    accels=st.tuples(st.floats(0.5, 50), st.floats(0.5, 50)),
)
def test_random_lines_in_the_planar_arms_reach(r0, a0, r1, a1, profile, speeds, accels):
    p0 = np.array([r0 * math.cos(a0), r0 * math.sin(a0)])
    p1 = np.array([r1 * math.cos(a1), r1 * math.sin(a1)])
    # keep the whole line well inside the annulus of reach (0.2 m to 1.8 m)
    t = np.clip(-p0 @ (p1 - p0) / max((p1 - p0) @ (p1 - p0), 1e-12), 0, 1)
    assume(np.linalg.norm(p0 + t * (p1 - p0)) > 0.5 and np.linalg.norm(p1 - p0) > 0.05)
    q0, q1 = np.array(planar_ik(*p0)), np.array(planar_ik(*p1))
    # the keyframe the line reaches: the shoulder turns by the angle the line sweeps (< pi)
    polar0, polar1 = math.atan2(p0[1], p0[0]), math.atan2(p1[1], p1[0])
    q1[0] += (polar1 - polar0 + math.pi) % (2 * math.pi) - math.pi - (polar1 - polar0)
    limits = np.column_stack([speeds, accels, 4 * np.square(accels) / np.array(speeds)])
    plan = plan_move(planar_arm(), q0, q1, linear=True, profile=profile, limits=limits)
    check_line(plan, planar_tip, q0, q1)
    check_limits(plan, limits, jerk=profile == "scurve")


def test_a_line_through_a_singularity_is_refused_and_says_where():
    arm = planar_arm(1.0, 1.0)  # equal links fold onto the base at the origin
    q0 = planar_ik(0.5, 0.0, 1.0, 1.0)
    q1 = planar_ik(-0.5, 0.0, 1.0, 1.0)
    with pytest.raises(ModelError, match="singularity at 50% of the line") as e:
        plan_move(arm, q0, q1, linear=True)
    assert "tool at [" in str(e.value)


def test_a_line_near_a_singularity_is_slowed_not_jumped():
    arm = planar_arm(1.0, 1.0)
    q0, q1 = np.array(planar_ik(0.5, 0.05, 1, 1)), np.array(planar_ik(-0.5, 0.05, 1, 1))
    plan = plan_move(arm, q0, q1, linear=True)
    tip = lambda q: planar_tip(q, 1.0, 1.0)  # noqa: E731
    check_line(plan, tip, q0, q1)
    check_limits(plan, axis_limits(arm))
    speed = np.linalg.norm(np.diff(plan.tool, axis=0), axis=1) / np.diff(plan.times)
    x = plan.tool[1:, 0]
    assert speed[np.abs(x) < 0.02].max() < 0.2 * speed.max()
    # the joints stay continuous however fast the shoulder swings round
    assert np.abs(np.diff(plan.positions, axis=0)).max() < 0.2


def test_a_line_to_the_other_elbow_is_refused():
    q0 = planar_ik(1.2, -0.3, elbow=1.0)
    q1 = planar_ik(1.2, 0.3, elbow=-1.0)
    with pytest.raises(ModelError, match="ends in another arm configuration"):
        plan_move(planar_arm(), q0, q1, linear=True)


def puma_tool(assembly):
    """The gripper's last point posed by app.engine.pose: (N, J) -> (N, 4, 4) tool frames."""
    i = assembly.index["gripper"]
    point = assembly.shapes[assembly.limbs[i].shape].points[-1]

    def frames(q):
        T = pose_batch(assembly, np.atleast_2d(q))[:, i].copy()
        T[:, :3, 3] += T[:, :3, :3] @ point
        return T

    return frames


@pytest.mark.parametrize("profile", ["trapezoid", "scurve"])
def test_puma_moves_its_tool_in_a_line_turning_evenly_about_one_axis(profile):
    puma = load_assembly(ROBOTS_DIR / "puma.json")
    plan = plan_move(puma, "home", "work", linear=True, profile=profile)
    q0, q1 = puma.keyframe("home"), puma.keyframe("work")
    frames = puma_tool(puma)
    check_line(plan, lambda q: frames(q)[:, :3, 3], q0, q1)
    check_limits(plan, axis_limits(puma), jerk=profile == "scurve")
    T = frames(plan.positions)
    R0, R1 = T[0, :3, :3], T[-1, :3, :3]
    total = rotation_vector(R1 @ R0.T)
    turned = rotation_vector(T[:, :3, :3] @ R0.T)
    along = turned @ total / np.linalg.norm(total)
    assert_close(turned, np.outer(along, total / np.linalg.norm(total)), atol=1e-9)
    s = (T[:, :3, 3] - T[0, :3, 3]) @ (T[-1, :3, 3] - T[0, :3, 3])
    s /= s[-1]
    # the turn keeps pace with the travel: the same share of each at every sample
    assert_close(along / np.linalg.norm(total), s, atol=1e-9)


def test_scara_line_ends_at_its_keyframe_with_the_wrist_turned():
    scara = load_assembly(ROBOTS_DIR / "scara.json")
    plan = plan_move(scara, "pick", "place", linear=True)
    assert_close(plan.positions[-1], scara.keyframe("place"), atol=1e-9)
    check_limits(plan, axis_limits(scara))
    d = distance_from_segment(plan.tool, plan.tool[0], plan.tool[-1])
    assert d.max() < 1e-9


@pytest.mark.parametrize("robot, start, goal", [("puma", "home", "work"),
                                                ("scara", "pick", "place")])
def test_where_nothing_moves_no_axis_limits(robot, start, goal):
    """An S-curve line starts and ends at rest (no speed, no acceleration): no joint is
    named as limiting there (it named the first joint's speed: "waist speed 0-0 s")."""
    a = load_assembly(ROBOTS_DIR / f"{robot}.json")
    plan = plan_move(a, start, goal, linear=True, profile="scurve")
    lim = axis_limits(a)
    used = np.maximum(np.abs(plan.velocities) / lim[:, 0],
                      np.abs(plan.accelerations) / lim[:, 1]).max(axis=1)
    still = used <= 1e-9
    assert still[0]  # at rest at the start
    assert np.all(plan.limiting[still] == -1) and np.all(plan.limit_kind[still] == "")
    assert np.all(plan.limiting[~still] >= 0)  # and wherever anything moves, one limits
    runs = [r for r in plan.limiting_runs() if r[2] is not None]
    assert runs[0][0] > 0 and all(t1 > t0 for t0, t1, _, _ in runs)


def test_a_line_of_no_length_is_a_plan_at_rest():
    plan = plan_move(planar_arm(), "a", "a", linear=True)
    assert plan.duration == 0 and plan.limiting_names() == [None]


def test_a_tool_on_an_unknown_limb_is_refused():
    arm = planar_arm()
    with pytest.raises(ModelError, match="no limb 'hand'"):
        plan_move(arm, "a", "b", linear=True, tool="hand")


def test_linear_options_are_the_line_planners_own_options():
    own = {
        name for name, p in inspect.signature(plan_linear_move).parameters.items()
        if p.kind is p.KEYWORD_ONLY
    }
    assert set(LinearOptions.__annotations__) == own - {"profile", "dt"}
