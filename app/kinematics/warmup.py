"""Compiling the kinematics' numba kernels ahead of use, in one call.

:func:`warm_up` compiles (or loads from numba's cache) every kernel of the
compiled engine (app.kinematics.compiled) and of the closed form
(app.kinematics.analytic). The server calls it after it listens, first in a
process of its own which fills numba's cache (app.server.warmup).
"""

from __future__ import annotations

from app.kinematics import analytic, compiled


def warm_up() -> float:
    """Compile (or load) every kernel of the compiled engine and the closed form: the
    seconds it took."""
    return compiled.warm() + analytic.warm_up()

