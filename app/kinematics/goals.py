"""Inverse-kinematics targets and how far a configuration is from them.

A :class:`Goal` holds N problems' targets for K tools: positions p (N, K, 3)
and, for full poses, rotations R (N, K, 3, 3) (None for positions only). The
error e of a configuration stacks, per tool, ``p_target − p`` (metres) and,
for a pose, the rotation vector of ``R_target · Rᵀ`` (radians, world frame);
a target is reached when every tool is within ``TOL.ik_position`` metres and
``TOL.ik_orientation`` radians (:func:`reached`). The kernels
(app.kinematics.kernels.evaluate) compute the same error compiled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.rotations import rotation_vector
from app.engine.tolerances import TOL
from app.engine.transforms import Array, check_transform
from app.kinematics.kernels import first_bad_pose

#: Iterations stop once the error is this fraction of the success tolerance.
AIM_BELOW = 1e-2


@dataclass(frozen=True)
class Goal:
    """Targets of N problems: p (N, K, 3); R (N, K, 3, 3), None for position only."""

    p: Array
    R: Array | None

    def take(self, rows: NDArray[np.int64]) -> Goal:
        """The problems ``rows``."""
        return Goal(self.p[rows], None if self.R is None else self.R[rows])

    def repeat(self, n: int) -> Goal:
        """Every problem n times over, in place."""
        return Goal(
            np.repeat(self.p, n, axis=0), None if self.R is None else np.repeat(self.R, n, axis=0)
        )


def parse_goal(target: ArrayLike, tools: int, batched: bool) -> Goal:
    """Targets: (K, 4, 4) poses or (K, 3) positions (K = 1 may be left out),
    with a leading N when ``batched``; a ModelError says what is wrong."""
    try:
        t = np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError("target must be a 4x4 pose or an [x, y, z] position") from None
    pose = t.shape[-2:] == (4, 4)
    core = 2 if pose else 1
    if not pose and t.shape[-1:] != (3,):
        raise ModelError(f"target must be a 4x4 pose or an [x, y, z] position, not shape {t.shape}")
    lead = t.shape[:-core]
    n_lead = 1 if batched else 0
    if len(lead) == n_lead and tools == 1:
        t = t.reshape(*lead, 1, *t.shape[-core:])
    elif not (len(lead) == n_lead + 1 and lead[-1] == tools):
        raise ModelError(f"expected a target for each of the {tools} tools, got shape {t.shape}")
    if not batched:
        t = t[None]
    if not np.all(np.isfinite(t)):
        raise ModelError("target has a non-finite number")
    if not pose:
        return Goal(t, None)
    flat = t.reshape(-1, 4, 4)
    bad = first_bad_pose(flat, TOL.orthonormal)
    if bad >= 0:  # the engine's own check says what is wrong with it
        check_transform(flat[bad], "target pose")
    return Goal(t[..., :3, 3].copy(), t[..., :3, :3].copy())


def task_errors(T: Array, goal: Goal) -> tuple[Array, Array, Array]:
    """Tool frames T (n, K, 4, 4) against ``goal``: the stacked error e (n, K*6
    or K*3) and the worst position and orientation errors (n,)."""
    ep = goal.p - T[..., :3, 3]
    if goal.R is None:
        pos = np.sqrt(np.einsum("nki,nki->nk", ep, ep).max(axis=-1))
        return ep.reshape(len(T), -1), pos, np.zeros(len(T))
    eo = rotation_vector(goal.R @ np.swapaxes(T[..., :3, :3], -1, -2))
    e = np.concatenate([ep, eo], axis=-1)  # (n, K, 6)
    pairs = e.reshape(len(T), -1, 2, 3)
    worst = np.sqrt(np.einsum("nkai,nkai->nka", pairs, pairs).max(axis=1))  # (n, 2)
    return e.reshape(len(T), -1), worst[:, 0], worst[:, 1]


def task_rows(jac: Array, goal: Goal) -> Array:
    """Jacobians (n, K, 6, J) stacked as rows (n, K*6 or K*3, J) matching
    :func:`task_errors`."""
    if goal.R is None:
        jac = jac[:, :, :3]
    return jac.reshape(len(jac), -1, jac.shape[-1])


def reached(pos: Array, ori: Array, scale: float = 1.0) -> NDArray[np.bool_]:
    """Within ``scale`` times the success tolerances (position m, orientation rad)."""
    return (pos <= TOL.ik_position * scale) & (ori <= TOL.ik_orientation * scale)
