"""Joint space: limits, full turns and random starts, worked out once per arm.

A joint vector q (J,) or (N, J) holds radians (revolute) and metres
(prismatic). A revolute joint without limits (``free``) wraps into
[-pi, pi); one whose limits are a full turn apart or more (``periodic``,
with the free ones) puts every limb in the same place at q and q + 2 pi, so
such joints are compared modulo 2 pi (:func:`periodic_difference`). Random
starts are drawn within the limits, and where a joint has none from
``FREE_SPAN`` about it (docs/conventions.md, "Kinematics").

:class:`JointBounds` is what the solvers need of an arm's joints; the
kinematics object keeps one (``Kinematics.bounds``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.engine.transforms import Array

#: Where a joint has no limits, random starts are drawn from +-pi rad (revolute)
#: or +-1 m (prismatic); beside a single limit, from a span twice that size.
FREE_SPAN = {False: np.pi, True: 1.0}
#: Two solutions are the same when no joint differs by more than this.
SAME_SOLUTION = 1e-4


def wrap_to_pi(x: Array) -> Array:
    """Angles x (rad; a float or an array) into [-pi, pi): ``(x + pi) mod 2 pi
    − pi``, the floor modulo. Plain arithmetic, so it serves numpy arrays and, compiled, the
    kernels (app.kinematics.kernels.wrap_angle)."""
    return (x + math.pi) % (2 * math.pi) - math.pi


def periodic_difference(d: Array, periodic: NDArray[np.bool_]) -> Array:
    """Joint differences d (..., J) with the ``periodic`` joints' taken modulo
    2 pi into [-pi, pi)."""
    return np.where(periodic, wrap_to_pi(d), d)


@dataclass(frozen=True, eq=False)
class JointBounds:
    """An arm's joints as the solvers see them (:meth:`of`).

    lower, upper : (J,) limits, +-inf where there are none; prismatic,
    free (revolute without limits), periodic (revolute that can make a full
    turn: no limits, or limits at least 2 pi apart) : (J,) bool; wrap : free,
    or None when no joint is; turn : periodic joints with limits, or None;
    base : (J,) where each such joint's turn starts; start_low, start_high :
    (J,) the span random starts are drawn from."""

    lower: Array
    upper: Array
    prismatic: NDArray[np.bool_]
    free: NDArray[np.bool_]
    periodic: NDArray[np.bool_]
    wrap: NDArray[np.bool_] | None
    turn: NDArray[np.bool_] | None
    base: Array
    start_low: Array
    start_high: Array

    @staticmethod
    def of(prismatic: NDArray[np.bool_], limits: Array) -> JointBounds:
        """From the joints' kinds (J,) and limits (J, 2)."""
        lo, hi = limits[:, 0].copy(), limits[:, 1].copy()
        free = ~prismatic & np.all(~np.isfinite(limits), axis=1)
        periodic = ~prismatic & (hi - lo >= 2 * np.pi - 1e-9)
        turning = periodic & ~free
        base = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * np.pi, 0.0))
        reach = np.where(prismatic, FREE_SPAN[True], FREE_SPAN[False])
        low = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * reach, -reach))
        high = np.where(np.isfinite(hi), hi, low + 2 * reach)
        return JointBounds(
            lo, hi, prismatic, free, periodic, free if free.any() else None,
            turning if turning.any() else None, base, low, high,
        )

    @property
    def dof(self) -> int:
        return len(self.lower)

    def project(self, q: Array) -> Array:
        """Keep q (..., J) within the limits: a joint without limits (revolute)
        wraps into [-pi, pi); one whose limits span a full turn or more is
        turned by 2 pi back inside when it leaves them; any other is clipped."""
        if self.wrap is not None:
            q = np.where(self.wrap, wrap_to_pi(q), q)
        outside = (q < self.lower) | (q > self.upper)
        if not outside.any():
            return q
        if self.turn is not None:
            q = np.where(self.turn & outside, self.base + (q - self.base) % (2 * np.pi), q)
        return np.minimum(np.maximum(q, self.lower), self.upper)

    def random(self, n: int, rng: np.random.Generator) -> Array:
        """n configurations drawn uniformly within the limits: (n, J). A joint
        without limits is drawn from ``FREE_SPAN`` about 0, one with a single
        limit from twice that span beside it."""
        return rng.uniform(self.start_low, self.start_high, size=(n, self.dof))

    @property
    def packed(self) -> Array:
        """(7, J) for the kernels: lower, upper, wrap, turn (1.0 or 0.0), turn
        base, and the low and high of random starts."""
        J = self.dof
        return np.ascontiguousarray(
            [
                self.lower,
                self.upper,
                np.zeros(J) if self.wrap is None else self.wrap.astype(np.float64),
                np.zeros(J) if self.turn is None else self.turn.astype(np.float64),
                self.base,
                self.start_low,
                self.start_high,
            ],
            dtype=np.float64,
        )

    def distinct(self, solutions: Array, tol: float = SAME_SOLUTION) -> Array:
        """Drop repeated solutions (n, J): joints that can make a full turn are
        compared modulo 2 pi. Keeps the first of each group, in order."""
        if not len(solutions):
            return solutions
        d = periodic_difference(solutions[:, None, :] - solutions[None, :, :], self.periodic)
        same = np.abs(d).max(axis=-1) <= tol
        keep = np.ones(len(solutions), dtype=bool)
        for i in range(len(solutions)):  # over solutions (a handful), not points
            if keep[i]:
                keep[i + 1 :] &= ~same[i, i + 1 :]
        return solutions[keep]
