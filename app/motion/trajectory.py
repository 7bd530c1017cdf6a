"""Rest-to-rest time scalings: trapezoidal and jerk-limited seven-segment (S-curve).

A :class:`Profile` moves a scalar s from 0 to ``distance`` and back to rest,
in phases of constant jerk, as fast as a speed limit ``V``, an acceleration
limit ``A`` and a jerk limit ``Jm`` allow (``Jm = inf`` gives the trapezoid):

    +Jm, 0, -Jm | cruise | -Jm, 0, +Jm        (phase jerks of the S-curve)

With ramp time ``tj = min(A/Jm, sqrt(v/Jm))`` the speed v is reached in
``Ta(v) = v/A + A/Jm`` (or ``2 sqrt(v/Jm)`` when the acceleration never reaches
A), covering ``v Ta(v) / 2``. If ``V Ta(V) <= distance`` the profile cruises
at V; otherwise its peak speed is the root of ``v Ta(v) = distance``. Units
are whatever s is in (seconds for time). Sampling is vectorised over times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.engine.errors import ModelError
from app.engine.transforms import Array

#: What limits each phase: the index into LIMIT_KINDS.
LIMIT_KINDS = ("speed", "acceleration", "jerk")
_SPEED, _ACCEL, _JERK = range(3)
PROFILES = ("trapezoid", "scurve")


@dataclass(frozen=True, eq=False)
class Profile:
    """Phases of constant jerk: ``durations`` (P,) s, ``jerks`` (P,), phase-start
    states ``start`` (P, 3) = (s, ds/dt, d²s/dt²) and ``kinds`` (P,) indices
    into LIMIT_KINDS telling which limit holds in each phase."""

    durations: Array
    jerks: Array
    start: Array
    kinds: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    def sample(self, t: ArrayLike) -> tuple[Array, Array, Array, Array, np.ndarray]:
        """s, ds/dt, d²s/dt², d³s/dt³ and the phase kind at times ``t`` (N,),
        clamped to [0, duration] (at rest before and after)."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        edges = np.concatenate([[0.0], np.cumsum(self.durations)])
        k = np.clip(np.searchsorted(edges[1:], t, side="right"), 0, len(self.durations) - 1)
        h = t - edges[k]
        s0, v0, a0 = self.start[k].T
        j = self.jerks[k]
        s = s0 + v0 * h + a0 * h**2 / 2 + j * h**3 / 6
        v = v0 + a0 * h + j * h**2 / 2
        a = a0 + j * h
        return s, v, a, j, self.kinds[k]


def _peak_speed(distance: float, speed: float, accel: float, jerk: float) -> float:
    """Largest v <= speed whose accelerate-then-brake covers at most ``distance``."""
    def covered(v: float) -> float:
        return v * (v / accel + accel / jerk if v * jerk >= accel**2 else 2 * math.sqrt(v / jerk))

    if covered(speed) <= distance:
        return speed
    # Acceleration reaches A: v²/A + v A/Jm = D.
    b = accel / jerk
    v = accel / 2 * (-b + math.sqrt(b * b + 4 * distance / accel))
    if v * jerk >= accel**2:
        return v
    return (distance * math.sqrt(jerk) / 2) ** (2 / 3)  # pure jerk ramps: 2 v^1.5 / sqrt(Jm) = D


def rest_to_rest(
    distance: float, speed: float, accel: float, jerk: float = math.inf
) -> Profile:
    """The fastest profile from rest over ``distance`` >= 0 back to rest within the
    limits (all > 0; ``jerk = inf`` for a trapezoid)."""
    for name, x in (("speed", speed), ("acceleration", accel), ("jerk", jerk)):
        if not x > 0 or math.isnan(x):
            raise ModelError(f"the {name} limit must be more than zero, not {x:g}")
    if not math.isfinite(speed) or not math.isfinite(accel):
        raise ModelError("the speed and acceleration limits must be finite")
    if distance <= 0:
        return Profile(np.zeros(1), np.zeros(1), np.zeros((1, 3)), np.array([_SPEED]))
    v = _peak_speed(distance, speed, accel, jerk)
    if v * jerk >= accel**2:  # the acceleration reaches A
        tj, ap = accel / jerk, accel
    else:
        tj = math.sqrt(v / jerk)
        ap = jerk * tj
    tc = v / ap - tj  # constant-acceleration time; rounding only when A is not reached
    tc = tc if tc > 1e-12 * (tj + v / ap) else 0.0
    gap = distance - v * (v / ap + tj)  # left for cruising; rounding only when v < V
    tv = gap / v if gap > 1e-12 * distance else 0.0
    durations = np.array([tj, tc, tj, tv, tj, tc, tj])
    jerks = np.where(durations > 0, [jerk, 0, -jerk, 0, -jerk, 0, jerk], 0.0)
    accel_start = np.array([0, ap, ap, 0, 0, -ap, -ap])
    kinds = np.array([_JERK, _ACCEL, _JERK, _SPEED, _JERK, _ACCEL, _JERK])
    if tj == 0:  # trapezoid: the acceleration steps, and is zero again at the end
        accel_start = np.array([ap, ap, 0, 0, -ap, -ap, 0])
        kinds[kinds == _JERK] = _ACCEL
    start = np.zeros((7, 3))
    start[:, 2] = accel_start
    for k in range(6):  # integrate s and ds/dt across the seven phases
        h, (s, sd, _), j = durations[k], start[k], jerks[k]
        a = accel_start[k]
        start[k + 1, :2] = (
            s + sd * h + a * h**2 / 2 + j * h**3 / 6,
            sd + a * h + j * h**2 / 2,
        )
    return Profile(durations, jerks, start, kinds)
