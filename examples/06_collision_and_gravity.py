"""Self-collision of a pose, and the gravity torques that hold a robot still.

Shows: :func:`app.collision.find_pairs` (pairs to allow: neighbours, and parts
that touch at the robot's own pose, as a wrist's knuckles do),
:func:`app.collision.check` (every limb pair not allowed to touch, at one pose or
a batch: which collide, and the closest pair's signed distance) and
:func:`app.dynamics.torques.gravity_torques` (g(q), N m, batched), checked here
against an independent figure: the derivative of the robot's potential energy
``V(q) = -m g · c(q)`` by central differences, from
:func:`app.dynamics.mass.combined_properties` (total mass and centre of mass).
The shipped Puma's parts have masses (a density: their solids).

Run::

    python examples/06_collision_and_gravity.py [OUT_DIR]

Writes ``gravity.csv`` (the torques at a few poses) into OUT_DIR
($ROBOT_BUILDER_EXAMPLES_OUT, else a new temporary folder).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app import Assembly, load_assembly
from app.collision import check, find_pairs
from app.dynamics.mass import combined_properties
from app.dynamics.torques import gravity_torques
from app.engine.csv_table import csv_column, joint_units
from app.engine.resources import ROBOTS_DIR


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def potential(robot: Assembly, q: np.ndarray) -> float:
    """V(q) = -m g · c(q), joules: the robot's mass m at its centre of mass c."""
    whole = combined_properties(robot, q)
    return float(-whole.mass * np.dot(robot.gravity, whole.com))


def main() -> int:
    out = out_dir()
    robot = load_assembly(ROBOTS_DIR / "puma.json")

    print(f"pairs the file allows: {[list(p) for p in robot.allowed_collisions]}")
    proposed = [p.pair for p in find_pairs(robot, 300)]  # none left to propose: all allowed
    print(f"pairs to allow: {proposed}")
    robot = robot.with_allowed_collisions([*robot.allowed_collisions, *proposed])

    home = robot.joint_values()
    down = home.copy()  # the arm reaching down past its pedestal
    down[robot.joint_names.index("upper_arm")] = 0.79
    down[robot.joint_names.index("forearm")] = 1.5
    found = check(robot, np.stack([home, down]))
    for n, label in enumerate(("home", "down")):
        closest = found.closest_pair(n)
        assert closest is not None  # the robot has pairs to check
        pair, distance = closest
        print(f"{label:7}: colliding pairs {found.colliding_pairs(n) or 'none'}; "
              f"closest {pair[0]}-{pair[1]} at {distance * 1000:+.1f} mm")

    poses = np.stack([home, down, np.zeros_like(home)])
    g = gravity_torques(robot, poses)  # (3, J)
    step = 1e-6
    for n, q in enumerate(poses):
        dV = np.array([(potential(robot, q + step * e) - potential(robot, q - step * e))
                       / (2 * step) for e in np.eye(len(q))])
        print(f"pose {n}: g(q) = {np.round(g[n], 3).tolist()} N m; "
              f"largest difference from dV/dq {np.abs(g[n] - dV).max():.2e}")
    header = ",".join(  # N m for a revolute joint, N for a prismatic one
        csv_column(n, "N" if u == "m" else "N m")
        for n, u in zip(robot.joint_names, joint_units(robot), strict=True))
    np.savetxt(out / "gravity.csv", g, delimiter=",", header=header, comments="", fmt="%.6g")
    print(f"wrote {out / 'gravity.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
