"""Import a URDF and solve inverse kinematics for a target, checked by forward kinematics.

Shows: :func:`app.formats.import_robot` (a URDF, MJCF or xacro file into an
assembly), :func:`app.kinematics.kinematics` (the tool: a limb, or LIMB:POINT),
:func:`app.kinematics.solve_ik` for a full pose (4x4) target, and ``forward`` to
check the answer. The target is made by moving the tool of a known pose, so it
is reachable.

Run::

    python examples/02_urdf_ik.py [OUT_DIR] [--urdf ROBOT.urdf]

ROBOT.urdf defaults to example-robot-data's UR5 when that package is installed,
else to the checkout's tests/data/urdf/twisted.urdf. The imported assembly is
written to OUT_DIR ($ROBOT_BUILDER_EXAMPLES_OUT, else a new temporary folder).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app import save_assembly
from app.formats import import_robot
from app.kinematics import kinematics, solve_ik

UR5 = "ur_description/urdf/ur5_robot.urdf"


def default_urdf() -> Path:
    """example-robot-data's UR5 if installed, else the test URDF beside this checkout."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if str(f).endswith(UR5):
            return Path(str(f.locate()))
    return Path(__file__).resolve().parents[1] / "tests" / "data" / "urdf" / "twisted.urdf"


def out_dir(given: str | None) -> Path:
    given = given or os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", help="folder for the outputs")
    parser.add_argument("--urdf", type=Path, default=None, help="the robot to import")
    args = parser.parse_args()
    urdf = args.urdf or default_urdf()
    out = out_dir(args.out)
    imported = import_robot(urdf)
    robot = imported.assembly
    for warning in imported.warnings:
        print(f"note: {warning}")
    tool = robot.limbs[-1].name  # the last limb of the file: the arm's end
    kin = kinematics(robot, tool)
    print(f"{urdf.name}: {len(robot.limbs)} limbs, joints {list(kin.joint_names)}, tool {tool}")

    # a reachable target: the tool's pose at some joint values, then IK from the robot's own
    lo, hi = np.nan_to_num(kin.limits[:, 0], neginf=-np.pi), np.nan_to_num(kin.limits[:, 1],
                                                                           posinf=np.pi)
    known = np.random.default_rng(7).uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))
    target = kin.forward(known)[0, 0]
    answer = solve_ik(kin, target)
    reached = kin.forward(answer.q)[0, 0]
    position_error = float(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
    # the angle between the two orientations: ||R1 - R2|| (Frobenius) = 2 sqrt(2) sin(angle / 2)
    gap = np.linalg.norm(reached[:3, :3] - target[:3, :3]) / (2 * np.sqrt(2))
    angle_error = float(2 * np.arcsin(min(gap, 1.0)))
    print(f"target position {np.round(target[:3, 3], 4).tolist()} m")
    print(f"IK success {answer.success}: q = {np.round(answer.q, 4).tolist()} rad")
    print(f"checked by FK: position error {position_error:.3g} m, orientation error "
          f"{angle_error:.3g} rad (solver said {answer.position_error:.3g} m)")
    save_assembly(robot, out / "imported.json")
    print(f"wrote {out / 'imported.json'}")
    return 0 if answer.success and position_error < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
