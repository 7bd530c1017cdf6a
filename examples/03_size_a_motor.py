"""Size a joint's motor from a planned move: plan it, check every motor along it, try gears.

Shows: :func:`app.motion.plan_motion` (a rest-to-rest move between the robot's
keyframes, timed by the drives' limits), :func:`app.motion.loads.motion_loads`
(the torque each joint needs along the move, from the robot's dynamics with its
masses and payload, turned to the motor's side of its gear and checked against
the motor's torque-speed line), and :func:`app.engine.edits.update_limb` to try
other gear ratios for the joint with the least margin. The shipped Puma has no
masses, so the example gives its parts a fifth of the density of aluminium
(thin-walled; each part's mass from its solid, :class:`app.engine.inertia.Inertial`)
and the gripper a 1 kg payload. The same check runs on a robot file as
``robot-builder loads FILE --from home --to work``.

Run::

    python examples/03_size_a_motor.py [OUT_DIR]

Writes the sampled move as ``move.csv`` into OUT_DIR ($ROBOT_BUILDER_EXAMPLES_OUT,
else a new temporary folder).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app import load_assembly
from app.engine.edits import put_shape, update_limb
from app.engine.inertia import Inertial, Payload
from app.engine.resources import ROBOTS_DIR
from app.motion import plan_motion
from app.motion.loads import motion_loads


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def main() -> int:
    out = out_dir()
    robot = load_assembly(ROBOTS_DIR / "puma.json")
    shell = Inertial.from_dict({"density": 540.0}, "shell")  # kg/m³: a fifth of solid
    for name, shape in robot.shapes.items():
        robot = put_shape(robot, name, dataclasses.replace(shape, inertial=shell))
    held = Payload.from_dict({"mass": 1.0, "com": [0.0, 0.0, 0.05]}, "gripper")
    robot = update_limb(robot, "gripper", {"payload": held})
    plan = plan_motion(robot, ["home", "work"])
    report = motion_loads(robot, plan)
    print(f"{robot.name}: home -> work takes {plan.duration:.3f} s ({len(plan.times)} samples)")
    print(f"  {'joint':12} {'peak N m':>9} {'motor pk':>9} {'motor rpm':>9} {'margin':>7}")
    for j in report.joints:
        if j.motor_peak_torque is None:  # a joint without a drive
            continue
        print(f"  {j.name:12} {j.peak_torque:9.3f} {j.motor_peak_torque:9.4f} "
              f"{j.motor_peak_speed * 60 / (2 * np.pi):9.0f} {100 * j.torque_margin_share:6.1f}%")
    print("overloaded" if report.overloaded else "no joint is overloaded")

    # the joint with the least torque margin: how its gear ratio trades torque for time
    worst = min((j for j in report.joints if j.torque_margin_share is not None),
                key=lambda j: j.torque_margin_share)
    drive = robot.limb(worst.name).drive
    print(f"least margin: {worst.name} (ratio {drive.ratio:g}); other gear ratios:")
    for factor in (0.5, 0.75, 1.5):
        ratio = drive.ratio * factor
        changed = update_limb(robot, worst.name,
                              {"drive": dataclasses.replace(drive, ratio=ratio)})
        trial = plan_motion(changed, ["home", "work"])
        load = next(j for j in motion_loads(changed, trial).joints if j.name == worst.name)
        print(f"  ratio {ratio:6.1f}: move {trial.duration:.3f} s, motor peak "
              f"{load.motor_peak_torque:.4f} N m, margin {100 * load.torque_margin_share:.1f}%"
              f"{'  OVERLOADED' if load.first_overload is not None else ''}")

    rows = np.column_stack([plan.times, plan.positions])
    header = "time," + ",".join(plan.joint_names)
    np.savetxt(out / "move.csv", rows, delimiter=",", header=header, comments="", fmt="%.6g")
    print(f"wrote {out / 'move.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
