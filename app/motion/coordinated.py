"""Coordinated motion of the axes (the closing words of book 9.5).

A :class:`Plan` is a move sampled over time: ``times`` (N,) s, joint
``positions``, ``velocities`` and ``accelerations`` (N, J) in the
assembly's joint order (radians or metres, per second, per second²), and for
every sample the axis that limits the motion there and which of its limits
(``speed``, ``acceleration`` or ``jerk``). Every axis starts and ends at rest
and all arrive together.

Joint-space moves (:func:`plan_joint_move`) go in a straight line in joint
space, ``q(t) = q0 + s(t) (q1 − q0)``, with one time scaling s from 0 to 1
(:mod:`app.motion.trajectory`). Axis i stays within its speed, acceleration and jerk
limits exactly when ``|Δq_i| ds/dt <= v_i`` and so on, so s gets the limits
``min_i v_i / |Δq_i|`` (and likewise for acceleration and jerk): the slowest
axis sets the time, and the fastest profile for those limits is the
fastest straight joint-space move. Straight-line moves of the tool live in
:mod:`app.motion.cartesian`; :func:`plan_move` and :func:`plan_motion` take either.

Limits per joint come from the limb's ``drive`` (:class:`app.engine.drive.Drive`)
or, for a joint without one, from defaults the caller gives.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Unpack

import numpy as np
from numpy.typing import ArrayLike

from app.engine.csv_table import joint_units
from app.engine.drive import default_jerk
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.tolerances import TOL
from app.engine.transforms import Array
from app.motion.cartesian import LinearOptions, plan_linear_move
from app.motion.plan import DT, Plan, Segment, check_profile, sample_times
from app.motion.trajectory import LIMIT_KINDS, rest_to_rest

MOVE_KINDS = ("joint", "linear")


def axis_limits(
    assembly: Assembly,
    *,
    speed: float | None = None,
    acceleration: float | None = None,
    jerk: float | None = None,
) -> Array:
    """(J, 3) speed, acceleration and jerk limits of every joint.

    A joint with a ``drive`` takes the drive's limits; one without takes the
    defaults given here (jerk by default ``default_jerk``). A joint that has
    neither is refused, naming it.
    """
    out = np.empty((len(assembly.joint_names), 3))
    for k, i in enumerate(assembly.joint_index):
        limb = assembly.limbs[i]
        if limb.drive is not None:
            d = limb.drive
            out[k] = d.speed_limit, d.acceleration_limit, d.jerk_limit
            continue
        if speed is None or acceleration is None:
            raise ModelError(
                f"limb '{limb.name}' has no drive, so its speed and acceleration limits "
                "must be given (--speed and --accel)"
            )
        for name, x in (("speed", speed), ("acceleration", acceleration), ("jerk", jerk)):
            if x is not None and not (x > 0 and math.isfinite(x)):
                raise ModelError(f"the default {name} limit must be a number above zero, not {x}")
        out[k] = speed, acceleration, default_jerk(speed, acceleration) if jerk is None else jerk
    return out


def plan_joint_move(
    joint_names: Sequence[str],
    start: ArrayLike,
    goal: ArrayLike,
    limits: ArrayLike,
    *,
    profile: str = "trapezoid",
    dt: float = DT,
) -> Plan:
    """Straight joint-space move from ``start`` to ``goal`` (J,), all axes together.

    limits : (J, 3) speed, acceleration, jerk per joint (jerk unused for the
    trapezoid). Returns the plan sampled every ``dt`` seconds or less.
    """
    check_profile(profile)
    q0, q1 = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    lim = np.array(limits, dtype=np.float64)
    if profile == "trapezoid":
        lim[:, 2] = np.inf
    delta = q1 - q0
    moving = np.flatnonzero(np.abs(delta) > TOL.length)  # smaller moves ride along
    if not len(moving):
        return Plan.at_rest(joint_names, q0, lim, profile)
    # Limits on s: limit_i / |Δq_i|; the smallest, and its axis, for each kind.
    ratio = lim[moving] / np.abs(delta[moving, None])
    who = moving[np.argmin(ratio, axis=0)]
    V, A, Jm = ratio.min(axis=0)
    s_profile = rest_to_rest(1.0, V, A, Jm)
    t = sample_times(s_profile.duration, dt)
    s, sd, sdd, _, kind = s_profile.sample(t)
    return Plan(
        joint_names=tuple(joint_names),
        times=t,
        positions=q0 + s[:, None] * delta,
        velocities=sd[:, None] * delta,
        accelerations=sdd[:, None] * delta,
        limiting=who[kind],
        limit_kind=np.array(LIMIT_KINDS)[kind],
        limits=lim,
        profile=profile,
    )


def _resolve(assembly: Assembly, pose: str | ArrayLike) -> tuple[str | None, Array]:
    if isinstance(pose, str):
        return pose, assembly.keyframe(pose)
    q = np.asarray(pose, dtype=np.float64)
    if q.shape != (len(assembly.joint_names),) or not np.all(np.isfinite(q)):
        raise ModelError(f"a pose must be {len(assembly.joint_names)} finite joint values")
    lo, hi = assembly.joint_limits().T
    bad = np.flatnonzero((q < lo) | (q > hi))
    if len(bad):
        k = bad[0]
        raise ModelError(
            f"limb '{assembly.joint_names[k]}': value {q[k]:g} is outside its limits "
            f"[{lo[k]:g}, {hi[k]:g}]"
        )
    return None, q


def plan_move(
    assembly: Assembly,
    start: str | ArrayLike,
    goal: str | ArrayLike,
    *,
    linear: bool = False,
    profile: str = "trapezoid",
    limits: ArrayLike | None = None,
    dt: float = DT,
    **linear_options: Unpack[LinearOptions],
) -> Plan:
    """One move between two poses (keyframe names or (J,) joint vectors).

    ``limits`` (J, 3) defaults to :func:`axis_limits` of the drives. With
    ``linear`` the tool goes in a straight line (:func:`app.motion.cartesian.plan_linear_move`,
    which takes ``linear_options``); otherwise a straight joint-space move.
    """
    (a, q0), (b, q1) = _resolve(assembly, start), _resolve(assembly, goal)
    lim = axis_limits(assembly) if limits is None else np.asarray(limits, dtype=np.float64)
    if lim.shape != (len(assembly.joint_names), 3):
        raise ModelError(f"limits must be {len(assembly.joint_names)} rows of speed, "
                         "acceleration and jerk")
    if linear:
        plan = plan_linear_move(assembly, q0, q1, lim, profile=profile, dt=dt, **linear_options)
    else:
        plan = plan_joint_move(assembly.joint_names, q0, q1, lim, profile=profile, dt=dt)
    segment = Segment(a, b, "linear" if linear else "joint", 0.0, plan.duration)
    return Plan(**{**vars(plan), "segments": (segment,), "units": joint_units(assembly)})


def plan_motion(
    assembly: Assembly,
    steps: Sequence[tuple[str, str]] | Sequence[str],
    *,
    profile: str = "trapezoid",
    limits: ArrayLike | None = None,
    dt: float = DT,
    **linear_options: Unpack[LinearOptions],
) -> Plan:
    """A sequence of keyframes, one plan: ``steps`` lists (keyframe, kind) pairs
    (or bare keyframe names, meaning joint moves); the first step's keyframe is
    where the motion starts (its kind is ignored). Each move starts and ends at
    rest; the samples of consecutive moves are joined end to start."""
    pairs = [(s, "joint") if isinstance(s, str) else tuple(s) for s in steps]
    if len(pairs) < 2:
        raise ModelError("a motion needs at least two keyframes")
    for name, kind in pairs:
        if kind not in MOVE_KINDS:
            raise ModelError(f"move to '{name}': unknown kind {kind!r} (use joint or linear)")
    plans = [
        plan_move(assembly, a, b, linear=kind == "linear", profile=profile, limits=limits,
                  dt=dt, **linear_options)
        for (a, _), (b, kind) in itertools.pairwise(pairs)
    ]
    return join_plans(plans)


def join_plans(plans: Sequence[Plan]) -> Plan:
    """Plans one after the other in time (each ends where the next starts)."""
    first = plans[0]
    offsets = np.cumsum([0.0] + [p.duration for p in plans[:-1]])
    keep = [slice(None)] + [slice(1, None)] * (len(plans) - 1)  # drop repeated joins

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name)[k] for p, k in zip(plans, keep, strict=True)])

    tools = [p.tool for p in plans]
    tool = None
    if any(t is not None for t in tools):
        tool = np.concatenate([
            (t if t is not None else np.full((len(p.times), 3), np.nan))[k]
            for p, t, k in zip(plans, tools, keep, strict=True)
        ])
    segments = tuple(
        Segment(s.start, s.goal, s.kind, s.t0 + off, s.t1 + off)
        for p, off in zip(plans, offsets, strict=True)
        for s in p.segments
    )
    return Plan(
        joint_names=first.joint_names,
        times=np.concatenate(
            [(p.times + off)[k] for p, off, k in zip(plans, offsets, keep, strict=True)]
        ),
        positions=cat("positions"),
        velocities=cat("velocities"),
        accelerations=cat("accelerations"),
        limiting=cat("limiting"),
        limit_kind=cat("limit_kind"),
        limits=first.limits,
        profile=first.profile,
        segments=segments,
        tool=tool,
        units=first.units,
    )


def parse_steps(text: str, default: str = "joint") -> list[tuple[str, str]]:
    """``"home, linear:up, joint:down"`` -> [(home, default), (up, linear), (down, joint)]."""
    steps = []
    for item in filter(None, (x.strip() for x in text.split(","))):
        kind, _, name = item.rpartition(":")
        steps.append((name.strip(), kind.strip() or default))
    return steps

