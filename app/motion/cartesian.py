"""Straight-line moves of the tool, as fast as the axes allow.

The tool is a point on a limb (:class:`app.kinematics.jacobian.Tool`; by default the last
limb's last point). A linear move takes the tool point from where it is at
pose q0 to where it is at q1 along the straight line between them, the
tool's orientation turning evenly about one axis (slerp) when it is tracked.
Orientation is tracked when the robot has six or more joints; with fewer,
only the position is, and the spare axes move evenly from q0 towards q1 (a
null-space pull), so the move ends at q1.

1. Path. q(s) for s in [0, 1] is followed step by step by Newton's method on
   the tool error (pseudo-inverse of the geometric Jacobian of
   :mod:`app.kinematics.jacobian`), from the previous answer, so the arm keeps its
   configuration. Steps halve wherever a joint would move more than
   MAX_JOINT_STEP. A line that leaves reach or the joint limits, needs a jump
   of the joints, or meets a singularity (condition number above
   ``SINGULAR_CONDITION`` over the rank a regular pose has) is refused, and
   the message says where.
2. Speed. With ``x = (ds/dt)²`` and ``u = d²s/dt²``, axis i moves at
   ``q_i' sqrt(x)`` and accelerates at ``q_i' u + q_i'' x`` (' is d/ds), so
   its limits bound x and, for each x, u. The fastest x(s) under these bounds
   is found by a forward pass at the greatest u and a backward pass at the
   least (the phase-plane method), aiming at MARGIN of each limit to leave
   room for the discretisation; both ends and the middle of every step are
   then checked and the whole profile slowed uniformly if anything is over.
   Near a singularity q' grows and the tool slows down, as it must. With
   ``profile="scurve"`` the speed is instead one jerk-limited rest-to-rest
   profile in s with constant limits that keep every axis within its speed,
   acceleration and jerk all along: smooth, but slower than the phase-plane
   speed.
3. Samples. Times every ``dt``; at each, s(t), then q(s) put onto the line by
   Newton in one batch, velocities ``q' ds/dt`` and accelerations
   ``q' d²s/dt² + q'' (ds/dt)²``; the limiting axis of a sample is the one
   using the largest share of its speed or acceleration limit.
"""

from __future__ import annotations

import math
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.csv_table import joint_units
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.rotations import rotation_vector
from app.engine.tolerances import TOL
from app.engine.transforms import Array, rotation_about_axis, transform_from
from app.kinematics.jacobian import SINGULAR_CONDITION, Kinematics, ToolSpec, kinematics
from app.motion.plan import DT, Plan, check_profile, sample_times
from app.motion.trajectory import LIMIT_KINDS, Profile, rest_to_rest

#: Path steps: at least this many, and fine enough for the chord to stay small.
MIN_STEPS = 100
STEP_LENGTH = 0.005  # metres of tool travel per path step, at most
STEP_ANGLE = 0.01  # radians of tool turn per path step, at most
MAX_JOINT_STEP = 0.02  # radians or metres of any joint per path step, at most
MIN_DS = 1e-7  # the finest path step
#: Share of each limit the planner aims at, leaving room for the discretisation.
MARGIN = 0.98
#: A sample whose every axis uses at most this share of its speed and acceleration
#: limits is one where nothing moves (the start and end of an S-curve): no axis limits it.
STILL = 1e-9
_NEWTON_ITERATIONS = 30


def _evaluate(kin: Kinematics, q: Array) -> tuple[Array, Array]:
    """The one tool's frames (N, 4, 4) and Jacobians (N, 6, J) at q (N, J)."""
    T, jac = kin.forward_jacobian(q)
    return T[:, 0], jac[:, 0]


def _targets(T0: Array, T1: Array, s: Array) -> Array:
    """Tool frames along the line: position lerp, orientation slerp. (M, 4, 4)."""
    w = rotation_vector(T1[:3, :3] @ T0[:3, :3].T)
    angle = np.linalg.norm(w)
    axis = w / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
    R = rotation_about_axis(axis, s * angle) @ T0[:3, :3]
    return transform_from(R, T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3]))


def _error(target: Array, current: Array, rows: NDArray[np.intp]) -> Array:
    """Task error (N, len(rows)): position, then rotation vector, world frame."""
    e = target[:, :3, 3] - current[:, :3, 3]
    if len(rows) == 3:
        return e
    turn = rotation_vector(target[:, :3, :3] @ np.swapaxes(current[:, :3, :3], -1, -2))
    return np.concatenate([e, turn], axis=-1)


def _newton(
    kin: Kinematics, target: Array, q: Array, q_ref: Array, rows: NDArray[np.intp]
) -> tuple[Array, Array, Array]:
    """Batched Newton steps toward ``target`` (N, 4, 4) from q (N, J), the spare
    axes pulled toward ``q_ref``. Returns q, the errors (N, rows) and the
    condition number over the ``min(J, rows)`` largest singular values (a
    planar arm never moves out of its plane; only a drop below that rank is
    a singularity)."""
    for k in range(_NEWTON_ITERATIONS + 1):
        T, Jac = _evaluate(kin, q)
        e, Jt = _error(target, T, rows), Jac[:, rows]
        if np.abs(e).max() < 1e-13 or k == _NEWTON_ITERATIONS:
            break
        pinv = np.linalg.pinv(Jt)
        null = np.eye(q.shape[1]) - pinv @ Jt
        q = q + np.einsum("nij,nj->ni", pinv, e) + np.einsum("nij,nj->ni", null, q_ref - q)
    sv = np.linalg.svd(Jt, compute_uv=False)
    rank = min(q.shape[1], len(rows))  # the rank a non-singular pose has
    return q, e, sv[:, 0] / np.maximum(sv[:, rank - 1], 1e-300)


def _where(s: float, T: Array) -> str:
    x, y, z = T[:3, 3]
    return f"at {100 * s:.0f}% of the line (tool at [{x:.4g}, {y:.4g}, {z:.4g}] m)"


def solve_path(kin: Kinematics, q0: Array, q1: Array, *, orientation: bool
               ) -> tuple[Array, Array]:
    """Grid s (M+1,) and joint path q (M+1, J) along the line.

    Steps of s start at the smaller of 1 / MIN_STEPS, STEP_LENGTH and
    STEP_ANGLE of travel, and halve wherever a step would move a joint more
    than MAX_JOINT_STEP or Newton does not land on the line; a step that is
    still bad at MIN_DS is a jump. Refuses (ModelError) a line that leaves
    reach or limits, jumps, passes through a singularity, or ends in another
    configuration than ``q1``.
    """
    T0, T1 = _evaluate(kin, np.stack([q0, q1]))[0]
    rows = np.arange(6) if orientation else np.arange(3)
    length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    turn = float(np.linalg.norm(rotation_vector(T1[:3, :3] @ T0[:3, :3].T))) if orientation else 0
    h_max = 1 / max(MIN_STEPS, math.ceil(length / STEP_LENGTH), math.ceil(turn / STEP_ANGLE))
    lo, hi = kin.limits.T
    s_list, q_list = [0.0], [q0]
    h, velocity = h_max, np.zeros_like(q0)  # velocity: dq/ds of the last step
    while s_list[-1] < 1.0:
        left = 1.0 - s_list[-1]  # no sliver of a last step: halve the last two
        s_next = 1.0 if left <= h else s_list[-1] + (h if left >= 2 * h else left / 2)
        target = _targets(T0, T1, np.array([s_next]))
        guess = q_list[-1] + velocity * (s_next - s_list[-1])
        q, e, cond = _newton(kin, target, guess[None], (q0 + s_next * (q1 - q0))[None], rows)
        q = q[0]
        landed = np.linalg.norm(e[0, :3]) <= TOL.ik_position and (
            not orientation or np.linalg.norm(e[0, 3:]) <= TOL.ik_orientation
        )
        small = np.abs(q - q_list[-1]).max() <= MAX_JOINT_STEP
        where = _where(s_next, target[0])
        if not (landed and small):
            if h > MIN_DS:
                h /= 2
                continue
            if not landed:
                raise ModelError(f"the straight line leaves the robot's reach {where}")
            raise ModelError(
                f"the straight line needs a jump of the joints {where} (a singularity or a "
                "change of arm configuration); move in joint space or choose another line"
            )
        if cond[0] > SINGULAR_CONDITION:
            raise ModelError(
                f"the straight line passes through a singularity {where}: the axes would "
                "need unbounded speed; move in joint space or choose another line"
            )
        out = np.flatnonzero((q < lo - TOL.limit) | (q > hi + TOL.limit))
        if len(out):
            raise ModelError(f"the straight line takes joint {out[0]} past its limits {where}")
        velocity = (q - q_list[-1]) / (s_next - s_list[-1])
        s_list.append(s_next)
        q_list.append(q)
        h = min(2 * h, h_max)
    if np.abs(q_list[-1] - q1).max() > 1e-6:
        raise ModelError(
            "the straight line ends in another arm configuration than the goal pose; "
            "move in joint space instead"
        )
    return np.array(s_list), np.array(q_list)


def _phase_plane(s: Array, dq: Array, ddq: Array, vmax: Array, amax: Array):
    """Fastest x = (ds/dt)² on the grid and u = d²s/dt² per step (phase-plane passes)."""
    eps = 1e-12
    moving = np.abs(dq) > eps
    with np.errstate(divide="ignore", invalid="ignore"):
        x_speed = np.min(np.where(moving, (vmax / np.abs(dq)) ** 2, np.inf), axis=1)
        # Axis i bounds u to [alpha_i + beta_i x, gamma_i + beta_i x]; an axis
        # standing still (q' ~ 0) does not bound u but needs |q''| x <= a.
        inv = np.where(moving, 1 / dq, 0.0)
        alpha = np.where(moving, -amax * np.abs(inv), -np.inf)
        gamma = np.where(moving, amax * np.abs(inv), np.inf)
        beta = -ddq * inv
        # Feasible x: lo_i(x) <= hi_j(x) for every pair (i, j).
        num = gamma[:, None, :] - alpha[:, :, None]
        den = beta[:, :, None] - beta[:, None, :]
        pair = np.where(den > 0, num / den, np.inf).min(axis=(1, 2))
        flat = np.where(moving, np.inf, amax / np.abs(ddq)).min(axis=1)
    x_max = np.minimum(np.minimum(x_speed, pair), flat)
    x_max[[0, -1]] = 0.0  # at rest at both ends
    ds = np.diff(s)

    def u_range(k: int, x: float) -> tuple[float, float]:
        return float(np.max(alpha[k] + beta[k] * x)), float(np.min(gamma[k] + beta[k] * x))

    def cap(bound: Array, slope: Array) -> float:
        """Largest x with ``x * slope <= bound`` for every axis whose slope is positive."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.min(np.where(slope > 0, bound / slope, np.inf)))

    x = x_max.copy()
    for k in range(len(s) - 1):  # forward: as fast as the axes allow, at both ends of a step
        c = 1 / (2 * ds[k])
        reach = max(x[k] + u_range(k, x[k])[1] / c, 0.0)
        x[k + 1] = min(x[k + 1], reach, cap(gamma[k + 1] + c * x[k], c - beta[k + 1]))
    for k in range(len(s) - 2, -1, -1):  # backward: brake in time, at both ends of a step
        c = 1 / (2 * ds[k])
        reach = max(x[k + 1] - u_range(k + 1, x[k + 1])[0] / c, 0.0)
        x[k] = min(x[k], reach, cap(c * x[k + 1] - alpha[k], c + beta[k]))
    u = np.diff(x) / (2 * ds)
    # Where the two passes meet, a step can overshoot a little between its ends:
    # check both ends and the middle of every step, and slow the whole profile
    # uniformly (x and u scale together) if anything is over.
    x_mid, dq_mid, ddq_mid = ((v[:-1] + v[1:]) / 2 for v in (x, dq, ddq))
    speed = np.concatenate([
        np.abs(dq) * np.sqrt(x)[:, None], np.abs(dq_mid) * np.sqrt(x_mid)[:, None],
    ])
    accel = np.concatenate([
        np.abs(dq[:-1] * u[:, None] + ddq[:-1] * x[:-1, None]),
        np.abs(dq[1:] * u[:, None] + ddq[1:] * x[1:, None]),
        np.abs(dq_mid * u[:, None] + ddq_mid * x_mid[:, None]),
    ])
    over = max(1.0, float(np.max(speed / vmax)) ** 2, float(np.max(accel / amax)))
    return x / over, u / over


def _sample_phase_plane(s: Array, x: Array, u: Array, dt: float):
    """Times, s, ds/dt and d²s/dt² every ``dt`` along the phase-plane profile."""
    sd = np.sqrt(x)
    with np.errstate(divide="ignore"):
        step = 2 * np.diff(s) / (sd[:-1] + sd[1:])
    if not np.all(np.isfinite(step)):
        raise ModelError("the straight line would have to stop on the way; move in joint space")
    edges = np.concatenate([[0.0], np.cumsum(step)])
    t = sample_times(float(edges[-1]), dt)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(step) - 1)
    h = t - edges[k]
    return t, np.minimum(s[k] + sd[k] * h + u[k] * h**2 / 2, 1.0), sd[k] + u[k] * h, u[k]


def _constant_limits(
    dq: Array, ddq: Array, dddq: Array, vmax: Array, amax: Array, jmax: Array
) -> tuple[float, float, float]:
    """Speed, acceleration and jerk limits on s that keep every axis within its
    own all along the path. With q1, q2, q3 the first three derivatives of q
    by s, and V, A, Jm the limits on those of s by time, axis i needs
    ``|q1| V <= v``, ``|q1| A + |q2| V² <= a`` and
    ``|q1| Jm + 3 |q2| V A + |q3| V³ <= j``."""
    mag = np.abs(dq)
    moving = mag > 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        V = min(np.min(np.where(moving, vmax / mag, np.inf)),
                np.min(np.sqrt(amax / (2 * np.abs(ddq)))))
        A = np.min(np.where(moving, (amax - np.abs(ddq) * V**2) / mag, np.inf))
        for _ in range(200):  # shrink until V and A spend at most half of each jerk limit
            spent = 3 * np.abs(ddq) * V * A + np.abs(dddq) * V**3
            if np.all(spent <= jmax / 2):
                break
            V, A = 0.8 * V, 0.8 * A
        Jm = np.min(np.where(moving, (jmax - spent) / mag, np.inf))
    return float(V), float(A), float(Jm)


def _sample_profile(profile: Profile, dt: float):
    t = sample_times(profile.duration, dt)
    s, sd, sdd, _, _ = profile.sample(t)
    return t, s, sd, sdd


def _interp(s: Array, table: Array, at: Array) -> Array:
    """Piecewise-linear rows of ``table`` (M+1, ...) at parameters ``at`` (N,)."""
    k = np.clip(np.searchsorted(s, at, side="right") - 1, 0, len(s) - 2)
    w = ((at - s[k]) / (s[k + 1] - s[k])).reshape((-1,) + (1,) * (table.ndim - 1))
    return table[k] * (1 - w) + table[k + 1] * w


class LinearOptions(TypedDict, total=False):
    """The options of :func:`plan_linear_move` that plans of several moves pass through."""

    orientation: bool | None
    tool: ToolSpec


def plan_linear_move(
    assembly: Assembly,
    q0: ArrayLike,
    q1: ArrayLike,
    limits: ArrayLike,
    *,
    profile: str = "trapezoid",
    dt: float = DT,
    orientation: bool | None = None,
    tool: ToolSpec = None,
) -> Plan:
    """The tool point in a straight line from its place at ``q0`` to its place at
    ``q1`` (both (J,)), the axes within ``limits`` (J, 3). ``tool`` as in
    :mod:`app.kinematics.jacobian` (default the last limb's last point). See the module text."""
    check_profile(profile)
    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    lim = np.array(limits, dtype=np.float64)
    kin = kinematics(assembly, tool)
    track = len(q0) >= 6 if orientation is None else orientation
    rows = np.arange(6) if track else np.arange(3)
    s_grid, q_grid = solve_path(kin, q0, q1, orientation=track)
    if np.abs(q_grid - q0).max() <= TOL.length:  # nothing moves
        return Plan.at_rest(assembly.joint_names, q0, lim, profile)
    dq = np.gradient(q_grid, s_grid, axis=0, edge_order=2)
    ddq = np.gradient(dq, s_grid, axis=0, edge_order=2)
    vmax, amax, jmax = (lim[:, k] * MARGIN for k in range(3))
    if profile == "scurve":
        dddq = np.gradient(ddq, s_grid, axis=0, edge_order=2)
        lim_s = _constant_limits(dq, ddq, dddq, vmax, amax, jmax)
        t, s, sd, sdd = _sample_profile(rest_to_rest(1.0, *lim_s), dt)
    else:
        lim[:, 2] = np.inf
        x, u = _phase_plane(s_grid, dq, ddq, vmax, amax)
        t, s, sd, sdd = _sample_phase_plane(s_grid, x, u, dt)
    ref = q0 + s[:, None] * (q1 - q0)
    T0, T1 = _evaluate(kin, np.stack([q0, q1]))[0]
    targets = _targets(T0, T1, s)
    q, _, _ = _newton(kin, targets, _interp(s_grid, q_grid, s), ref, rows)
    dq_t, ddq_t = _interp(s_grid, dq, s), _interp(s_grid, ddq, s)
    velocities = dq_t * sd[:, None]
    accelerations = dq_t * sdd[:, None] + ddq_t * sd[:, None] ** 2
    usage = np.stack([np.abs(velocities) / lim[:, 0], np.abs(accelerations) / lim[:, 1]], -1)
    usage = usage.reshape(len(t), -1)
    busiest = usage.argmax(axis=1)
    # where nothing moves nothing limits (else argmax names the first joint's speed there)
    still = usage.max(axis=1) <= STILL
    return Plan(
        joint_names=assembly.joint_names,
        times=t,
        positions=q,
        velocities=velocities,
        accelerations=accelerations,
        limiting=np.where(still, -1, busiest // 2),
        limit_kind=np.where(still, "", np.array(LIMIT_KINDS)[busiest % 2]),
        limits=lim,
        profile=profile,
        tool=_evaluate(kin, q)[0][:, :3, 3],
        units=joint_units(assembly),
    )
