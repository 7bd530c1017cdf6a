"""Size a joint's motor from a planned move: plan it, check every motor along it, try gears.

Shows: :func:`app.motion.plan_motion` (a rest-to-rest move between the robot's
keyframes, timed by the drives' limits), :func:`app.motion.loads.motion_loads`
(the torque each joint needs along the move, from the robot's dynamics with its
masses and payload, turned to the motor's side of its gear and checked against
the motor's torque-speed line), and :func:`app.engine.edits.update_limb` to try
other gear ratios for the joint with the least margin. The shipped parts
weigh a fifth of solid aluminium's density (thin-walled; each part's mass from
its solid, :class:`app.engine.inertia.Inertial`); the example gives the gripper
a 1 kg payload. The same check runs on a robot file as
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
from app.engine.csv_table import csv_column
from app.engine.edits import update_limb
from app.engine.inertia import Payload
from app.engine.resources import ROBOTS_DIR
from app.motion import plan_motion
from app.motion.loads import LoadReport, motion_loads


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def motor_figures(report: LoadReport) -> dict[str, tuple[float, float, float, float]]:
    """Each driven joint's peak torque (joint side, N m), peak motor torque (N m), peak
    motor speed (rad/s) and torque margin (a share of the motor's torque-speed line)."""
    return {j.name: (j.peak_torque, j.motor_peak_torque, j.motor_peak_speed,
                     j.torque_margin_share)
            for j in report.joints
            if j.motor_peak_torque is not None and j.motor_peak_speed is not None
            and j.torque_margin_share is not None}


def main() -> int:
    out = out_dir()
    robot = load_assembly(ROBOTS_DIR / "puma.json")
    held = Payload.from_dict({"mass": 1.0, "com": [0.0, 0.0, 0.05]}, "gripper")
    robot = update_limb(robot, "gripper", {"payload": held})
    plan = plan_motion(robot, ["home", "work"])
    report = motion_loads(robot, plan)
    print(f"{robot.name}: home -> work takes {plan.duration:.3f} s ({len(plan.times)} samples)")
    print(f"  {'joint':12} {'peak N m':>9} {'motor pk':>9} {'motor rpm':>9} {'margin':>7}")
    figures = motor_figures(report)
    for name, (peak, motor, speed, share) in figures.items():
        print(f"  {name:12} {peak:9.3f} {motor:9.4f} {speed * 60 / (2 * np.pi):9.0f} "
              f"{100 * share:6.1f}%")
    print("overloaded" if report.overloaded else "no joint is overloaded")

    # the joint with the least torque margin: how its gear ratio trades torque for time
    worst = min(figures, key=lambda name: figures[name][3])
    drive = robot.limb(worst).drive
    assert drive is not None  # only joints with a drive have motor figures
    print(f"least margin: {worst} (ratio {drive.ratio:g}); other gear ratios:")
    for factor in (0.5, 0.75, 1.5):
        ratio = drive.ratio * factor
        changed = update_limb(robot, worst, {"drive": dataclasses.replace(drive, ratio=ratio)})
        trial = plan_motion(changed, ["home", "work"])
        trial_report = motion_loads(changed, trial)
        _, motor, _, share = motor_figures(trial_report)[worst]
        over = any(j.first_overload is not None for j in trial_report.joints if j.name == worst)
        print(f"  ratio {ratio:6.1f}: move {trial.duration:.3f} s, motor peak {motor:.4f} N m, "
              f"margin {100 * share:.1f}%{'  OVERLOADED' if over else ''}")

    rows = np.column_stack([plan.times, plan.positions])
    header = ",".join([csv_column("time", "s")] + [  # the units in the header, as to_csv
        csv_column(n, u) for n, u in zip(plan.joint_names, plan.units, strict=True)])
    np.savetxt(out / "move.csv", rows, delimiter=",", header=header, comments="", fmt="%.6g")
    print(f"wrote {out / 'move.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
