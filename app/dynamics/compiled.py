"""Inverse dynamics compiled by numba: the algorithms of app.dynamics.reference
(the same frames, formulas and mimic rule) written out per sample, batched over
samples in parallel (``prange``). One sample's work touches only small local
arrays, so a call costs microseconds, and a batch of n costs n of them split
over the cores. Numba compiles on first use and caches the machine code
(``NUMBA_CACHE_DIR`` or ``__pycache__``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike

from app.dynamics.tree import Array, Tree, check_gravity_vector, check_states

#: Batches below this size run on the calling thread (no thread start-up).
PARALLEL_FROM = 64


@njit(cache=True, inline="always")
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
           ) -> tuple[float, float, float]:
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def _pose_axes(q, order, parent, attach, joint_of, kind, point, axis, swing, fold, datum,
               source, gain, offset, T, S):  # pragma: no cover - compiled
    """World transforms T (L, 4, 4) and motion axes S (K, 6) of one sample q (J,)."""
    for idx in range(order.shape[0]):
        i = order[idx]
        k = joint_of[i]
        p = parent[i]
        local = np.empty((4, 4))
        if k >= 0:
            d = q[source[k]] * gain[k] + offset[k] - datum[k]
            if kind[k] == 0:
                al = np.sin(d)
                be = 2.0 * np.sin(0.5 * d) ** 2
            else:
                al = d
                be = 0.0
            for r in range(4):
                for c in range(4):
                    local[r, c] = attach[i, r, c] + al * swing[k, r, c] + be * fold[k, r, c]
        else:
            for r in range(4):
                for c in range(4):
                    local[r, c] = attach[i, r, c]
        if p < 0:
            for r in range(4):
                for c in range(4):
                    T[i, r, c] = local[r, c]
            continue
        for r in range(3):
            for c in range(4):
                acc = T[p, r, 0] * local[0, c] + T[p, r, 1] * local[1, c] \
                    + T[p, r, 2] * local[2, c]
                if c == 3:
                    acc += T[p, r, 3]
                T[i, r, c] = acc
        T[i, 3, 0] = 0.0
        T[i, 3, 1] = 0.0
        T[i, 3, 2] = 0.0
        T[i, 3, 3] = 1.0
        if k >= 0:
            ax = np.empty(3)
            for r in range(3):
                ax[r] = T[p, r, 0] * axis[k, 0] + T[p, r, 1] * axis[k, 1] \
                    + T[p, r, 2] * axis[k, 2]
            if kind[k] == 0:
                pt = np.empty(3)
                for r in range(3):
                    pt[r] = T[p, r, 0] * point[k, 0] + T[p, r, 1] * point[k, 1] \
                        + T[p, r, 2] * point[k, 2] + T[p, r, 3]
                m0, m1, m2 = _cross(pt[0], pt[1], pt[2], ax[0], ax[1], ax[2])
                S[k, 0], S[k, 1], S[k, 2] = ax[0], ax[1], ax[2]
                S[k, 3], S[k, 4], S[k, 5] = m0, m1, m2
            else:
                S[k, 0], S[k, 1], S[k, 2] = 0.0, 0.0, 0.0
                S[k, 3], S[k, 4], S[k, 5] = ax[0], ax[1], ax[2]


@njit(cache=True)
def _world_body(T, i, com, inertia, c, Ic):  # pragma: no cover - compiled
    """Limb i's centre c (3,) and inertia Ic (3, 3) in world coordinates."""
    for r in range(3):
        c[r] = T[i, r, 0] * com[i, 0] + T[i, r, 1] * com[i, 1] + T[i, r, 2] * com[i, 2] \
            + T[i, r, 3]
    RI = np.empty((3, 3))
    for r in range(3):
        for s in range(3):
            RI[r, s] = T[i, r, 0] * inertia[i, 0, s] + T[i, r, 1] * inertia[i, 1, s] \
                + T[i, r, 2] * inertia[i, 2, s]
    for r in range(3):
        for s in range(3):
            Ic[r, s] = RI[r, 0] * T[i, s, 0] + RI[r, 1] * T[i, s, 1] + RI[r, 2] * T[i, s, 2]


@njit(cache=True)
def _rnea_one(q, qd, qdd, g, order, parent, attach, joint_of, limb, kind, point, axis, swing,
              fold, datum, source, gain, offset, mass, com, inertia, out):  # pragma: no cover
    L = order.shape[0]
    K = limb.shape[0]
    T = np.empty((L, 4, 4))
    S = np.empty((K, 6))
    _pose_axes(q, order, parent, attach, joint_of, kind, point, axis, swing, fold, datum,
               source, gain, offset, T, S)
    V = np.zeros((L, 6))
    A = np.zeros((L, 6))
    F = np.zeros((L, 6))
    c = np.empty(3)
    Ic = np.empty((3, 3))
    for idx in range(L):
        i = order[idx]
        k = joint_of[i]
        p = parent[i]
        if p < 0:
            A[i, 3], A[i, 4], A[i, 5] = -g[0], -g[1], -g[2]
        else:
            for r in range(6):
                V[i, r] = V[p, r]
                A[i, r] = A[p, r]
            if k >= 0:
                v = qd[source[k]] * gain[k]
                a = qdd[source[k]] * gain[k]
                w0, w1, w2 = _cross(V[p, 0], V[p, 1], V[p, 2], S[k, 0], S[k, 1], S[k, 2])
                x0, x1, x2 = _cross(V[p, 0], V[p, 1], V[p, 2], S[k, 3], S[k, 4], S[k, 5])
                y0, y1, y2 = _cross(V[p, 3], V[p, 4], V[p, 5], S[k, 0], S[k, 1], S[k, 2])
                for r in range(6):
                    V[i, r] += S[k, r] * v
                    A[i, r] += S[k, r] * a
                A[i, 0] += w0 * v
                A[i, 1] += w1 * v
                A[i, 2] += w2 * v
                A[i, 3] += (x0 + y0) * v
                A[i, 4] += (x1 + y1) * v
                A[i, 5] += (x2 + y2) * v
        m = mass[i]
        if m == 0.0:
            continue
        _world_body(T, i, com, inertia, c, Ic)
        wx, wy, wz, vx, vy, vz = V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5]
        ax_, ay_, az_, lx, ly, lz = A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5]
        t0, t1, t2 = _cross(wx, wy, wz, c[0], c[1], c[2])
        p0, p1, p2 = m * (vx + t0), m * (vy + t1), m * (vz + t2)
        u0, u1, u2 = _cross(ax_, ay_, az_, c[0], c[1], c[2])
        f0, f1, f2 = m * (lx + u0), m * (ly + u1), m * (lz + u2)
        h0, h1, h2 = _cross(c[0], c[1], c[2], p0, p1, p2)
        h0 += Ic[0, 0] * wx + Ic[0, 1] * wy + Ic[0, 2] * wz
        h1 += Ic[1, 0] * wx + Ic[1, 1] * wy + Ic[1, 2] * wz
        h2 += Ic[2, 0] * wx + Ic[2, 1] * wy + Ic[2, 2] * wz
        e0, e1, e2 = _cross(wx, wy, wz, p0, p1, p2)
        n0, n1, n2 = _cross(c[0], c[1], c[2], f0, f1, f2)
        r0, r1, r2 = _cross(wx, wy, wz, h0, h1, h2)
        s0, s1, s2 = _cross(vx, vy, vz, p0, p1, p2)
        F[i, 0] = Ic[0, 0] * ax_ + Ic[0, 1] * ay_ + Ic[0, 2] * az_ + n0 + r0 + s0
        F[i, 1] = Ic[1, 0] * ax_ + Ic[1, 1] * ay_ + Ic[1, 2] * az_ + n1 + r1 + s1
        F[i, 2] = Ic[2, 0] * ax_ + Ic[2, 1] * ay_ + Ic[2, 2] * az_ + n2 + r2 + s2
        F[i, 3], F[i, 4], F[i, 5] = f0 + e0, f1 + e1, f2 + e2
    for r in range(out.shape[0]):
        out[r] = 0.0
    for idx in range(L - 1, -1, -1):
        i = order[idx]
        k = joint_of[i]
        p = parent[i]
        if k >= 0:
            tau = 0.0
            for r in range(6):
                tau += S[k, r] * F[i, r]
            out[source[k]] += gain[k] * tau
        if p >= 0:
            for r in range(6):
                F[p, r] += F[i, r]


@njit(cache=True, parallel=True)
def _rnea_batch(Q, Qd, Qdd, g, order, parent, attach, joint_of, limb, kind, point, axis, swing,
                fold, datum, source, gain, offset, mass, com, inertia, out):  # pragma: no cover
    for s in prange(Q.shape[0]):
        _rnea_one(Q[s], Qd[s], Qdd[s], g, order, parent, attach, joint_of, limb, kind, point,
                  axis, swing, fold, datum, source, gain, offset, mass, com, inertia, out[s])


@njit(cache=True)
def _rnea_serial(Q, Qd, Qdd, g, order, parent, attach, joint_of, limb, kind, point, axis,
                 swing, fold, datum, source, gain, offset, mass, com, inertia, out
                 ):  # pragma: no cover
    for s in range(Q.shape[0]):
        _rnea_one(Q[s], Qd[s], Qdd[s], g, order, parent, attach, joint_of, limb, kind, point,
                  axis, swing, fold, datum, source, gain, offset, mass, com, inertia, out[s])


@njit(cache=True)
def _crba_one(q, order, parent, attach, joint_of, limb, kind, point, axis, swing, fold, datum,
              source, gain, offset, mass, com, inertia, out):  # pragma: no cover
    L = order.shape[0]
    K = limb.shape[0]
    T = np.empty((L, 4, 4))
    S = np.empty((K, 6))
    _pose_axes(q, order, parent, attach, joint_of, kind, point, axis, swing, fold, datum,
               source, gain, offset, T, S)
    IC = np.zeros((L, 6, 6))
    c = np.empty(3)
    Ic = np.empty((3, 3))
    C = np.empty((3, 3))
    for i in range(L):
        m = mass[i]
        if m == 0.0:
            continue
        _world_body(T, i, com, inertia, c, Ic)
        C[0, 0], C[0, 1], C[0, 2] = 0.0, -c[2], c[1]
        C[1, 0], C[1, 1], C[1, 2] = c[2], 0.0, -c[0]
        C[2, 0], C[2, 1], C[2, 2] = -c[1], c[0], 0.0
        for r in range(3):
            for s in range(3):
                acc = 0.0
                for t in range(3):
                    acc += C[r, t] * C[s, t]
                IC[i, r, s] = Ic[r, s] + m * acc
                IC[i, r, 3 + s] = m * C[r, s]
                IC[i, 3 + r, s] = m * C[s, r]
            IC[i, 3 + r, 3 + r] = m
    for idx in range(L - 1, -1, -1):
        i = order[idx]
        p = parent[i]
        if p >= 0:
            for r in range(6):
                for s in range(6):
                    IC[p, r, s] += IC[i, r, s]
    MK = np.zeros((K, K))
    f = np.empty(6)
    for k in range(K):
        i = limb[k]
        for r in range(6):
            acc = 0.0
            for s in range(6):
                acc += IC[i, r, s] * S[k, s]
            f[r] = acc
        j = i
        while j >= 0:
            a = joint_of[j]
            if a >= 0:
                acc = 0.0
                for r in range(6):
                    acc += S[a, r] * f[r]
                MK[a, k] = acc
                MK[k, a] = acc
            j = parent[j]
    for r in range(out.shape[0]):
        for s in range(out.shape[1]):
            out[r, s] = 0.0
    for a in range(K):
        for b in range(K):
            out[source[a], source[b]] += gain[a] * gain[b] * MK[a, b]


@njit(cache=True, parallel=True)
def _crba_batch(Q, order, parent, attach, joint_of, limb, kind, point, axis, swing, fold, datum,
                source, gain, offset, mass, com, inertia, out):  # pragma: no cover
    for s in prange(Q.shape[0]):
        _crba_one(Q[s], order, parent, attach, joint_of, limb, kind, point, axis, swing, fold,
                  datum, source, gain, offset, mass, com, inertia, out[s])


def _arrays(tree: Tree) -> tuple:
    return (tree.order, tree.parent, tree.attach, tree.joint_of, tree.limb, tree.kind,
            tree.point, tree.axis, tree.swing, tree.fold, tree.datum, tree.source, tree.gain,
            tree.offset, tree.mass, tree.com, tree.inertia)


def rnea(tree: Tree, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
         gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """τ (n, J) as app.dynamics.reference.rnea, compiled; batches in parallel."""
    Q, Qd, Qdd = check_states(tree, q, qd, qdd)
    g = check_gravity_vector(gravity)
    out = np.empty((len(Q), tree.free))
    run = _rnea_batch if len(Q) >= PARALLEL_FROM else _rnea_serial
    run(Q, Qd, Qdd, g, *_arrays(tree), out)  # type: ignore[call-arg]
    return out


def gravity_torques(tree: Tree, q: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """g(q) (n, J), compiled."""
    return rnea(tree, q, None, None, gravity)


def mass_matrix(tree: Tree, q: ArrayLike) -> Array:
    """M(q) (n, J, J) as app.dynamics.reference.mass_matrix, compiled, in parallel."""
    Q, _, _ = check_states(tree, q)
    out = np.empty((len(Q), tree.free, tree.free))
    _crba_batch(Q, *_arrays(tree), out)  # type: ignore[call-arg]
    return out
