"""An inverse-kinematics problem besides its targets: the arm, where to start,
random starts and a redundant arm's secondary aim.

The targets themselves are app.kinematics.goals; the joint space
(limits, full turns) is app.kinematics.joints, kept by the kinematics object
(``Kinematics.bounds``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.transforms import Array
from app.kinematics.chain import Chain
from app.kinematics.jacobian import Kinematics, ToolSpec, kinematics
from app.kinematics.joints import SAME_SOLUTION


@dataclass(frozen=True)
class Aim:
    """A secondary aim for redundant arms: minimise ``½ Σ w (q − values)²``
    in the null space of the task. values, weights : (J,)."""

    values: Array
    weights: Array


def stay_near(q: ArrayLike) -> Aim:
    """Keep every joint as near as possible to ``q`` (e.g. the current pose)."""
    q = np.asarray(q, dtype=np.float64)
    return Aim(q, np.ones_like(q))


def keep_joint(model: Chain | Assembly, joint: str, value: float = 0.0) -> Aim:
    """Keep one joint (by name) near ``value`` while the others do the task."""
    names = model.joint_names
    if joint not in names:
        raise ModelError(f"aim: there is no joint '{joint}' (joints: {', '.join(names)})")
    w = np.array([n == joint for n in names], dtype=np.float64)
    return Aim(w * value, w)


def aim_arrays(kin: Kinematics, aim: Aim) -> tuple[Array, Array]:
    """The aim's values and weights as (J,) float64 arrays, or a ModelError."""
    values = np.broadcast_to(np.asarray(aim.values, dtype=np.float64), (kin.dof,))
    weights = np.broadcast_to(np.asarray(aim.weights, dtype=np.float64), (kin.dof,))
    if not (np.all(np.isfinite(values)) and np.all(np.isfinite(weights)) and np.all(weights >= 0)):
        raise ModelError("aim: values must be finite and weights finite and not negative")
    if not np.any(weights > 0):
        raise ModelError("aim: at least one weight must be above zero")
    return np.ascontiguousarray(values), np.ascontiguousarray(weights)


def kinematics_of(
    model: Chain | Assembly | Kinematics, tool: ToolSpec | Sequence[ToolSpec] = None
) -> Kinematics:
    """``model`` itself when it is a Kinematics, else its tools' kinematics."""
    return model if isinstance(model, Kinematics) else kinematics(model, tool)


def start_of(kin: Kinematics, seed: ArrayLike | None) -> Array:
    """Where to start (J,): ``seed``, or the assembly's own joint values, or
    zeros for a chain; put within the limits."""
    if seed is not None:
        return kin.bounds.project(kin.check_q(seed).reshape(-1))
    if isinstance(kin.model, Assembly):
        return kin.bounds.project(kin.model.joint_values())
    return kin.bounds.project(np.zeros(kin.dof))


def random_q(kin: Kinematics, n: int, rng: np.random.Generator) -> Array:
    """n configurations drawn uniformly within the limits: (n, J).

    A joint without limits is drawn from +-pi (revolute) or +-1 m (prismatic);
    one with a single limit from a span of that size beside it
    (app.kinematics.joints.FREE_SPAN).
    """
    return kin.bounds.random(n, rng)


def distinct(kin: Kinematics, solutions: Array, tol: float = SAME_SOLUTION) -> Array:
    """Drop repeated solutions (n, J): joints that can make a full turn are
    compared modulo 2 pi. Keeps the first of each group, in order."""
    return kin.bounds.distinct(solutions, tol)
