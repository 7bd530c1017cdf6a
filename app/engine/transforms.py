"""Rotations and 4x4 homogeneous transforms (book section 9.2), over numpy arrays.

Conventions (docs/conventions.md): right-handed, z up, metres and radians.
A transform ``T`` is a ``(..., 4, 4) float64`` array whose bottom row is
``[0, 0, 0, 1]``; it maps a point from its own frame to the frame above:
``p_parent = T @ p_limb``. Every function broadcasts over leading axes, so
the same call poses one limb or a batch of ``N`` joint-value sets.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.tolerances import TOL

Array = NDArray[np.float64]


def rotation_about_axis(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation matrices for ``angle`` (radians) about unit ``axis`` (right-hand rule).

    Rodrigues, as in 9.5: ``R = c c^T (1 - cos t) + I cos t + [c]x sin t``.

    axis : (..., 3) float, unit length
    angle : (...) float
    returns : (..., 3, 3) float
    """
    c = np.asarray(axis, dtype=np.float64)
    t = np.asarray(angle, dtype=np.float64)
    cos, sin = np.cos(t)[..., None, None], np.sin(t)[..., None, None]
    outer = c[..., :, None] * c[..., None, :]
    cross = np.zeros(np.broadcast_shapes(c.shape[:-1], t.shape) + (3, 3))
    cross[..., 0, 1], cross[..., 0, 2] = -c[..., 2], c[..., 1]
    cross[..., 1, 0], cross[..., 1, 2] = c[..., 2], -c[..., 0]
    cross[..., 2, 0], cross[..., 2, 1] = -c[..., 1], c[..., 0]
    return outer * (1.0 - cos) + np.eye(3) * cos + cross * sin


def transform_from(rotation: ArrayLike, translation: ArrayLike) -> Array:
    """``[[R, p], [0 0 0 1]]``. rotation : (..., 3, 3); translation : (..., 3)."""
    R = np.asarray(rotation, dtype=np.float64)
    p = np.asarray(translation, dtype=np.float64)
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def rotation_about_line(point: ArrayLike, axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation by ``angle`` about the line through ``point`` along unit ``axis``.

    As in 9.5: the rotation block is ``R`` and the fourth column ``p0 - R p0``.
    returns : (..., 4, 4) float
    """
    R = rotation_about_axis(axis, angle)
    p0 = np.asarray(point, dtype=np.float64)
    return transform_from(R, p0 - np.einsum("...ij,...j->...i", R, p0))


def translation(offset: ArrayLike) -> Array:
    """Pure translation by ``offset`` : (..., 3). returns (..., 4, 4)."""
    p = np.asarray(offset, dtype=np.float64)
    return transform_from(np.broadcast_to(np.eye(3), p.shape[:-1] + (3, 3)), p)


_UNIT = np.eye(3)
_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])


def elementary(kind: str, amount: ArrayLike) -> Array:
    """One elementary transform of 9.3.1: ``tx``, ``ty``, ``tz`` (metres) or
    ``rx``, ``ry``, ``rz`` (radians), broadcast over ``amount`` : (...)."""
    axis = {"x": 0, "y": 1, "z": 2}[kind[1]]
    q = np.asarray(amount, dtype=np.float64)
    if kind[0] == "t":
        return translation(q[..., None] * _UNIT[axis])
    return transform_from(rotation_about_axis(_UNIT[axis], q), np.zeros(q.shape + (3,)))


def apply(transform: ArrayLike, points: ArrayLike) -> Array:
    """Apply ``transform`` (..., 4, 4) to ``points`` (..., M, 3): ``R p + t``."""
    T = np.asarray(transform, dtype=np.float64)
    P = np.asarray(points, dtype=np.float64)
    return P @ np.swapaxes(T[..., :3, :3], -1, -2) + T[..., None, :3, 3]


def invert(transform: ArrayLike) -> Array:
    """Inverse of a rigid transform, using ``R^-1 = R^T`` (9.2.1)."""
    T = np.asarray(transform, dtype=np.float64)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return transform_from(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def check_transform(value: object, field: str) -> Array:
    """Coerce ``value`` to a (4, 4) float64 rigid transform or raise ModelError.

    Checks the shape, finiteness, the bottom row ``[0, 0, 0, 1]`` and that the
    rotation block is orthonormal with determinant 1.
    """
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(f"{field} must be a 4x4 list of numbers") from None
    if T.shape != (4, 4):
        raise ModelError(f"{field} must be a 4x4 list of numbers, not shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ModelError(f"{field} has a non-finite number")
    if np.abs(T[3] - _BOTTOM).max() > TOL.orthonormal:
        raise ModelError(f"{field} must have the bottom row [0, 0, 0, 1]")
    R = T[:3, :3]
    if np.abs(R.T @ R - _UNIT).max() > TOL.orthonormal or np.linalg.det(R) < 0:
        raise ModelError(f"{field} must have a rotation block (orthonormal, determinant 1)")
    return T
