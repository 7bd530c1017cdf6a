"""Closed-form inverse kinematics where it exists (book 9.3.3).

The arm is read from its geometry, never its name: the path to the tool is
written as a chain (:func:`app.kinematics.chain.assembly_to_chain` for an
assembly) and posed once at q = 0, which gives every joint's world axis line
(unit direction ``w_j`` through ``r_j``) and the tool's pose ``M``. The chain
then moves exactly as the product of exponentials
``T(q) = e^(ξ1 q1) · ... · e^(ξJ qJ) · M`` (a turn by q_j about line j, or a
slide by q_j along w_j), and three kinds of arm are solved by formula:

- **spherical wrist** (six revolute axes; the Puma, most industrial arms):
  axes 4 and 5 meet in a point c and axis 6 passes through it. Then c is
  fixed by joints 4-6 for every q (each turns about a line through c), so it
  is found from the target alone, ``c = T_target · M⁻¹ · c(0)``, and the arm
  decouples. Position (q1..q3): when axes 1 and 2 meet in a shoulder point s,
  ``|c − s|`` depends on q3 alone (two elbow solutions), then q1, q2 turn
  the elbow's wrist point onto c about two meeting axes (two shoulder
  solutions: lefty and righty); when instead axes 2 and 3 are parallel
  (shoulder offset from the waist, as on most industrial arms), q1 puts c in
  the plane that the parallel axes sweep (two solutions), then q3 and q2 as
  a planar two-link arm. Orientation (q4..q6): ``R(w4,q4)·R(w5,q5)·R(w6,q6)
  = (R1 R2 R3)ᵀ · R_target · M_Rᵀ``; q4, q5 point axis 6 (two solutions: the
  wrist flip), then q6 turns about it. Up to 2 × 2 × 2 = 8 solutions.
  Shoulder offsets (d), link lengths and elbow offsets (a2, a3, d4 of the
  Puma's D-H table) are all in the axis lines; the axes need not be at right
  angles.
- **planar** (SCARA, planar arms): every revolute axis parallel to one
  direction w and at most one slide, along w. Slides along w commute with
  turns about lines parallel to w, so the slide is the height along w; two
  revolute axes place a point by the law of cosines (elbow left and right:
  2 solutions), a third turns the tool about w. For a position target the
  revolute joints at the end whose axes pass through the tool point (a SCARA's
  wrist) do not move it: they keep the seed's values.
- **cartesian** (gantry): up to three slides along independent directions:
  ``q = D⁺ (p − p0)``, one solution.

The subproblems are Paden and Kahan's (rotate a point onto a point about one
axis, about two meeting axes, or to a given distance from a point), worked
on arrays: N targets and their 2, 4 or 8 branches at once. Every candidate is
then checked by forward kinematics with the same strict test as
:func:`app.kinematics.ik.solve_ik` (``TOL.ik_position`` m, ``TOL.ik_orientation``
rad) and against the joint limits: a revolute joint is taken by whole turns to
the value within its limits nearest the seed (a joint without limits wraps
into [-pi, pi)). Where a branch is undetermined (wrist axes 4 and 6 in line,
q5 = 0 on the Puma: only q4 + q6 matters) the seed's value is kept for the
first of the pair.

Detection also solves a few random poses of the arm (within its limits) and
accepts the arm only when every one is reached, so an arm that meets the
conditions only by rounding is refused rather than answered wrongly.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.transforms import Array
from app.kinematics.chain import Chain, forward
from app.kinematics.ik import _errors, _Goal, _goal, _reached, distinct, random_q
from app.kinematics.jacobian import Kinematics, ToolSpec, kinematics

KINDS = ("spherical wrist", "planar", "cartesian")
#: Two axis lines closer than this (times the arm's size, at least 1 m) meet.
MEET = 1e-9
#: |w_a × w_b| below this makes two unit axis directions parallel.
PARALLEL = 1e-9
#: A point this close (relative) to the axis it turns about leaves the angle free.
DEGENERATE = 1e-9
#: Random poses solved when an arm is detected, each of which must be reached.
SELF_TEST = 12


# -- small vector helpers over (..., 3) arrays ---------------------------------------
def _dot(a: Array, b: Array) -> Array:
    return np.einsum("...i,...i->...", a, b)


def _skew(w: Array) -> Array:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@dataclass(frozen=True, eq=False)
class _Axis:
    """One axis line of the arm at q = 0: unit direction w (3,) through r (3,),
    K = [w]x and K² for turns by Rodrigues' formula."""

    w: Array
    r: Array
    K: Array
    K2: Array

    @staticmethod
    def of(w: Array, r: Array) -> _Axis:
        K = _skew(w)
        return _Axis(w, r, K, K @ K)

    def turn(self, v: Array, theta: Array) -> Array:
        """Vectors v (..., 3) turned by theta (...) about w."""
        c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
        return v + s * (v @ self.K.T) + (1.0 - c) * (v @ self.K2.T)

    def matrix(self, theta: Array) -> Array:
        """Rotations (..., 3, 3) by theta about w."""
        s, c = np.sin(theta)[..., None, None], np.cos(theta)[..., None, None]
        return np.eye(3) + s * self.K + (1.0 - c) * self.K2

    def angle(self, u: Array, v: Array, fallback: Array) -> Array:
        """Paden-Kahan 1: the turn about w taking vector u (..., 3) onto v
        (their parts across w); ``fallback`` (broadcast) where either part is
        (nearly) zero, as the angle is then free."""
        uw, vw = _dot(u, self.w), _dot(v, self.w)
        num = _dot(u @ self.K.T, v)  # w · (u × v)
        den = _dot(u, v) - uw * vw
        uu = _dot(u, u) - uw * uw
        vv = _dot(v, v) - vw * vw
        free = (uu <= DEGENERATE**2 * np.maximum(_dot(u, u), 1e-300)) | (
            vv <= DEGENERATE**2 * np.maximum(_dot(v, v), 1e-300)
        )
        return np.where(free, fallback, np.arctan2(num, den))

    def to_distance(self, u: Array, v: Array, delta: Array) -> Array:
        """Paden-Kahan 3: the two turns (..., 2) about w after which u (from a
        point on the axis) is ``delta`` from v (from the same point). Out of
        reach, both give the nearest approach (the arccos clipped)."""
        uw, vw = _dot(u, self.w), _dot(v, self.w)
        up, vp = u - uw[..., None] * self.w, v - vw[..., None] * self.w
        a2, b2 = _dot(up, up), _dot(vp, vp)
        d2 = delta * delta - (uw - vw) ** 2
        base = np.arctan2(_dot(up @ self.K.T, vp), _dot(up, vp))
        cos = (a2 + b2 - d2) / np.maximum(2.0 * np.sqrt(a2 * b2), 1e-300)
        phi = np.arccos(np.clip(cos, -1.0, 1.0))
        return base[..., None] + np.stack([phi, -phi], axis=-1)

    def to_plane(self, a: Array, b: Array, h: Array, fallback: Array) -> Array:
        """Paden-Kahan 4: the two turns (..., 2) about w with ``(R a) · b = h``
        (a (3,), b (..., 3)); the nearest where there is none, ``fallback``
        where every turn gives the same."""
        aw = _dot(a, self.w)
        ap = a - aw * self.w
        A = _dot(b, ap)
        B = _dot(b, self.K @ a)
        C = h - aw * _dot(b, self.w)
        size = np.sqrt(A * A + B * B)
        free = size <= DEGENERATE * np.maximum(np.sqrt(_dot(b, b)), 1e-300)
        base = np.where(free, fallback, np.arctan2(B, A))
        phi = np.where(free, 0.0, np.arccos(np.clip(C / np.where(free, 1.0, size), -1.0, 1.0)))
        return base[..., None] + np.stack([phi, -phi], axis=-1)


def _two_axes(
    a: _Axis, b: _Axis, u: Array, v: Array, fallback_a: Array, fallback_b: Array
) -> tuple[Array, Array]:
    """Paden-Kahan 2: the two pairs (θa, θb), each (..., 2), with
    ``R(wa, θa) · R(wb, θb) · u = v`` for meeting axes (u, v from the meeting point).

    z = R(wb, θb) u = R(wa, -θa) v keeps u's part along wb and v's along wa:
    ``z = α wa + β wb ± γ (wa × wb)``. Out of reach γ² < 0 is taken as 0 (the
    nearest); ``fallback_a`` / ``fallback_b`` where an angle is free."""
    c = float(a.w @ b.w)
    n = np.cross(a.w, b.w)
    ub, va = _dot(u, b.w), _dot(v, a.w)
    den = c * c - 1.0
    alpha = (c * ub - va) / den
    beta = (c * va - ub) / den
    g2 = (_dot(u, u) - alpha**2 - beta**2 - 2.0 * c * alpha * beta) / float(n @ n)
    gamma = np.sqrt(np.maximum(g2, 0.0))
    z0 = alpha[..., None] * a.w + beta[..., None] * b.w
    z = z0[..., None, :] + np.stack([gamma, -gamma], axis=-1)[..., None] * n  # (..., 2, 3)
    tb = b.angle(u[..., None, :], z, fallback_b[..., None])
    ta = a.angle(z, v[..., None, :], fallback_a[..., None])
    return ta, tb


def _meet(a: _Axis, b: _Axis, scale: float) -> Array | None:
    """The point where two axis lines meet, or None (parallel, or apart)."""
    n = np.cross(a.w, b.w)
    nn = float(n @ n)
    if nn <= PARALLEL**2:
        return None
    d = b.r - a.r
    if abs(float(d @ n)) / math.sqrt(nn) > MEET * scale:
        return None
    # closest points a.r + s a.w, b.r + t b.w
    c = float(a.w @ b.w)
    s = (float(d @ a.w) - c * float(d @ b.w)) / (1.0 - c * c)
    t = (c * float(d @ a.w) - float(d @ b.w)) / (1.0 - c * c)
    return 0.5 * (a.r + s * a.w + b.r + t * b.w)


def _through(a: _Axis, p: Array, scale: float) -> bool:
    d = p - a.r
    return float(np.linalg.norm(d - (d @ a.w) * a.w)) <= MEET * scale


def _parallel(a: _Axis, b: _Axis) -> bool:
    return float(np.linalg.norm(np.cross(a.w, b.w))) <= PARALLEL


def _across(w: Array) -> Array:
    """A unit vector across w."""
    x = np.cross(w, np.eye(3)[int(np.argmin(np.abs(w)))])
    return x / np.linalg.norm(x)


# -- the three kinds of arm ------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Wrist:
    """Six revolute axes, the last three meeting in the wrist centre."""

    axes: tuple[_Axis, ...]
    M: Array  # (4, 4) the tool at q = 0
    centre: Array  # (3,) wrist centre at q = 0
    in_tool: Array  # (3,) the wrist centre in tool coordinates
    shoulder: Array | None  # (3,) where axes 1 and 2 meet, or None (axes 2, 3 parallel)
    across: Array  # (3,) a unit vector across axis 6
    branches = 8
    poses, positions = True, False

    def candidates(self, p: Array, R: Array | None, seed: Array) -> Array:
        """p (N, 3), R (N, 3, 3), seed (N, 6) -> every branch (N, 8, 6)."""
        a1, a2, a3, a4, a5, a6 = self.axes
        n = len(p)
        c = np.einsum("nij,j->ni", R, self.in_tool) + p  # the target's wrist centre
        s1, s4 = seed[:, 0], seed[:, 3]
        if self.shoulder is not None:
            s = self.shoulder
            t3 = a3.to_distance(self.centre - a3.r, s - a3.r, np.linalg.norm(c - s, axis=1))
            elbow = a3.r + a3.turn(self.centre - a3.r, t3)  # (N, 2, 3)
            rep = np.broadcast_to(s1[:, None], (n, 2))
            t1, t2 = _two_axes(
                a1, a2, elbow - s, np.broadcast_to((c - s)[:, None], elbow.shape), rep, rep
            )  # (N, 2 elbow, 2 shoulder)
            t3 = np.broadcast_to(t3[..., None], t1.shape)
            t1, t2, t3 = (np.swapaxes(t, 1, 2) for t in (t1, t2, t3))  # (N, shoulder, elbow)
        else:
            t1 = a1.to_plane(a2.w, c - a1.r, float(a2.w @ (self.centre - a1.r)), s1)  # (N, 2)
            c1 = a1.r + a1.turn((c - a1.r)[:, None], -t1)  # (N, 2, 3) c undone by q1
            dist = np.linalg.norm(c1 - a2.r, axis=-1)
            t3 = a3.to_distance(self.centre - a3.r, a2.r - a3.r, dist)  # (N, 2, 2)
            elbow = a3.r + a3.turn(self.centre - a3.r, t3)  # (N, 2, 2, 3)
            t2 = a2.angle(elbow - a2.r, c1[:, :, None] - a2.r, seed[:, 1, None, None])
            t1 = np.broadcast_to(t1[..., None], t2.shape)
        t1, t2, t3 = (t.reshape(n, 4) for t in (t1, t2, t3))
        R3 = a1.matrix(t1) @ a2.matrix(t2) @ a3.matrix(t3)  # (N, 4, 3, 3)
        G = np.swapaxes(R3, -1, -2) @ (R @ self.M[:3, :3].T)[:, None]
        aim = G @ a6.w  # (N, 4, 3): where axis 6 must point
        rep = np.broadcast_to(s4[:, None], (n, 4))
        t4, t5 = _two_axes(a4, a5, np.broadcast_to(a6.w, aim.shape), aim, rep, rep)  # (N, 4, 2)
        H = np.swapaxes(a4.matrix(t4) @ a5.matrix(t5), -1, -2) @ G[:, :, None]
        t6 = a6.angle(self.across, H @ self.across, seed[:, 5, None, None])
        arm = np.stack([t1, t2, t3], axis=-1)[:, :, None]  # (N, 4, 1, 3)
        wrist = np.stack([t4, t5, t6], axis=-1)  # (N, 4, 2, 3)
        q = np.concatenate([np.broadcast_to(arm, wrist.shape), wrist], axis=-1)
        return q.reshape(n, 8, 6)


@dataclass(frozen=True, eq=False)
class _Planar:
    """Revolute axes parallel to w, at most one slide along w (SCARA, planar arms).

    Pose targets (two or three revolute joints): the first two place a point
    on the third's axis (or the tool point when there are two), the third
    turns the tool about w. Position targets: the two revolute joints left
    once those at the end whose axes pass through the tool point are taken
    out (they keep the seed's values) place the tool point."""

    axes: tuple[_Axis, ...]
    M: Array
    w: Array
    slide: int | None
    turning: int | None  # pose targets: the revolute joint that turns the tool
    placing: tuple[int, ...]  # pose targets: the two that place a point
    placing_point: tuple[int, ...]  # position targets: the two that place the tool point
    across: Array
    poses: bool
    positions: bool
    branches = 2

    def candidates(self, p: Array, R: Array | None, seed: Array) -> Array:
        """p (N, 3), R (N, 3, 3) or None, seed (N, J) -> both branches (N, 2, J)."""
        pose = R is not None and self.turning is not None
        i, j = self.placing if R is not None else self.placing_point
        a, b = self.axes[i], self.axes[j]
        q = np.repeat(seed[:, None], 2, axis=1)
        if pose:
            point = self.axes[self.turning].r  # on the turning axis: that turn keeps it
            in_tool = self.M[:3, :3].T @ (point - self.M[:3, 3])
            target = np.einsum("nij,j->ni", R, in_tool) + p
        else:
            point, target = self.M[:3, 3], p
        h = _dot(target - point, self.w)
        if self.slide is not None:
            q[:, :, self.slide] = (h / float(self.axes[self.slide].w @ self.w))[:, None]
        level = target - h[:, None] * self.w  # the target brought to the arm's height
        tj = b.to_distance(point - b.r, a.r - b.r, np.linalg.norm(level - a.r, axis=1))  # (N, 2)
        moved = b.r + b.turn(point - b.r, tj)  # (N, 2, 3)
        ti = a.angle(moved - a.r, (level - a.r)[:, None], seed[:, i, None])
        q[:, :, i], q[:, :, j] = ti, tj
        if pose:
            k = self.axes[self.turning]
            H = np.swapaxes(a.matrix(ti) @ b.matrix(tj), -1, -2) @ (R @ self.M[:3, :3].T)[:, None]
            q[:, :, self.turning] = k.angle(
                self.across, H @ self.across, seed[:, self.turning, None]
            )
        return q


@dataclass(frozen=True, eq=False)
class _Cartesian:
    """Up to three slides along independent directions (a gantry)."""

    M: Array
    inverse: Array  # (J, 3) pseudo-inverse of the slide directions
    branches = 1
    poses = positions = True

    def candidates(self, p: Array, R: Array | None, seed: Array) -> Array:
        return ((p - self.M[:3, 3]) @ self.inverse.T)[:, None]


_Solver = _Wrist | _Planar | _Cartesian


def _detect(chain: Chain) -> tuple[str, _Solver] | None:
    """The kind of ``chain`` and its solver, from the axis lines at q = 0."""
    J = chain.dof
    T0, w, r = forward(chain, np.zeros(J), with_axes=True, check=False)
    axes = tuple(_Axis.of(w[j] / np.linalg.norm(w[j]), r[j]) for j in range(J))
    scale = max(1.0, float(np.abs(r).max()), float(np.abs(T0[:3, 3]).max()))
    slides = tuple(np.flatnonzero(chain.prismatic).tolist())
    turns = tuple(np.flatnonzero(~chain.prismatic).tolist())
    if J == 6 and not slides:
        centre = _meet(axes[3], axes[4], scale)
        if centre is None or not _through(axes[5], centre, scale) or _parallel(axes[4], axes[5]):
            return None
        shoulder = _meet(axes[0], axes[1], scale)
        if shoulder is None and not (
            _parallel(axes[1], axes[2]) and not _parallel(axes[0], axes[1])
        ):
            return None
        in_tool = T0[:3, :3].T @ (centre - T0[:3, 3])
        return "spherical wrist", _Wrist(axes, T0, centre, in_tool, shoulder, _across(axes[5].w))
    if turns:
        up = axes[turns[0]].w
        if len(slides) > 1 or not all(_parallel(axes[j], axes[turns[0]]) for j in range(J)):
            return None
        kept = []  # revolute joints at the end whose axes pass through the tool point
        for j in reversed(turns):  # slides along w keep the tool point on these axes
            if not _through(axes[j], T0[:3, 3], scale):
                break
            kept.append(j)
        point = tuple(j for j in turns if j not in kept)
        poses, positions = len(turns) in (2, 3), len(point) == 2
        if not (poses or positions):
            return None
        return "planar", _Planar(
            axes,
            T0,
            up,
            slides[0] if slides else None,
            turns[2] if len(turns) == 3 else None,
            turns[:2],
            point if positions else (),
            _across(up),
            poses,
            positions,
        )
    D = w.T  # (3, J) slide directions
    if J <= 3 and np.linalg.matrix_rank(D, tol=PARALLEL) == J:
        return "cartesian", _Cartesian(T0, np.linalg.pinv(D))
    return None


# -- the arm's closed form ---------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ClosedForm:
    """The closed form of one tool of an arm: kind (one of :data:`KINDS`),
    the :class:`Kinematics` it answers for, the tool's path as a chain and the
    columns of q that path takes (None: all, in order; the other joints keep
    the seed's values)."""

    kind: str
    kin: Kinematics
    chain: Chain
    columns: NDArray[np.int64] | None
    solver: _Solver

    @property
    def branches(self) -> int:
        """Candidates per target: 8 (spherical wrist), 2 (planar) or 1 (cartesian)."""
        return self.solver.branches

    def handles(self, position_only: bool) -> bool:
        """Whether targets of this kind (positions, or full poses) have a closed form."""
        return self.solver.positions if position_only else self.solver.poses

    def candidates(self, goal: _Goal, seeds: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Every branch (N, B, J) for the targets of ``goal`` from seeds (N, J),
        each revolute joint taken by whole turns to the value within its limits
        nearest the seed (without limits: into [-pi, pi)), and whether every
        joint of the branch is then within its limits (N, B)."""
        cols = self.columns
        sub = seeds if cols is None else seeds[:, cols]
        Q = self.solver.candidates(goal.p[:, 0], None if goal.R is None else goal.R[:, 0], sub)
        if cols is not None:
            full = np.repeat(seeds[:, None], Q.shape[1], axis=1)
            full[..., cols] = Q
            Q = full
        return _within(self.kin, Q, seeds)

    def solve(self, goal: _Goal, seeds: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Candidates (N, B, J) and which are solutions (N, B): within limits
        and on the target by forward kinematics (the strict IK check)."""
        Q, inside = self.candidates(goal, seeds)
        n, b, J = Q.shape
        T = self.kin.forward(Q.reshape(n * b, J), check=False)
        _, pos, ori = _errors(T, goal.repeat(b))
        return Q, inside & _reached(pos, ori).reshape(n, b)


def _within(kin: Kinematics, Q: Array, seeds: Array) -> tuple[Array, NDArray[np.bool_]]:
    lo, hi = kin.limits[:, 0], kin.limits[:, 1]
    wrapped = np.where(kin.prismatic, Q, (Q + np.pi) % (2 * np.pi) - np.pi)
    turns = 2 * np.pi * np.arange(-2, 3) * ~kin.prismatic[:, None]  # (J, 5)
    options = wrapped[..., None] + turns
    inside = (options >= lo[:, None] - 1e-12) & (options <= hi[:, None] + 1e-12)
    gap = np.where(inside, np.abs(options - seeds[:, None, :, None]), np.inf)
    pick = np.take_along_axis(options, np.argmin(gap, axis=-1)[..., None], axis=-1)[..., 0]
    ok = inside.any(axis=-1)
    out = np.where(ok & ~kin.free, pick, wrapped)
    return out, ok.all(axis=-1)


_FOUND: weakref.WeakKeyDictionary[Kinematics, ClosedForm | None] = weakref.WeakKeyDictionary()


def closed_form(
    model: Chain | Assembly | Kinematics, tool: ToolSpec | Sequence[ToolSpec] = None
) -> ClosedForm | None:
    """The closed form of the arm's tool, or None where there is none (several
    tools, seven axes, axes that meet no condition of the module docstring).

    Detected once per :class:`Kinematics` from its geometry and confirmed on
    ``SELF_TEST`` random poses within the limits (each must be reached)."""
    kin = model if isinstance(model, Kinematics) else kinematics(model, tool)
    if kin in _FOUND:
        return _FOUND[kin]
    found = None
    if len(kin.tools) == 1:
        if isinstance(kin.model, Chain):
            path: tuple[Chain, NDArray[np.int64] | None] | None = (kin.model, None)
        else:
            path = kin._paths[0] if kin._paths else None
        detected = None if path is None else _detect(path[0])
        if detected is not None:
            found = ClosedForm(detected[0], kin, path[0], path[1], detected[1])
            if not _confirmed(found):
                found = None
    _FOUND[kin] = found
    return found


def _confirmed(cf: ClosedForm) -> bool:
    rng = np.random.default_rng(0)
    q = random_q(cf.kin, SELF_TEST, rng)
    T = cf.kin.forward(q, check=False)
    for position_only in (False, True):
        if cf.handles(position_only):
            target = T[:, 0, :3, 3] if position_only else T[:, 0]
            _, ok = cf.solve(_goal(target, 1, batched=True), q + 0.1)
            if not ok.any(axis=1).all():
                return False
    return True


def _gap(kin: Kinematics, Q: Array, seeds: Array) -> Array:
    """Distance (N, B) of each candidate from its seed, joints that can make a
    full turn compared modulo 2 pi."""
    d = Q - seeds[:, None]
    d = np.where(kin.periodic, (d + np.pi) % (2 * np.pi) - np.pi, d)
    return np.linalg.norm(d, axis=-1)


def first_answer(
    kin: Kinematics, goal: _Goal, seeds: Array
) -> tuple[Array, NDArray[np.bool_]] | None:
    """For :func:`app.kinematics.ik.solve_ik`: None when the arm has no closed
    form for these targets; else per problem (N, J) the closed-form solution
    nearest its seed (N, J), and which problems have one (N,). A problem
    without one gets the seed the numeric solver should start from: the
    candidate closest to the target once put within the limits (an arm
    stretched toward a target out of reach), or its own seed when that is as close."""
    cf = closed_form(kin)
    if cf is None or not cf.handles(goal.R is None):
        return None
    Q, ok = cf.solve(goal, seeds)
    gap = np.where(ok, _gap(kin, Q, seeds), np.inf)
    rows = np.arange(len(Q))
    best = Q[rows, np.argmin(gap, axis=1)]
    solved = ok.any(axis=1)
    if not solved.all():
        lost = np.flatnonzero(~solved)
        lo, hi = kin.limits[:, 0], kin.limits[:, 1]
        starts = np.concatenate([seeds[lost, None], np.clip(Q[lost], lo, hi)], axis=1)
        n, b, J = starts.shape
        e = _errors(kin.forward(starts.reshape(n * b, J), check=False), goal.take(lost).repeat(b))[
            0
        ]
        cost = np.einsum("ni,ni->n", e, e).reshape(n, b)
        best[lost] = starts[np.arange(n), np.argmin(cost, axis=1)]
    return best, solved


def closed_form_solutions(
    model: Chain | Assembly | Kinematics,
    target: ArrayLike,
    tool: ToolSpec = None,
    *,
    seed: ArrayLike | None = None,
) -> Array:
    """Every solution of one target by formula (m, J), m up to 8: each within
    the limits and on the target by forward kinematics, told apart modulo 2 pi
    where a joint can make a full turn, nearest ``seed`` first (default: the
    assembly's joint values, or zeros). Empty where the target has none;
    ModelError when the arm has no closed form."""
    kin = model if isinstance(model, Kinematics) else kinematics(model, tool)
    cf = closed_form(kin)
    goal = _goal(target, len(kin.tools), batched=False)
    if cf is None or not cf.handles(goal.R is None):
        what = "position" if goal.R is None else "pose"
        raise ModelError(
            f"this arm has no closed-form inverse kinematics for a {what} target (it takes "
            "a six-axis spherical wrist, parallel axes or slides; see docs/kinematics.md)"
        )
    if seed is None:
        s = kin.model.joint_values() if isinstance(kin.model, Assembly) else np.zeros(kin.dof)
    else:
        s = kin.check_q(seed).reshape(-1)
    Q, ok = cf.solve(goal, np.asarray(s, dtype=np.float64)[None])
    found = Q[0][ok[0]]
    if not len(found):
        return found
    found = found[np.argsort(_gap(kin, found[None], s[None])[0], kind="stable")]
    return distinct(kin, found)
