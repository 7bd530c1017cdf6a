"""Inverse dynamics in numpy, vectorised over samples: the reference the compiled
kernels (app.dynamics.compiled) are checked against.

Spatial vectors in world coordinates, angular part first: a body's velocity
``V = (ω, v)`` (v the velocity of the body point at the world origin), a force
``F = (n, f)`` (n the moment about the world origin). With the joint axes S of
app.dynamics.tree, the recursive Newton–Euler algorithm (Featherstone,
*Rigid Body Dynamics Algorithms*, 5.3, in the "spatial" frame):

- out, parents first: ``V_i = V_p + S q̇``, ``A_i = A_p + S q̈ + (V_p × S) q̇``,
  with a root's ``V = 0`` and ``A = (0, -g)`` (gravity as an upward acceleration);
- each body: ``F_i = I_i A_i + V_i ×* (I_i V_i)``, I_i its spatial inertia in
  world coordinates (mass m, centre c, inertia I_c about c);
- in, children first: ``F_p += F_i``, and the joint's ``τ = Sᵀ F_i``.

The joint-space mass matrix is the composite-rigid-body algorithm in the same
frame: ``M_kl = S_kᵀ (I^C_l S_l)`` for joint k on the path from the root to
joint l's limb (I^C the spatial inertia of the limb and all it carries), then
``Eᵀ M E`` over the mimics (app.dynamics.tree.Tree.selection).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from app.dynamics.tree import Array, Tree, check_gravity_vector, check_states


def _cross(a: Array, b: Array) -> Array:
    """a × b over (..., 3) arrays (written out: np.cross is slow on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _posed(tree: Tree, q: Array) -> tuple[Array, Array]:
    """World transforms (L, n, 4, 4) and motion axes S (K, n, 6) for q (n, J)."""
    n = len(q)
    L = len(tree.parent)
    T = np.zeros((L, n, 4, 4))
    S = np.zeros((len(tree.limb), n, 6))
    d = (q[:, tree.source] * tree.gain + tree.offset - tree.datum).T  # (K, n)
    revolute = (tree.kind == 0)[:, None]
    alpha = np.where(revolute, np.sin(d), d)
    beta = np.where(revolute, 2.0 * np.sin(0.5 * d) ** 2, 0.0)
    for i in tree.order:
        k, p = tree.joint_of[i], tree.parent[i]
        local = (tree.attach[i] + alpha[k, :, None, None] * tree.swing[k]
                 + beta[k, :, None, None] * tree.fold[k]) if k >= 0 else tree.attach[i]
        T[i] = local if p < 0 else T[p] @ local
        if k >= 0 and p >= 0:
            axis = T[p, :, :3, :3] @ tree.axis[k]
            if tree.kind[k] == 0:
                point = T[p, :, :3, :3] @ tree.point[k] + T[p, :, :3, 3]
                S[k] = np.concatenate([axis, _cross(point, axis)], axis=1)
            else:
                S[k, :, 3:] = axis
    return T, S


def _world_inertia(tree: Tree, T: Array) -> tuple[Array, Array, Array]:
    """Each body's mass (L,), world centre (L, n, 3) and inertia about it (L, n, 3, 3)."""
    R = T[..., :3, :3]
    c = np.einsum("lnij,lj->lni", R, tree.com) + T[..., :3, 3]
    Ic = R @ tree.inertia[:, None] @ np.swapaxes(R, -1, -2)
    return tree.mass, c, Ic


def _body_force(m: float, c: Array, Ic: Array, V: Array, A: Array) -> Array:
    """``I A + V ×* (I V)`` for one body over samples: (n, 6)."""
    w, v, al, a = V[:, :3], V[:, 3:], A[:, :3], A[:, 3:]
    p = m * (v + _cross(w, c))                       # linear momentum
    h = np.einsum("nij,nj->ni", Ic, w) + _cross(c, p)  # angular momentum about the origin
    f_lin = m * (a + _cross(al, c))
    f = f_lin + _cross(w, p)
    n = np.einsum("nij,nj->ni", Ic, al) + _cross(c, f_lin) + _cross(w, h) + _cross(v, p)
    return np.concatenate([n, f], axis=1)


def rnea(tree: Tree, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
         gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """τ (n, J): the joint torques (N m) and forces (N) that make the tree follow
    q, q̇, q̈ (n, J) under ``gravity`` (m/s²); τ = M q̈ + C q̇ + g."""
    q, qd, qdd = check_states(tree, q, qd, qdd)
    g = check_gravity_vector(gravity)
    n, L = len(q), len(tree.parent)
    T, S = _posed(tree, q)
    qdK = (qd[:, tree.source] * tree.gain).T
    qddK = (qdd[:, tree.source] * tree.gain).T
    V, A, F = np.zeros((L, n, 6)), np.zeros((L, n, 6)), np.zeros((L, n, 6))
    m, c, Ic = _world_inertia(tree, T)
    for i in tree.order:
        k, p = tree.joint_of[i], tree.parent[i]
        if p < 0:
            A[i, :, 3:] = -g
        else:
            V[i], A[i] = V[p], A[p]
            if k >= 0:
                s = S[k]
                wp, vp = V[p, :, :3], V[p, :, 3:]
                sdot = np.concatenate([_cross(wp, s[:, :3]),
                                       _cross(wp, s[:, 3:]) + _cross(vp, s[:, :3])], axis=1)
                V[i] = V[p] + s * qdK[k, :, None]
                A[i] = A[p] + s * qddK[k, :, None] + sdot * qdK[k, :, None]
        F[i] = _body_force(m[i], c[i], Ic[i], V[i], A[i])
    tauK = np.zeros((n, len(tree.limb)))
    for i in tree.order[::-1]:
        k, p = tree.joint_of[i], tree.parent[i]
        if k >= 0:
            tauK[:, k] = np.einsum("ni,ni->n", S[k], F[i])
        if p >= 0:
            F[p] += F[i]
    return tree.reduce(tauK)


def gravity_torques(tree: Tree, q: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Array:
    """g(q) (n, J): the torques that hold the tree still at q under ``gravity``."""
    return rnea(tree, q, None, None, gravity)


def spatial_inertia(m: float, c: Array, Ic: Array) -> Array:
    """(n, 6, 6) world spatial inertias at the origin from mass, centres (n, 3) and
    inertias about them (n, 3, 3): ``[[I_c + m [c]x[c]xᵀ, m [c]x], [m [c]xᵀ, m 1]]``."""
    n = len(c)
    C = np.zeros((n, 3, 3))
    C[:, 0, 1], C[:, 0, 2], C[:, 1, 2] = -c[:, 2], c[:, 1], -c[:, 0]
    C -= np.swapaxes(C, 1, 2)
    out = np.zeros((n, 6, 6))
    out[:, :3, :3] = Ic + m * C @ np.swapaxes(C, 1, 2)
    out[:, :3, 3:] = m * C
    out[:, 3:, :3] = m * np.swapaxes(C, 1, 2)
    out[:, 3:, 3:] = m * np.eye(3)
    return out


def mass_matrix(tree: Tree, q: ArrayLike) -> Array:
    """M(q) (n, J, J), symmetric: τ = M q̈ at rest without gravity (kg m², kg, kg m)."""
    q, _, _ = check_states(tree, q)
    n, L, K = len(q), len(tree.parent), len(tree.limb)
    T, S = _posed(tree, q)
    m, c, Ic = _world_inertia(tree, T)
    IC = np.stack([spatial_inertia(m[i], c[i], Ic[i]) for i in range(L)])
    for i in tree.order[::-1]:
        if tree.parent[i] >= 0:
            IC[tree.parent[i]] += IC[i]
    MK = np.zeros((n, K, K))
    for k in range(K):
        i = tree.limb[k]
        f = np.einsum("nij,nj->ni", IC[i], S[k])
        j = i
        while j >= 0:  # the joints on the path from limb i to its root
            a = tree.joint_of[j]
            if a >= 0:
                MK[:, a, k] = MK[:, k, a] = np.einsum("ni,ni->n", S[a], f)
            j = tree.parent[j]
    E = tree.selection()
    return np.swapaxes(E, 0, 1) @ MK @ E
