"""A kinematics packed into flat arrays for the kernels, and the Python calls on it.

A :class:`Program` is a :class:`~app.kinematics.jacobian.Kinematics` written
as arrays (app.kinematics.kernels.ProgramArrays): per tool k its chain ``F0 ·
V1(q[c1] + o1) · F1 · ... · Vn(qn + on) · Fn`` (a chain's own, or an assembly
tool's path written as a chain, app.kinematics.chain.assembly_to_chain), each
move a turn about or a slide along one coordinate axis, reading joint column c
of q; and the joint bounds (app.kinematics.joints.JointBounds.packed). The
kinematics object builds its own once (``Kinematics.program``).

The calls below run forward kinematics, Jacobians, errors and the verdict at
an answer compiled, with the same maths as app.kinematics.jacobian and
app.kinematics.goals (tested against them to 1e-12).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.engine.transforms import Array
from app.kinematics.chain import Chain
from app.kinematics.joints import JointBounds
from app.kinematics.kernels import (
    ProgramArrays,
    errors_of,
    fk_batch,
    fk_jac_batch,
    fk_one,
    jac_one,
    verdict_at,
)

#: Per tool: its chain and the columns of q it takes (None: all, in order).
ToolPath = tuple[Chain, NDArray[np.int64] | None]


@dataclass(frozen=True, eq=False)
class Program:
    """A Kinematics as arrays the kernels read.

    ts : (K + 1,) tool k's moves are ts[k] .. ts[k + 1] − 1; base : (K, 4, 4)
    each tool's F0; after : (S, 4, 4) the constant after each move; col,
    axis : (S,) the joint column and coordinate axis of each move; slide :
    (S,) a slide (else a turn); offset : (S,) added to q; bounds : (7, J)
    :attr:`JointBounds.packed` (lower, upper, wrap, turn, turn base, the low
    and high of random starts).
    """

    ts: NDArray[np.int64]
    base: Array
    after: Array
    col: NDArray[np.int64]
    axis: NDArray[np.int64]
    slide: NDArray[np.bool_]
    offset: Array
    bounds: Array
    dof: int

    @property
    def tools(self) -> int:
        return len(self.ts) - 1

    @property
    def arrays(self) -> ProgramArrays:
        return (self.ts, self.base, self.after, self.col, self.axis, self.slide, self.offset)


def build_program(paths: Sequence[ToolPath], bounds: JointBounds) -> Program:
    """The :class:`Program` of the tools' paths (each a chain and the columns of
    q it takes) over joints ``bounds``."""
    ts: list[int] = [0]
    base: list[Array] = []
    after: list[Array] = []
    col: list[int] = []
    axis: list[int] = []
    slide: list[bool] = []
    offset: list[float] = []
    for chain, cols in paths:
        base.append(chain.constants[0])
        after.extend(chain.constants[1:])
        col.extend(range(chain.dof) if cols is None else cols)
        axis.extend(chain.axis)
        slide.extend(chain.prismatic)
        offset.extend(chain.offset)
        ts.append(len(col))
    return Program(
        np.array(ts, dtype=np.int64),
        np.ascontiguousarray(base, dtype=np.float64).reshape(-1, 4, 4),
        np.ascontiguousarray(after, dtype=np.float64).reshape(-1, 4, 4),
        np.array(col, dtype=np.int64),
        np.array(axis, dtype=np.int64),
        np.array(slide, dtype=np.bool_),
        np.array(offset, dtype=np.float64),
        bounds.packed,
        bounds.dof,
    )


class Single:
    """Forward kinematics and the Jacobian of one configuration at a time, with as
    little Python between the caller and the kernel as can be (for callers at
    60 Hz or in a loop): ``forward(q) -> (4, 4)`` (the first tool),
    ``jacobian(q) -> (K·6, J)``. q must be a float64 (J,) array."""

    def __init__(self, prog: Program) -> None:
        self._arrays = prog.arrays
        self._rows = 6 * prog.tools
        self._dof = prog.dof

    def forward(self, q: Array) -> Array:
        T = np.empty((4, 4))
        fk_one(q, self._arrays, T)
        return T

    def jacobian(self, q: Array) -> Array:
        jac = np.empty((self._rows, self._dof))
        jac_one(q, self._arrays, jac)
        return jac


def forward_jacobian(prog: Program, Q: Array) -> tuple[Array, Array]:
    """T (N, K, 4, 4) and Jacobians (N, K, 6, J) at Q (N, J), as
    Kinematics.forward_jacobian."""
    Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, prog.dof)
    T = np.empty((len(Q), prog.tools, 4, 4))
    jac = np.empty((len(Q), prog.tools * 6, prog.dof))
    fk_jac_batch(Q, prog.arrays, T, jac)
    return T, jac.reshape(len(Q), prog.tools, 6, prog.dof)


def forward(prog: Program, Q: Array) -> Array:
    """T (N, K, 4, 4) at Q (N, J), as Kinematics.forward."""
    Q = np.ascontiguousarray(Q, dtype=np.float64).reshape(-1, prog.dof)
    T = np.empty((len(Q), prog.tools, 4, 4))
    fk_batch(Q, prog.arrays, T)
    return T


def answer(prog: Program, q: Array, gp: Array, gR: Array | None) -> tuple[float, ...]:
    """(position error, orientation error, manipulability, condition number) at
    q (J,) for targets gp (K, 3), gR (K, 3, 3) or None (position only): the
    errors as app.kinematics.goals.task_errors, the rest as
    app.kinematics.jacobian.dexterity_of on the stacked Jacobian."""
    out = np.empty(4)
    pose = gR is not None
    verdict_at(np.ascontiguousarray(q, dtype=np.float64), prog.arrays, np.ascontiguousarray(gp),
            np.ascontiguousarray(gR) if pose else np.zeros((len(gp), 3, 3)), pose, out)
    return float(out[0]), float(out[1]), float(out[2]), float(out[3])


def errors(prog: Program, Q: Array, gp: Array, gR: Array | None) -> Array:
    """The worst position and orientation errors (N, B, 2) of candidates Q
    (N, B, J) for the targets gp (N, K, 3), gR (N, K, 3, 3) or None (position
    only) of their problem, as app.kinematics.goals.task_errors."""
    pose = gR is not None
    out = np.empty((Q.shape[0], Q.shape[1], 2))
    errors_of(np.ascontiguousarray(Q, dtype=np.float64), prog.arrays, np.ascontiguousarray(gp),
               np.ascontiguousarray(gR) if pose else np.zeros((len(gp), gp.shape[1], 3, 3)),
               pose, out)
    return out
