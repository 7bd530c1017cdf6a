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
axis, about two meeting axes, or to a given distance from a point; turn a
vector to a given dot product): for the spherical wrist in a numba kernel
over N targets and their 8 branches, for planar arms in numpy over arrays. Every candidate is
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

This module knows chains, joint bounds and compiled programs, not the
kinematics object: ``Kinematics.closed_form`` (app.kinematics.jacobian) keeps
the :class:`ClosedForm` that :func:`detect_closed_form` finds for its tool,
and app.kinematics.solvers answers with it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit
from numpy.typing import NDArray

from app.engine.errors import ModelError
from app.engine.tolerances import TOL
from app.engine.transforms import Array
from app.kinematics.chain import FORMAT, Chain, chain_from_dict, forward
from app.kinematics.goals import Goal, parse_goal, reached
from app.kinematics.joints import JointBounds, periodic_difference
from app.kinematics.kernels import TS, ProgramArrays, evaluate, verdict_at, work_space, wrap_angle
from app.kinematics.program import Program, build_program, errors
from app.kinematics.program import forward as compiled_forward
from app.kinematics.subproblems import (
    angle_about,
    angle_each,
    dot3,
    mat_mul3,
    mat_tmul3,
    mat_vec3,
    rotation3,
    turn3,
    turns_to_distance,
    turns_to_distance_each,
    turns_to_dot,
    two_axes,
)

KINDS = ("spherical wrist", "planar", "cartesian")
#: :func:`_nearest_turns` arguments of an arm: lower and upper limits, revolute, free, periodic.
_Turns = tuple[Array, Array, NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]
#: Two axis lines closer than this (times the arm's size, at least 1 m) meet.
MEET = 1e-9
#: |w_a × w_b| below this makes two unit axis directions parallel.
PARALLEL = 1e-9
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
        """Paden-Kahan 1 (app.kinematics.subproblems.angle_about) over arrays:
        the turn about w taking vector u (..., 3) onto v (their parts across w);
        ``fallback`` (broadcast) where either part is (nearly) zero, as the
        angle is then free."""
        return angle_each(self.w, u, v, np.asarray(fallback, dtype=np.float64))

    def to_distance(self, u: Array, v: Array, delta: Array) -> Array:
        """Paden-Kahan 3 (app.kinematics.subproblems.turns_to_distance) over
        arrays: the two turns (..., 2) about w after which u (from a point on
        the axis) is ``delta`` from v (from the same point). Out of reach, both
        give the nearest approach (the arccos clipped)."""
        plus, minus = turns_to_distance_each(self.w, u, v, np.asarray(delta, dtype=np.float64))
        return np.stack([plus, minus], axis=-1)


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


# -- the spherical wrist, compiled: one target at a time, its 8 branches ------------------
@njit(cache=True)
def _wrist_branches(
    w: Array,
    r: Array,
    centre: Array,
    in_tool: Array,
    MR: Array,
    shoulder: Array,
    meet: bool,
    across: Array,
    p: Array,
    R: Array,
    seed: Array,
) -> Array:
    """The 8 branches (N, 8, 6) of a spherical-wrist arm: see :class:`_Wrist`."""
    n_targets = p.shape[0]
    out = np.empty((n_targets, 8, 6))
    t1, t2, t3 = np.empty(4), np.empty(4), np.empty(4)
    w0, w1, w2, w3, w4, w5 = w[0], w[1], w[2], w[3], w[4], w[5]
    r0, r1, r2 = r[0], r[1], r[2]
    arm = centre - r2
    Ra, Rb, AB, R3 = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    G, H, RM = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    c, aim, turned, zp, zm = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for n in range(n_targets):
        mat_vec3(R[n], in_tool, c)
        c += p[n]
        if meet:
            s = shoulder
            cs = c - s
            ea, eb = turns_to_distance(w2, arm, s - r2, math.sqrt(dot3(cs, cs)))
            for e in range(2):
                te = ea if e == 0 else eb
                elbow = r2 + turn3(w2, arm, te)
                a1, b1, a2, b2 = two_axes(w0, w1, elbow - s, cs, seed[n, 0], zp, zm)
                t1[e], t2[e], t3[e] = a1, b1, te
                t1[2 + e], t2[2 + e], t3[2 + e] = a2, b2, te
        else:
            cr = c - r0
            sa, sb = turns_to_dot(w0, w1, cr, dot3(w1, centre - r0), seed[n, 0])
            for sh in range(2):
                ts = sa if sh == 0 else sb
                c1 = r0 + turn3(w0, cr, -ts)
                d = c1 - r1
                ea, eb = turns_to_distance(w2, arm, r1 - r2, math.sqrt(dot3(d, d)))
                for e in range(2):
                    te = ea if e == 0 else eb
                    elbow = r2 + turn3(w2, arm, te)
                    t1[2 * sh + e] = ts
                    t2[2 * sh + e] = angle_about(w1, elbow - r1, d, seed[n, 1])
                    t3[2 * sh + e] = te
        for i in range(3):
            for j in range(3):
                RM[i, j] = R[n, i, 0] * MR[j, 0] + R[n, i, 1] * MR[j, 1] + R[n, i, 2] * MR[j, 2]
        for a in range(4):
            rotation3(w0, t1[a], Ra)
            rotation3(w1, t2[a], Rb)
            mat_mul3(Ra, Rb, AB)
            rotation3(w2, t3[a], Ra)
            mat_mul3(AB, Ra, R3)
            mat_tmul3(R3, RM, G)
            mat_vec3(G, w5, aim)
            f4a, f5a, f4b, f5b = two_axes(w3, w4, w5, aim, seed[n, 3], zp, zm)
            for f in range(2):
                t4 = f4a if f == 0 else f4b
                t5 = f5a if f == 0 else f5b
                rotation3(w3, t4, Ra)
                rotation3(w4, t5, Rb)
                mat_mul3(Ra, Rb, AB)
                mat_tmul3(AB, G, H)
                mat_vec3(H, across, turned)
                t6 = angle_about(w5, across, turned, seed[n, 5])
                k = 2 * a + f
                out[n, k, 0], out[n, k, 1], out[n, k, 2] = t1[a], t2[a], t3[a]
                out[n, k, 3], out[n, k, 4], out[n, k, 5] = t4, t5, t6
    return out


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
    w: Array  # (6, 3) the axes' directions
    r: Array  # (6, 3) a point on each
    branches = 8
    kept: tuple[int, ...] = ()
    poses, positions = True, False

    @cached_property
    def _constants(self) -> tuple[Array, Array, Array, Array, Array, Array, bool, Array]:
        """The kernel's arguments that do not change from target to target."""
        return (
            self.w,
            self.r,
            self.centre,
            self.in_tool,
            np.ascontiguousarray(self.M[:3, :3]),
            np.zeros(3) if self.shoulder is None else self.shoulder,
            self.shoulder is not None,
            self.across,
        )

    def candidates(self, p: Array, R: Array | None, seed: Array) -> Array:
        """p (N, 3), R (N, 3, 3), seed (N, 6) -> every branch (N, 8, 6)."""
        if R is None:
            raise ModelError("a six-axis arm's closed form needs a pose target, not a position")
        return _wrist_branches(
            *self._constants,
            np.ascontiguousarray(p),
            np.ascontiguousarray(R),
            np.ascontiguousarray(seed, dtype=np.float64),
        )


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
    kept: tuple[int, ...]  # position targets: the revolute joints that keep the seed's values
    across: Array
    poses: bool
    positions: bool
    branches = 2

    def candidates(self, p: Array, R: Array | None, seed: Array) -> Array:
        """p (N, 3), R (N, 3, 3) or None, seed (N, J) -> both branches (N, 2, J)."""
        turning = self.turning if R is not None else None
        i, j = self.placing if R is not None else self.placing_point
        a, b = self.axes[i], self.axes[j]
        q = np.repeat(seed[:, None], 2, axis=1)
        if turning is not None and R is not None:
            point = self.axes[turning].r  # on the turning axis: that turn keeps it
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
        if turning is not None and R is not None:
            k = self.axes[turning]
            H = np.swapaxes(a.matrix(ti) @ b.matrix(tj), -1, -2) @ (R @ self.M[:3, :3].T)[:, None]
            q[:, :, turning] = k.angle(self.across, H @ self.across, seed[:, turning, None])
        return q


@dataclass(frozen=True, eq=False)
class _Cartesian:
    """Up to three slides along independent directions (a gantry)."""

    M: Array
    inverse: Array  # (J, 3) pseudo-inverse of the slide directions
    branches = 1
    kept: tuple[int, ...] = ()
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
        return "spherical wrist", _Wrist(
            axes,
            T0,
            centre,
            in_tool,
            shoulder,
            _across(axes[5].w),
            np.stack([a.w for a in axes]),
            np.ascontiguousarray(r),
        )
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
            tuple(kept) if positions else (),
            _across(up),
            poses,
            positions,
        )
    D = w.T  # (3, J) slide directions
    if J <= 3 and np.linalg.matrix_rank(D, tol=PARALLEL) == J:
        return "cartesian", _Cartesian(T0, np.asarray(np.linalg.pinv(D), dtype=np.float64))
    return None


# -- the arm's closed form ---------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ClosedForm:
    """The closed form of one tool of an arm: kind (one of :data:`KINDS`),
    the tool's path as a chain and the columns of q that path takes (None:
    all, in order; the other joints keep the seed's values), the solver of
    its kind, and the arm's joint bounds and compiled program (the checks of
    every candidate)."""

    kind: str
    chain: Chain
    columns: NDArray[np.int64] | None
    solver: _Solver
    bounds: JointBounds
    program: Program

    @property
    def branches(self) -> int:
        """Candidates per target: 8 (spherical wrist), 2 (planar) or 1 (cartesian)."""
        return self.solver.branches

    def handles(self, position_only: bool) -> bool:
        """Whether targets of this kind (positions, or full poses) have a closed form."""
        return self.solver.positions if position_only else self.solver.poses

    def candidates(self, goal: Goal, seeds: Array) -> tuple[Array, NDArray[np.bool_], Array]:
        """Every branch (N, B, J) for the targets of ``goal`` from seeds (N, J),
        each revolute joint taken by whole turns to the value within its limits
        nearest the seed (without limits: into [-pi, pi)); whether every joint
        of the branch is then within its limits (N, B); its distance from the
        seed (N, B), joints that can make a full turn compared modulo 2 pi."""
        return _nearest_turns(self._branches(goal, seeds), seeds, *self._turns)

    def _branches(self, goal: Goal, seeds: Array) -> Array:
        """The solver's branches (N, B, J) as they come, joints off the tool's
        path keeping the seed's values."""
        cols = self.columns
        sub = seeds if cols is None else seeds[:, cols]
        Q = self.solver.candidates(goal.p[:, 0], None if goal.R is None else goal.R[:, 0], sub)
        if cols is None:
            return Q
        full = np.repeat(seeds[:, None], Q.shape[1], axis=1)
        full[..., cols] = Q
        return full

    @cached_property
    def _turns(self) -> _Turns:
        """:func:`_nearest_turns`' arguments of the arm: limits, revolute, free, periodic."""
        b = self.bounds
        lo, hi = np.ascontiguousarray(b.lower), np.ascontiguousarray(b.upper)
        return lo, hi, ~b.prismatic, b.free, b.periodic

    def solve(self, goal: Goal, seeds: Array) -> tuple[Array, NDArray[np.bool_], Array, Array]:
        """Candidates (N, B, J); which are solutions (N, B): within limits and on
        the target by forward kinematics (the strict IK check); their distance
        from the seed (N, B); and their worst position and orientation errors
        (N, B, 2), by the compiled forward kinematics."""
        Q, inside, gap = self.candidates(goal, seeds)
        err = self.errors(goal, Q)
        ok = inside & reached(err[..., 0], err[..., 1])
        return Q, ok, gap, err

    def first(
        self, goal: Goal, seeds: Array, dex: bool
    ) -> tuple[Array, NDArray[np.bool_], Array]:
        """Per problem the closed-form solution nearest its seed (N, J), which
        problems have one (N,), and the verdict there (N, 4): worst position
        and orientation errors and, with ``dex``, the manipulability and
        condition number (else NaN). A problem without one gets instead the
        seed the numeric solver should start from: the candidate closest to
        the target once put within the limits (an arm stretched toward a
        target out of its reach), or its own seed when that is as close.
        Its branches, then :func:`_choose`."""
        n, J = len(seeds), self.bounds.dof
        best, solved, verdict = np.empty((n, J)), np.empty(n, dtype=np.bool_), np.empty((n, 4))
        seeds = np.ascontiguousarray(seeds, dtype=np.float64)
        GR = np.zeros((n, goal.p.shape[1], 3, 3)) if goal.R is None else goal.R
        _choose(self._branches(goal, seeds), seeds, *self._turns, self.program.arrays, goal.p,
                GR, goal.R is not None, TOL.ik_position, TOL.ik_orientation, dex, best, solved,
                verdict)
        return best, solved, verdict

    def errors(self, goal: Goal, Q: Array) -> Array:
        """The worst position and orientation errors (N, B, 2) of configurations
        Q (N, B, J), each against its problem's target."""
        return errors(self.program, Q, goal.p, goal.R)


@njit(cache=True)
def _nearest_turns(
    Q: Array,
    seeds: Array,
    lo: Array,
    hi: Array,
    revolute: NDArray[np.bool_],
    free: NDArray[np.bool_],
    periodic: NDArray[np.bool_],
) -> tuple[Array, NDArray[np.bool_], Array]:
    """Each revolute joint of the candidates Q (N, B, J) by whole turns to the
    value within its limits nearest the seed (N, J) (joints without limits
    into [-pi, pi)); whether every joint is then within its limits (N, B);
    and the distance from the seed (N, B), joints that can make a full turn
    compared modulo 2 pi."""
    n, b, J = Q.shape
    out = np.empty_like(Q)
    inside = np.ones((n, b), dtype=np.bool_)
    gap = np.zeros((n, b))
    two_pi = 2.0 * math.pi
    for i in range(n):
        for k in range(b):
            total = 0.0
            for j in range(J):
                q = Q[i, k, j]
                if revolute[j] and free[j]:
                    if not -math.pi <= q < math.pi:
                        q = wrap_angle(q)
                elif revolute[j]:  # whole turns of the value itself: a seed's stays exact
                    best, found = q, False
                    for m in range(-3, 4):
                        v = q + m * two_pi
                        if lo[j] - 1e-12 <= v <= hi[j] + 1e-12 and (
                            not found or abs(v - seeds[i, j]) < abs(best - seeds[i, j])
                        ):
                            best, found = v, True
                    q = best
                    inside[i, k] &= found
                elif not lo[j] - 1e-12 <= q <= hi[j] + 1e-12:
                    inside[i, k] = False
                out[i, k, j] = q
                d = q - seeds[i, j]
                if periodic[j]:
                    d = wrap_angle(d)
                total += d * d
            gap[i, k] = math.sqrt(total)
    return out, inside, gap


def detect_closed_form(
    chain: Chain, columns: NDArray[np.int64] | None, bounds: JointBounds, program: Program
) -> ClosedForm | None:
    """The closed form of a tool whose path is ``chain`` (taking the columns
    ``columns`` of q, None: all) on an arm of joints ``bounds`` compiled as
    ``program`` (one tool), or None where there is none (seven axes, axes that
    meet no condition of the module docstring).

    Detected from the chain's geometry and confirmed on ``SELF_TEST`` random
    poses within the limits (each must be reached)."""
    detected = _detect(chain)
    if detected is None:
        return None
    found = ClosedForm(detected[0], chain, columns, detected[1], bounds, program)
    return found if _confirmed(found) else None


def _confirmed(cf: ClosedForm) -> bool:
    """Every random pose reached, and by its own joint values among the
    branches (seeded 0.1 away): an arm whose solutions form a continuum (a
    link of length 0 leaving two angles only their sum) is refused, as the
    branches would not be all its solutions."""
    rng = np.random.default_rng(0)
    bounds = cf.bounds
    q = bounds.random(SELF_TEST, rng)
    T = compiled_forward(cf.program, q)
    for position_only in (False, True):
        if cf.handles(position_only):
            target = T[:, 0, :3, 3] if position_only else T[:, 0]
            seeds = bounds.project(q + 0.1)
            kept = [] if cf.columns is None else list(np.setdiff1d(np.arange(bounds.dof),
                                                                   cf.columns))
            if position_only:
                off = list(cf.solver.kept)
                kept += off if cf.columns is None else [int(cf.columns[j]) for j in off]
            seeds[:, kept] = q[:, kept]  # joints that keep the seed's value
            Q, ok = cf.solve(parse_goal(target, 1, batched=True), seeds)[:2]
            d = periodic_difference(Q - q[:, None], bounds.periodic)
            if not (ok & (np.abs(d).max(axis=-1) < 1e-6)).any(axis=1).all():
                return False
    return True


@njit(cache=True)
def _choose(
    Q: Array,
    seeds: Array,
    lo: Array,
    hi: Array,
    revolute: NDArray[np.bool_],
    free: NDArray[np.bool_],
    periodic: NDArray[np.bool_],
    prog: ProgramArrays,
    GP: Array,
    GR: Array,
    pose: bool,
    tol_p: float,
    tol_o: float,
    dex: bool,
    best: Array,
    solved: NDArray[np.bool_],
    verdict: Array,
) -> None:
    """:meth:`ClosedForm.first` in one kernel: the branches Q (N, B, J) by whole
    turns as :func:`_nearest_turns`; per problem n the solved one (within
    limits, on the target to the tolerances) nearest its seed into best[n],
    solved[n]; else the start LM should take, the seed or a branch put within
    the limits, whichever is closest to the target (least squared errors).
    verdict (N, 4): position and orientation errors at best[n], and with
    ``dex`` its manipulability and condition number (else NaN), as
    app.kinematics.kernels.verdict_at."""
    Q, inside, gap = _nearest_turns(Q, seeds, lo, hi, revolute, free, periodic)
    n_problems, branches, J = Q.shape
    m = (len(prog[TS]) - 1) * (6 if pose else 3)
    W = work_space(prog, J, m)
    M, ax, pt, jac, e, R, w = W.M, W.ax, W.pt, W.jac, W.e, W.R, W.w
    trial = np.empty(J)
    out = np.empty(4)
    order = np.empty(branches, dtype=np.int64)
    for n in range(n_problems):
        for b in range(branches):  # nearest the seed first (insertion sort: B <= 8)
            k = b
            while k > 0 and gap[n, order[k - 1]] > gap[n, b]:
                order[k] = order[k - 1]
                k -= 1
            order[k] = b
        pick = -1
        for i in range(branches):
            b = order[i]
            if inside[n, b]:
                _, pos, ori = evaluate(Q[n, b], prog, GP[n], GR[n], pose, M, ax, pt, jac, e, R,
                                        w, False)
                if pos <= tol_p and ori <= tol_o:
                    pick = int(b)
                    break
        solved[n] = pick >= 0
        if pick >= 0:
            best[n] = Q[n, pick]
        else:  # the seed, or a branch within the limits, nearest the target
            best[n] = seeds[n]
            least, _, _ = evaluate(seeds[n], prog, GP[n], GR[n], pose, M, ax, pt, jac, e, R, w,
                                    False)
            for b in range(branches):
                for j in range(J):
                    trial[j] = min(max(Q[n, b, j], lo[j]), hi[j])
                c, _, _ = evaluate(trial, prog, GP[n], GR[n], pose, M, ax, pt, jac, e, R, w,
                                    False)
                if c < least:
                    least = c
                    best[n] = trial
        if dex:
            verdict_at(best[n], prog, GP[n], GR[n], pose, out)
            verdict[n] = out
        else:
            _, verdict[n, 0], verdict[n, 1] = evaluate(best[n], prog, GP[n], GR[n], pose, M, ax,
                                                        pt, jac, e, R, w, False)
            verdict[n, 2], verdict[n, 3] = np.nan, np.nan


def warm_up() -> float:
    """Compile (or load from numba's disk cache) the closed form's kernels, so
    the first solve (a page's first drag) does not pay for it: detects a small
    Puma-like chain. Returns the seconds it took."""
    start = time.perf_counter()
    links = [
        {"d": 0.6, "a": 0.0, "alpha": math.pi / 2},
        {"d": 0.0, "a": 0.4, "alpha": 0.0},
        {"d": 0.15, "a": 0.02, "alpha": -math.pi / 2},
        {"d": 0.4, "a": 0.0, "alpha": math.pi / 2},
        {"d": 0.0, "a": 0.0, "alpha": -math.pi / 2},
        {"d": 0.0, "a": 0.0, "alpha": 0.0},
    ]
    chain = chain_from_dict({"format": FORMAT, "convention": "dh", "links": links})
    bounds = JointBounds.of(chain.prismatic, chain.limits)
    cf = detect_closed_form(chain, None, bounds, build_program(((chain, None),), bounds))
    if cf is None:  # the kernels of candidates ran in its self-test
        raise ModelError("the closed form's warm-up arm was not detected")
    goal = parse_goal(compiled_forward(cf.program, np.full((1, 6), 0.3))[:, 0], 1, batched=True)
    cf.first(goal, np.zeros((1, 6)), True)  # the first answer's kernel
    return time.perf_counter() - start
