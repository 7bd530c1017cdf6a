"""One home for the numerical tolerances shared by the library and its tests.

See docs/conventions.md, "Tolerances".
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Tolerances in SI units (metres, radians) unless stated otherwise."""

    #: Shorter than this (metres) a hinge or a direction counts as zero length.
    length: float = 1e-12
    #: |u x v| below this (for unit u, v) makes two directions parallel or opposite.
    parallel: float = 1e-12
    #: Orthonormality / determinant check on a rotation block.
    orthonormal: float = 1e-9
    #: Slack allowed when a value is compared with its limits.
    limit: float = 1e-12
    #: IK success: position error (metres) and orientation error (radians).
    ik_position: float = 1e-6
    ik_orientation: float = 1e-6


TOL = Tolerances()
