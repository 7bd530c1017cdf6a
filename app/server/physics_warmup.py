"""Compiling the dynamics' and the collision check's numba kernels ahead of use.

On a fresh install numba compiles them for half a minute (the dynamics' inverse
dynamics and mass matrix, serial and in parallel, and the one-sample solver; the
collision check's broad phase), holding the interpreter while it does: a server
that compiled them at the page's first gravity torque or at its first collision
report would stop answering meanwhile. The functions here run every kernel once
on a two-link arm of its own, the way the server calls them, so that
app.server.warmup can compile them in a process of its own first (filling numba's
cache) and then load them here in a fraction of a second: :func:`warm_collision`
first (a few seconds: the IK's collision filter waits for it), then
:func:`warm_dynamics`.
"""

from __future__ import annotations

import time

import numpy as np

from app.collision import check, check_transforms, collision_model
from app.dynamics import compiled
from app.dynamics.torques import gravity_torques
from app.dynamics.tree import tree_of
from app.engine.inertia import Inertial
from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import limb_transforms


def warm_arm() -> Assembly:
    """Three bars (base, arm, forearm; 1 kg each) on two revolute joints: every kind of
    kernel call the server makes has a pair to check and a mass to move."""
    bar = Shape.create("bar", [[0, 0, 0], [0, 0, 0.3], [0.1, 0, 0]], [[0, 1], [0, 2]],
                       inertial=Inertial.explicit("warm-up bar", 1.0, [0, 0, 0.15],
                                                  [0.01, 0.01, 0.002, 0, 0, 0]))
    return Assembly.create("warm-up", {"bar": bar}, [
        Limb("base", "bar"),
        Limb("arm", "bar", "base", (1, 2), (0, 1), "revolute", value=0.3, limits=(-3, 3)),
        Limb("forearm", "bar", "arm", (1, 2), (0, 1), "revolute", value=2.5, limits=(-3, 3)),
    ])


def warm_dynamics() -> float:
    """Compile (or load from numba's cache) every dynamics kernel the server uses (inverse
    dynamics and the mass matrix, one sample and in parallel; the one-sample solver):
    the seconds it took."""
    t = time.perf_counter()
    arm = warm_arm()
    tree = tree_of(arm)
    q = np.asarray(arm.joint_values(), dtype=np.float64)
    batch = np.tile(q, (compiled.PARALLEL_FROM + 1, 1))  # the parallel kernels too
    for Q in (q, batch):
        compiled.rnea(tree, Q, Q, Q)
        compiled.mass_matrix(tree, Q)
    compiled.InverseDynamics(tree)(q, q, q)
    gravity_torques(arm, q)
    return time.perf_counter() - t


def warm_collision() -> float:
    """Compile (or load) the collision check's kernels (its broad phase): the seconds."""
    t = time.perf_counter()
    arm = warm_arm()
    check_transforms(collision_model(arm), limb_transforms(arm))  # the live check of a pose
    q = np.tile(np.asarray(arm.joint_values(), dtype=np.float64), (3, 1))
    for closest in (True, False):
        check(arm, q, closest=closest)  # batched: verdicts, or with the closest distances
    return time.perf_counter() - t
