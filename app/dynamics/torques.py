"""What a robot's joints must exert: the public calls on an assembly (docs/dynamics.md).

``τ = M(q) q̈ + C(q, q̇) q̇ + g(q)``: the torque (revolute, N m) or force
(prismatic, N) each joint's actuator exerts so the robot follows q, q̇, q̈ under
the assembly's ``gravity``, the rigid bodies alone (parts and payloads; no rotor
inertia, friction or damping), roots fixed to the world, a mimic's torque carried
by its leader times the multiplier. Rows are samples, columns the joint vector
(``assembly.joint_names``). Computed by the compiled kernels
(app.dynamics.compiled); app.dynamics.reference gives the same in numpy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from app.dynamics import compiled
from app.dynamics.tree import Array, tree_of
from app.engine.model import Assembly


def _gravity(assembly: Assembly, gravity: ArrayLike | None) -> Array:
    return np.asarray(assembly.gravity if gravity is None else gravity, dtype=np.float64)


def _q(assembly: Assembly, q: ArrayLike | None) -> Array:
    return assembly.joint_values() if q is None else np.asarray(q, dtype=np.float64)


def joint_torques(assembly: Assembly, q: ArrayLike | None = None, qd: ArrayLike | None = None,
                  qdd: ArrayLike | None = None, *, gravity: ArrayLike | None = None,
                  payload: bool = True) -> Array:
    """τ (n, J) for q, q̇, q̈ (n, J) or (J,) (q default the robot's values, rates zero);
    ``gravity`` (m/s²) default the assembly's; ``payload`` counts the limbs' payloads."""
    tree = tree_of(assembly, payload=payload)
    return compiled.rnea(tree, _q(assembly, q), qd, qdd, _gravity(assembly, gravity))


def gravity_torques(assembly: Assembly, q: ArrayLike | None = None, *,
                    gravity: ArrayLike | None = None, payload: bool = True) -> Array:
    """g(q) (n, J): what holds the robot still at q (default its values)."""
    tree = tree_of(assembly, payload=payload)
    return compiled.gravity_torques(tree, _q(assembly, q), _gravity(assembly, gravity))


def mass_matrix(assembly: Assembly, q: ArrayLike | None = None, *, payload: bool = True
                ) -> Array:
    """M(q) (n, J, J) at q (default the robot's values), symmetric positive semi-definite
    (definite when every joint moves some mass)."""
    return compiled.mass_matrix(tree_of(assembly, payload=payload), _q(assembly, q))


def massless_limbs(assembly: Assembly, *, payload: bool = True) -> tuple[str, ...]:
    """The limbs that have no mass (no inertial and, with ``payload``, no payload)."""
    return tree_of(assembly, payload=payload).massless
