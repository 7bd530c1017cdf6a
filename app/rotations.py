"""Rotation vectors: the log map of a rotation matrix, and pose errors (book 9.4).

A rotation vector ``w`` is the unit axis times the angle (radians, right-hand
rule, angle in [0, pi]); ``rotation_about_axis(w/|w|, |w|)`` gives the matrix
back. The conversion goes through the unit quaternion (Shepperd's method,
taking the largest of the four candidate components), so it stays accurate
for angles near 0 and near pi, where ``acos((trace - 1) / 2)`` does not.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from app.transforms import Array


def quaternion_from_matrix(rotation: ArrayLike) -> Array:
    """Unit quaternions ``wxyz`` with ``w >= 0`` from rotations (..., 3, 3) -> (..., 4)."""
    R = np.asarray(rotation, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = m00 + m11 + m22
    # Four times each component squared; the largest is computed without cancellation.
    cand = np.stack([1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    k = np.argmax(cand, axis=-1)
    big = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], -1)[..., 0], 0.0)) * 2
    d21, d02, d10 = (
        R[..., 2, 1] - R[..., 1, 2],
        R[..., 0, 2] - R[..., 2, 0],
        R[..., 1, 0] - R[..., 0, 1],
    )
    s21, s02, s10 = (
        R[..., 2, 1] + R[..., 1, 2],
        R[..., 0, 2] + R[..., 2, 0],
        R[..., 1, 0] + R[..., 0, 1],
    )
    rows = np.stack(
        [
            np.stack([big * big / 4, d21, d02, d10], -1),
            np.stack([d21, big * big / 4, s10, s02], -1),
            np.stack([d02, s10, big * big / 4, s21], -1),
            np.stack([d10, s02, s21, big * big / 4], -1),
        ],
        -2,
    )  # row k holds 4 * q_k * q
    q = np.take_along_axis(rows, k[..., None, None], -2)[..., 0, :] / big[..., None]
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def rotation_vector(rotation: ArrayLike) -> Array:
    """Axis times angle of rotations (..., 3, 3) -> (..., 3); angle in [0, pi].

    From the skew part ``(R - Rᵀ)/2 = sin(t) [n]x`` while the angle is below
    pi/2 + 1 (accurate there), through the quaternion beyond.
    """
    R = np.asarray(rotation, dtype=np.float64)
    v = 0.5 * np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    angle = np.arctan2(s, c)
    out = v * np.where(s > 0, angle / np.where(s > 0, s, 1.0), 1.0)[..., None]
    far = c < -0.5
    if np.any(far):
        q = quaternion_from_matrix(R[far])
        qs = np.linalg.norm(q[..., 1:], axis=-1)
        out[far] = q[..., 1:] * (2 * np.arctan2(qs, q[..., 0]) / qs)[..., None]
    return out


def rotation_angle(rotation: ArrayLike) -> Array:
    """The angle (radians, [0, pi]) of rotations (..., 3, 3) -> (...)."""
    q = quaternion_from_matrix(rotation)
    return 2 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), q[..., 0])
