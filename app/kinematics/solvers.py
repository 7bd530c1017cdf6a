"""Inverse-kinematics solvers as strategies (as the Robotics Toolbox's ``IKSolver``).

An :class:`IKSolver` solves N problems (a :class:`~app.kinematics.goals.Goal`
and a seed each) and says how it went (:class:`Run`). Three solve:

- :class:`NumpySolver`: the vectorised reference (app.kinematics.reference),
  ``"lm"`` or the book's successive approximation ``"approx"``;
- :class:`CompiledLM`: the same LM compiled (app.kinematics.compiled), in
  parallel over batches;
- :class:`ClosedFormFirst`: the arm's closed form (app.kinematics.analytic)
  first, the problems it leaves to another solver, seeded by its closest
  candidate.

An :class:`AimPursuit` pursues a redundant arm's aim once the target is
reached: :class:`ProjectedSteps` (compiled) or :class:`NullSpaceWalk` (numpy).
:func:`choose_solver` and :func:`choose_aim_pursuit` pick them from the
``method=``, ``engine=`` and ``closed_form=`` arguments of app.kinematics.ik.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from app.engine.errors import ModelError
from app.engine.tolerances import TOL
from app.engine.transforms import Array
from app.kinematics import compiled
from app.kinematics.analytic import ClosedForm
from app.kinematics.goals import Goal, reached
from app.kinematics.jacobian import Kinematics
from app.kinematics.problem import Aim
from app.kinematics.program import Program
from app.kinematics.reference import LM_ITERATIONS, RESTARTS, lm_runs, multi_start, null_space_walk

METHODS = ("lm", "approx")
#: "compiled": LM in numba (app.kinematics.compiled); "numpy": the vectorised
#: reference (app.kinematics.reference); "auto": compiled where the kinematics
#: compile (every tool on a chain) and the method is "lm", else numpy.
ENGINES = ("auto", "compiled", "numpy")
#: Random restarts allowed per problem on the compiled engine (``restarts=None``),
#: whose starts are half as long as the numpy engine's (``RESTARTS``): about the
#: same steps in all.
COMPILED_RESTARTS = 400
#: The compiled engine's runs: a seed with random starts behind it runs
#: SEED_ITERATIONS steps and each random start START_ITERATIONS (a start that
#: has not converged by then seldom does, and a fresh one costs less; see
#: bench.kinematics); a seed alone (restarts=0, a dragged handle) 2·LM_ITERATIONS.
SEED_ITERATIONS, START_ITERATIONS = 20, 15


class Run(NamedTuple):
    """How N problems were solved: q (N, J) the answers (or the closest
    configurations found); position_error, orientation_error (N,) there;
    iterations and restarts (N,) used; dexterity (N, 2) the manipulability and
    condition number at q where the solver measured them (else NaN), or None."""

    q: Array
    position_error: Array
    orientation_error: Array
    iterations: NDArray[np.int64]
    restarts: NDArray[np.int64]
    dexterity: Array | None


class IKSolver(ABC):
    """One way to solve: :meth:`solve` N problems from their seeds."""

    #: Random starts allowed per problem when the caller gives none.
    default_restarts: int = RESTARTS

    def solve(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        *,
        restarts: int | None = None,
        rng: np.random.Generator | int | None = 0,
        dex: bool = False,
    ) -> Run:
        """Every problem of ``goal`` from its seed q0 (N, J) (put within the
        limits), with up to ``restarts`` random starts after it (None: the
        solver's ``default_restarts``). ``rng`` is a generator or its seed;
        ``dex`` asks for the dexterity at every answer where it comes cheap."""
        if restarts is None:
            restarts = self.default_restarts
        if isinstance(restarts, bool) or not isinstance(restarts, int) or restarts < 0:
            raise ModelError(f"restarts must be a whole number, 0 or more, not {restarts!r}")
        return self.run(kin, goal, q0, restarts, rng, dex)

    @abstractmethod
    def run(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        restarts: int,
        rng: np.random.Generator | int | None,
        dex: bool,
    ) -> Run:
        """:meth:`solve` once its arguments are checked."""


@dataclass(frozen=True)
class NumpySolver(IKSolver):
    """The numpy reference, ``method`` "lm" or "approx": each seed, then random
    starts side by side (app.kinematics.reference.multi_start)."""

    method: str = "lm"

    def run(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        restarts: int,
        rng: np.random.Generator | int | None,
        dex: bool,
    ) -> Run:
        state, it, used = multi_start(kin, goal, q0, method=self.method, restarts=restarts,
                                      rng=rng)
        return Run(state[:, : kin.dof].copy(), state[:, -3], state[:, -2], it, used, None)


@dataclass(frozen=True)
class CompiledLM(IKSolver):
    """LM compiled: each problem's seed (SEED_ITERATIONS, or twice the LM
    iterations when it is the only start), then random starts of
    START_ITERATIONS one after another until one reaches the target. The seed's
    answer is kept when it reaches, else the first start that does, else the
    closest configuration found; batches below ``compiled.PARALLEL_FROM`` also
    get the dexterity at the answer."""

    program: Program
    default_restarts: int = COMPILED_RESTARTS

    def run(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        restarts: int,
        rng: np.random.Generator | int | None,
        dex: bool,
    ) -> Run:
        q, out, counts = compiled.solve(  # the kernel puts the seeds within the limits
            self.program, q0, goal.p, goal.R, restarts=restarts, max_iter=START_ITERATIONS,
            seed_iter=SEED_ITERATIONS if restarts else 2 * LM_ITERATIONS,
            tol=(TOL.ik_position, TOL.ik_orientation), seed=seed64(rng),
        )
        return Run(q, out[:, 1], out[:, 2], counts[:, 0], counts[:, 1], out[:, 3:])


@dataclass(frozen=True)
class ClosedFormFirst(IKSolver):
    """The closed form first: per problem the solution by formula nearest its
    seed is the answer (0 iterations); the problems without one go to ``then``,
    seeded by the candidate closest to the target. Targets of a kind the closed
    form does not take (positions of a six-axis arm) go to ``then`` whole."""

    closed: ClosedForm
    then: IKSolver

    def solve(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        *,
        restarts: int | None = None,
        rng: np.random.Generator | int | None = 0,
        dex: bool = False,
    ) -> Run:
        if not self.closed.handles(goal.R is None):
            return self.then.solve(kin, goal, q0, restarts=restarts, rng=rng, dex=dex)
        # ``then`` checks the restarts, should any problem be left to it
        return self.run(kin, goal, q0, self.then.default_restarts if restarts is None else restarts,
                        rng, dex)

    def run(
        self,
        kin: Kinematics,
        goal: Goal,
        q0: Array,
        restarts: int,
        rng: np.random.Generator | int | None,
        dex: bool,
    ) -> Run:
        start, solved, verdict = self.closed.first(goal, q0, dex)
        n = len(q0)
        q, pos, ori = start.copy(), verdict[:, 0].copy(), verdict[:, 1].copy()
        it, used = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        dexterity = verdict[:, 2:].copy()
        rest = np.flatnonzero(~solved)
        if rest.size:
            r = self.then.solve(kin, goal.take(rest), start[rest], restarts=restarts, rng=rng,
                                dex=dex)
            q[rest], pos[rest], ori[rest], it[rest], used[rest] = r[:5]
            dexterity[rest] = np.nan if r.dexterity is None else r.dexterity
        return Run(q, pos, ori, it, used, dexterity)


def choose_solver(
    kin: Kinematics, method: str = "lm", engine: str = "auto", closed_form: bool = True
) -> IKSolver:
    """The solver for ``method`` (METHODS) on ``engine`` (ENGINES), with the
    arm's closed form first when ``closed_form`` and the method is "lm" and the
    arm has one (a caller with an aim passes ``closed_form=False``)."""
    if method not in METHODS:
        raise ModelError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    if engine not in ENGINES:
        raise ModelError(f"engine must be one of {', '.join(ENGINES)}, not {engine!r}")
    numeric: IKSolver
    if engine == "numpy" or method != "lm":
        if engine == "compiled" and method != "lm":
            raise ModelError(f"the compiled engine runs lm, not {method!r}")
        numeric = NumpySolver(method)
    elif kin.program is None:
        if engine == "compiled":
            raise ModelError("the compiled engine needs every tool on a chain of movable joints")
        numeric = NumpySolver(method)
    else:
        numeric = CompiledLM(kin.program)
    closed = kin.closed_form if closed_form and method == "lm" else None
    return numeric if closed is None else ClosedFormFirst(closed, numeric)


def seed64(rng: np.random.Generator | int | None) -> int:
    """A 64-bit seed for the compiled engine's random starts from ``rng``."""
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(0, 2**63))
    if rng is None:
        entropy = np.random.SeedSequence().entropy
        assert isinstance(entropy, int)  # drawn fresh from the OS: one int
        return entropy & (2**63 - 1)
    return int(rng) & (2**63 - 1)


# -- aims ------------------------------------------------------------------------------------
class AimPursuit(ABC):
    """One way to pursue an aim on answers that reach their targets."""

    @abstractmethod
    def pursue(
        self, kin: Kinematics, goal: Goal, q: Array, aim: Aim, rows: NDArray[np.int64]
    ) -> tuple[Array, NDArray[np.bool_]]:
        """Pursue ``aim`` (checked (J,) arrays) on the problems ``rows`` of q
        (N, J), in place: info (N, 4) [steps, local optimum 1/0 (NaN: not
        checked), reach left, joints held], and which answers kept it (N,)."""


@dataclass(frozen=True)
class ProjectedSteps(AimPursuit):
    """app.kinematics.compiled's projected steps, to a local optimum within the
    limits, never leaving the target."""

    program: Program

    def pursue(
        self, kin: Kinematics, goal: Goal, q: Array, aim: Aim, rows: NDArray[np.int64]
    ) -> tuple[Array, NDArray[np.bool_]]:
        info = compiled.aim(self.program, q, goal.p, goal.R, aim.values, aim.weights, rows,
                            (TOL.ik_position, TOL.ik_orientation))
        return info, np.ones(len(q), dtype=bool)


class NullSpaceWalk(AimPursuit):
    """The numpy null-space walk (app.kinematics.reference.null_space_walk) and an
    LM finish, whose answer is kept only when it still reaches the target."""

    def pursue(
        self, kin: Kinematics, goal: Goal, q: Array, aim: Aim, rows: NDArray[np.int64]
    ) -> tuple[Array, NDArray[np.bool_]]:
        info = np.zeros((len(q), 4))
        kept = np.ones(len(q), dtype=bool)
        moved = null_space_walk(kin, goal.take(rows), q[rows].copy(), aim)
        finished = lm_runs(kin, goal.take(rows), moved, LM_ITERATIONS)[0]
        good = reached(finished[:, -3], finished[:, -2])
        q[rows[good]] = finished[good, : kin.dof]
        kept[rows[~good]] = False
        info[:, 1] = np.nan  # not checked for a local optimum
        return info, kept


def choose_aim_pursuit(kin: Kinematics, engine: str = "auto") -> AimPursuit:
    """Compiled where the kinematics compile and the engine is not "numpy"."""
    prog = None if engine == "numpy" else kin.program
    return NullSpaceWalk() if prog is None else ProjectedSteps(prog)
