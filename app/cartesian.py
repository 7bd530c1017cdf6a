"""Straight-line moves of the tool, as fast as the axes allow.

The tool is a point fixed in one limb (by default the last limb in file order,
at the point of its shape farthest from its hinge: the tip). A linear move
takes the tool point from where it is at pose q0 to where it is at q1 along
the straight line between them, the tool's orientation turning evenly about
one axis (slerp) when it is tracked. Orientation is tracked when the robot
has six or more joints; with fewer, only the position is, and the spare axes
move evenly from q0 towards q1 (a null-space pull), so the move ends at q1.

1. Path. The line is cut into M steps of s in [0, 1]; q(s) is found step by
   step by Newton's method on the tool error, from the previous answer, so the
   arm keeps its configuration. A step that cannot reach the line, lands on
   a different configuration (a jump), leaves the joint limits, or comes
   where the Jacobian loses rank (a singularity: condition number above
   :data:`MAX_CONDITION`) refuses the move, saying where.
2. Speed. With ``x = (ds/dt)²`` and ``u = d²s/dt²``, axis i moves at
   ``q_i' sqrt(x)`` and accelerates at ``q_i' u + q_i'' x`` (' is d/ds), so
   its limits bound x and, for each x, u. The fastest x(s) under these bounds
   is found by a forward pass at the greatest u and a backward pass at the
   least (the classical phase-plane method). Near a singularity q' grows and
   the tool slows down, as it must. With ``profile="scurve"`` the speed is
   instead one jerk-limited rest-to-rest profile in s whose constant limits
   keep every axis within its speed, acceleration and jerk all along.
3. Samples. Times every ``dt``; at each, s(t), then q(s) refined onto the
   line by Newton in one batch, velocities ``q' ds/dt`` and accelerations.

The kinematics are a small interface (:class:`Kinematics`: batched tool
frames and Jacobians), here built from :mod:`app.pose` with central
differences, so any model that poses can move in straight lines.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.errors import ModelError
from app.model import Assembly
from app.plan import DT, Plan, check_profile, sample_times
from app.pose import pose_batch
from app.rotations import rotation_vector
from app.tolerances import TOL
from app.trajectory import LIMIT_KINDS, Profile, rest_to_rest
from app.transforms import Array, rotation_about_axis, transform_from

#: Jacobian condition number above which a path point counts as singular.
MAX_CONDITION = 1e4
#: Path steps: at least this many, and fine enough for the chord to stay small.
MIN_STEPS = 200
STEP_LENGTH = 0.002  # metres of tool travel per path step, at most
STEP_ANGLE = 0.01  # radians of tool turn per path step, at most
#: Share of each limit the planner aims at, leaving room for the discretisation.
MARGIN = 0.98
_FD_STEP = 1e-6
_NEWTON_ITERATIONS = 30


@dataclass(frozen=True)
class Kinematics:
    """Batched tool kinematics: ``frame(q (N, J)) -> (N, 4, 4)`` world tool
    frames (origin at the tool point), ``jacobian(q) -> (N, 6, J)`` rows
    (v; ω) in world coordinates, and ``limits`` (J, 2)."""

    frame: Callable[[Array], Array]
    jacobian: Callable[[Array], Array]
    limits: Array


def default_tool(assembly: Assembly) -> tuple[str, Array]:
    """The last limb in file order, and its shape's point farthest from its hinge."""
    limb = assembly.limbs[-1]
    pts = assembly.shapes[limb.shape].points
    hinge = pts[limb.points[0]] if limb.points is not None else np.zeros(3)
    return limb.name, pts[int(np.argmax(np.linalg.norm(pts - hinge, axis=1)))]


def pose_kinematics(
    assembly: Assembly, tool_limb: str | None = None, tool_point: ArrayLike | None = None
) -> Kinematics:
    """:class:`Kinematics` of a tool point on a limb, from batched posing."""
    name, point = default_tool(assembly)
    name = tool_limb or name
    if tool_point is not None:
        point = np.asarray(tool_point, dtype=np.float64)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ModelError("the tool point must be three finite coordinates [x, y, z]")
    index = assembly.index.get(name)
    if index is None:
        raise ModelError(f"the tool limb '{name}' is not a limb of the assembly")
    offset = transform_from(np.eye(3), point)

    def frame(q: Array) -> Array:
        return pose_batch(assembly, q)[:, index] @ offset

    def jacobian(q: Array) -> Array:
        n, J = q.shape
        steps = np.concatenate([np.eye(J), -np.eye(J)]) * _FD_STEP
        T = frame((q[:, None, :] + steps).reshape(-1, J)).reshape(n, 2, J, 4, 4)
        plus, minus = T[:, 0], T[:, 1]
        v = (plus[..., :3, 3] - minus[..., :3, 3]) / (2 * _FD_STEP)
        w = rotation_vector(plus[..., :3, :3] @ np.swapaxes(minus[..., :3, :3], -1, -2))
        return np.concatenate([v, w / (2 * _FD_STEP)], axis=-1).swapaxes(1, 2)

    return Kinematics(frame, jacobian, assembly.joint_limits())


def _targets(T0: Array, T1: Array, s: Array) -> Array:
    """Tool frames along the line: position lerp, orientation slerp. (M, 4, 4)."""
    w = rotation_vector(T1[:3, :3] @ T0[:3, :3].T)
    angle = np.linalg.norm(w)
    axis = w / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
    R = rotation_about_axis(axis, s * angle) @ T0[:3, :3]
    return transform_from(R, T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3]))


def _error(target: Array, current: Array, rows: Array) -> Array:
    """Task error (N, len(rows)): position, then rotation vector, world frame."""
    e = np.concatenate([
        target[:, :3, 3] - current[:, :3, 3],
        rotation_vector(target[:, :3, :3] @ np.swapaxes(current[:, :3, :3], -1, -2)),
    ], axis=-1)
    return e[:, rows]


def _newton(kin: Kinematics, target: Array, q: Array, q_ref: Array, rows: Array):
    """Batched Newton steps toward ``target`` (N, 4, 4) from q (N, J), the spare
    axes pulled toward ``q_ref``. Returns q, the error norms and the condition."""
    for _ in range(_NEWTON_ITERATIONS):
        e = _error(target, kin.frame(q), rows)
        if np.abs(e).max() < 1e-13:
            break
        Jt = kin.jacobian(q)[:, rows]
        pinv = np.linalg.pinv(Jt)
        null = np.eye(q.shape[1]) - pinv @ Jt
        dq = np.einsum("nij,nj->ni", pinv, e) + np.einsum("nij,nj->ni", null, q_ref - q)
        q = q + dq
    e = _error(target, kin.frame(q), rows)
    sv = np.linalg.svd(kin.jacobian(q)[:, rows], compute_uv=False)
    return q, e, sv[:, 0] / np.maximum(sv[:, -1], 1e-300)


def _where(s: float, T: Array) -> str:
    x, y, z = T[:3, 3]
    return f"at {100 * s:.0f}% of the line (tool at [{x:.4g}, {y:.4g}, {z:.4g}] m)"


def solve_path(
    kin: Kinematics, q0: Array, q1: Array, *, orientation: bool, steps: int | None = None
) -> tuple[Array, Array, Array]:
    """Grid s (M+1,), joint path q (M+1, J) and tool frames (M+1, 4, 4) of the line.

    Refuses (ModelError) a line that leaves reach or limits, jumps, or passes
    through a singularity.
    """
    T0, T1 = kin.frame(np.stack([q0, q1]))
    rows = np.arange(6) if orientation else np.arange(3)
    length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    turn = float(np.linalg.norm(rotation_vector(T1[:3, :3] @ T0[:3, :3].T))) if orientation else 0
    M = steps or max(MIN_STEPS, math.ceil(length / STEP_LENGTH), math.ceil(turn / STEP_ANGLE))
    s = np.linspace(0.0, 1.0, M + 1)
    targets = _targets(T0, T1, s)
    q = np.empty((M + 1, len(q0)))
    q[0] = q0
    lo, hi = kin.limits.T
    for k in range(1, M + 1):
        ref = q0 + s[k] * (q1 - q0)
        guess = q[k - 1] + (q[k - 1] - q[k - 2]) if k > 1 else q[0]
        qk, e, cond = _newton(kin, targets[k : k + 1], guess[None], ref[None], rows)
        where = _where(s[k], targets[k])
        if cond[0] > MAX_CONDITION:
            raise ModelError(
                f"the straight line passes through a singularity {where}: the axes would "
                "need unbounded speed; move in joint space or choose another line"
            )
        if np.linalg.norm(e[0, :3]) > TOL.ik_position or (
            orientation and np.linalg.norm(e[0, 3:]) > TOL.ik_orientation
        ):
            raise ModelError(f"the straight line leaves the robot's reach {where}")
        q[k] = qk[0]
        out = np.flatnonzero((q[k] < lo - TOL.limit) | (q[k] > hi + TOL.limit))
        if len(out):
            raise ModelError(f"the straight line takes joint {out[0]} past its limits {where}")
    dq = np.abs(np.diff(q, axis=0)).max(axis=1)
    jump = np.flatnonzero(dq > 10 * np.median(dq) + 1e-3)
    if len(jump):
        raise ModelError(
            "the straight line needs a jump of the joints "
            f"{_where(s[jump[0] + 1], targets[jump[0] + 1])} (a singularity or a change of "
            "arm configuration)"
        )
    if np.abs(q[-1] - q1).max() > 1e-6:
        raise ModelError(
            "the straight line ends in another arm configuration than the goal pose; "
            "move in joint space instead"
        )
    return s, q, targets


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
    x_max[[0, -1]] = 0.0
    ds = np.diff(s)

    def u_range(k: int, x: float) -> tuple[float, float]:
        return float(np.max(alpha[k] + beta[k] * x)), float(np.min(gamma[k] + beta[k] * x))

    x = x_max.copy()
    x[0] = 0.0
    for k in range(len(s) - 1):  # forward: as fast as the axes allow
        x[k + 1] = min(x[k + 1], max(x[k] + 2 * ds[k] * u_range(k, x[k])[1], 0.0))
    for k in range(len(s) - 2, -1, -1):  # backward: brake in time
        x[k] = min(x[k], max(x[k + 1] - 2 * ds[k] * u_range(k + 1, x[k + 1])[0], 0.0))
    return x, np.diff(x) / (2 * ds)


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


def plan_linear_move(
    assembly: Assembly,
    q0: ArrayLike,
    q1: ArrayLike,
    limits: ArrayLike,
    *,
    profile: str = "trapezoid",
    dt: float = DT,
    orientation: bool | None = None,
    tool_limb: str | None = None,
    tool_point: ArrayLike | None = None,
    kinematics: Kinematics | None = None,
) -> Plan:
    """The tool point in a straight line from its place at ``q0`` to its place at
    ``q1`` (both (J,)), the axes within ``limits`` (J, 3). See the module text."""
    check_profile(profile)
    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    lim = np.array(limits, dtype=np.float64)
    kin = kinematics or pose_kinematics(assembly, tool_limb, tool_point)
    track = len(q0) >= 6 if orientation is None else orientation
    rows = np.arange(6) if track else np.arange(3)
    s_grid, q_grid, _ = solve_path(kin, q0, q1, orientation=track)
    dq = np.gradient(q_grid, s_grid, axis=0)
    ddq = np.gradient(dq, s_grid, axis=0)
    vmax, amax, jmax = (lim[:, k] * MARGIN for k in range(3))
    if profile == "scurve":
        lim_s = _constant_limits(dq, ddq, np.gradient(ddq, s_grid, axis=0), vmax, amax, jmax)
        t, s, sd, sdd = _sample_profile(rest_to_rest(1.0, *lim_s), dt)
    else:
        lim[:, 2] = np.inf
        x, u = _phase_plane(s_grid, dq, ddq, vmax, amax)
        t, s, sd, sdd = _sample_phase_plane(s_grid, x, u, dt)
    ref = q0 + s[:, None] * (q1 - q0)
    targets = _targets(*kin.frame(np.stack([q0, q1])), s)
    q, _, _ = _newton(kin, targets, _interp(s_grid, q_grid, s), ref, rows)
    dq_t, ddq_t = _interp(s_grid, dq, s), _interp(s_grid, ddq, s)
    velocities = dq_t * sd[:, None]
    accelerations = dq_t * sdd[:, None] + ddq_t * sd[:, None] ** 2
    usage = np.stack([np.abs(velocities) / lim[:, 0], np.abs(accelerations) / lim[:, 1]], -1)
    busiest = usage.reshape(len(t), -1).argmax(axis=1)
    return Plan(
        joint_names=assembly.joint_names,
        times=t,
        positions=q,
        velocities=velocities,
        accelerations=accelerations,
        limiting=busiest // 2,
        limit_kind=np.array(LIMIT_KINDS)[busiest % 2],
        limits=lim,
        profile=profile,
        tool=kin.frame(q)[:, :3, 3],
    )
