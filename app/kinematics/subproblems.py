"""Paden and Kahan's subproblems, on scalars for numba (book 9.3.3's closed forms).

Each turns about a unit axis w through the origin (vectors are taken from a
point on the axis), angles in radians:

- 1 (:func:`angle_about`): the turn taking u onto v (their parts across w);
- 2 (:func:`two_axes`): turns about two meeting axes taking u onto v (two
  solutions);
- 3 (:func:`turns_to_distance`): the two turns after which u is a given
  distance from v;
- 4 (:func:`turns_to_dot`): the two turns after which a turned vector has a
  given dot product with another.

Where a turn is free (a vector along its axis) the caller's ``fallback`` is
the answer. They are compiled (``@njit(cache=True)``) for the spherical
wrist's kernel, one target at a time (numpy's per-call overhead would be most
of the time), and 1 and 3 also run over arrays for the planar arms
(:func:`angle_each`, :func:`turns_to_distance_each`: numba gufuncs that
broadcast like numpy). Small 3-vector and 3x3 helpers come with them,
writing into arrays the caller keeps.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numba import guvectorize, njit

from app.engine.transforms import Array

#: A point this close (relative) to the axis it turns about leaves the angle free.
DEGENERATE = 1e-9


@njit(cache=True)
def dot3(a: Array, b: Array) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def cross3(a: Array, b: Array) -> Array:
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def turn3(w: Array, v: Array, t: float) -> Array:
    c, s = math.cos(t), math.sin(t)
    k = cross3(w, v)
    wv = dot3(w, v) * (1.0 - c)
    return v * c + k * s + w * wv


@njit(cache=True)
def triple(a: Array, b: Array, c: Array) -> float:
    """a · (b × c), with no vector made."""
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


# The wrist's rotations run 12 times a target: written into scratch arrays the
# caller keeps (a small array made per call would be most of the time).
@njit(cache=True)
def rotation3(w: Array, t: float, R: Array) -> None:
    """R (3, 3) := the turn by t about the unit axis w."""
    c, s = math.cos(t), math.sin(t)
    v = 1.0 - c
    x, y, z = w[0], w[1], w[2]
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v


@njit(cache=True)
def mat_mul3(A: Array, B: Array, C: Array) -> None:
    """C := A B (3, 3); C is neither A nor B."""
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True)
def mat_tmul3(A: Array, B: Array, C: Array) -> None:
    """C := Aᵀ B (3, 3); C is neither A nor B."""
    for i in range(3):
        for j in range(3):
            C[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]


@njit(cache=True)
def mat_vec3(A: Array, v: Array, out: Array) -> None:
    """out := A v (3,)."""
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]


@njit(cache=True)
def angle_about(w: Array, u: Array, v: Array, fallback: float) -> float:
    uw, vw = dot3(u, w), dot3(v, w)
    uu, vv = dot3(u, u), dot3(v, v)
    if uu - uw * uw <= DEGENERATE**2 * max(uu, 1e-300) or vv - vw * vw <= DEGENERATE**2 * max(
        vv, 1e-300
    ):
        return fallback
    return math.atan2(triple(w, u, v), dot3(u, v) - uw * vw)


@njit(cache=True)
def turns_to_distance(w: Array, u: Array, v: Array, delta: float) -> tuple[float, float]:
    uw, vw = dot3(u, w), dot3(v, w)
    up, vp = u - uw * w, v - vw * w
    a2, b2 = dot3(up, up), dot3(vp, vp)
    d2 = delta * delta - (uw - vw) ** 2
    base = math.atan2(triple(w, up, vp), dot3(up, vp))
    cos = (a2 + b2 - d2) / max(2.0 * math.sqrt(a2 * b2), 1e-300)
    phi = math.acos(min(1.0, max(-1.0, cos)))
    return base + phi, base - phi


@njit(cache=True)
def turns_to_dot(w: Array, a: Array, b: Array, h: float, fallback: float) -> tuple[float, float]:
    aw = dot3(a, w)
    A = dot3(b, a - aw * w)
    B = triple(b, w, a)
    C = h - aw * dot3(b, w)
    size = math.sqrt(A * A + B * B)
    if size <= DEGENERATE * max(math.sqrt(dot3(b, b)), 1e-300):
        return fallback, fallback
    base = math.atan2(B, A)
    phi = math.acos(min(1.0, max(-1.0, C / size)))
    return base + phi, base - phi


@njit(cache=True)
def two_axes(
    wa: Array, wb: Array, u: Array, v: Array, fallback: float, zp: Array, zm: Array
) -> tuple[float, float, float, float]:
    """(θa, θb) of both solutions with R(wa, θa) R(wb, θb) u = v; zp, zm (3,)
    scratch (the two points the first turn takes u to)."""
    c = dot3(wa, wb)
    n0 = wa[1] * wb[2] - wa[2] * wb[1]
    n1 = wa[2] * wb[0] - wa[0] * wb[2]
    n2 = wa[0] * wb[1] - wa[1] * wb[0]
    ub, va = dot3(u, wb), dot3(v, wa)
    den = c * c - 1.0
    alpha = (c * ub - va) / den
    beta = (c * va - ub) / den
    g2 = (dot3(u, u) - alpha * alpha - beta * beta - 2.0 * c * alpha * beta) / (
        n0 * n0 + n1 * n1 + n2 * n2
    )
    gamma = math.sqrt(max(g2, 0.0))
    zp[0], zp[1], zp[2] = n0 * gamma, n1 * gamma, n2 * gamma
    for i in range(3):
        z0 = alpha * wa[i] + beta * wb[i]
        zm[i] = z0 - zp[i]
        zp[i] += z0
    return (
        angle_about(wa, zp, v, fallback),
        angle_about(wb, u, zp, fallback),
        angle_about(wa, zm, v, fallback),
        angle_about(wb, u, zm, fallback),
    )


def _angle_each(w, u, v, fallback, out):  # the gufunc's body (see angle_each)
    out[0] = angle_about(w, u, v, fallback)


def _turns_to_distance_each(w, u, v, delta, plus, minus):  # see turns_to_distance_each
    plus[0], minus[0] = turns_to_distance(w, u, v, delta)


@cache
def _gufuncs() -> tuple:
    """The two gufuncs, compiled (or loaded from numba's cache) on first use: a
    gufunc with a signature compiles when it is made, and importing this module
    must not compile (the server answers before numba is warm: docs/architecture.md)."""
    angle = guvectorize(["void(float64[:], float64[:], float64[:], float64, float64[:])"],
                        "(k),(k),(k),()->()", cache=True)(_angle_each)
    turns = guvectorize(
        ["void(float64[:], float64[:], float64[:], float64, float64[:], float64[:])"],
        "(k),(k),(k),()->(),()", cache=True)(_turns_to_distance_each)
    return angle, turns


def angle_each(w: Array, u: Array, v: Array, fallback: Array) -> Array:
    """:func:`angle_about` over arrays: w (3,), u, v (..., 3), fallback (...),
    broadcast; the angles (...)."""
    return _gufuncs()[0](w, u, v, fallback)


def turns_to_distance_each(w: Array, u: Array, v: Array, delta: Array) -> tuple[Array, Array]:
    """:func:`turns_to_distance` over arrays: w (3,), u, v (..., 3), delta (...),
    broadcast; both turns (...), (...)."""
    return _gufuncs()[1](w, u, v, delta)
