"""``robot-builder loads``: a planned move's torques and speeds against each joint's motor
(app.motion.loads; docs/dynamics.md, "Motors from the motion"). Exit 2 on an overload."""

from __future__ import annotations

import argparse
import json
import sys

from app.cli.robots import robot_path
from app.dynamics.mass import massless_note
from app.formats import load_assembly
from app.motion.coordinated import axis_limits, parse_steps, plan_motion
from app.motion.loads import LoadReport, motion_loads

#: Exit code of a motion that overloads a joint (1 is a refused input).
OVERLOAD = 2


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "loads",
        help="plan a move and check every joint's motor along it (torque, speed, margins)",
        description=(
            "Plans the move as `move` does, then the torque each joint needs along it (the "
            "robot's dynamics with its payloads) on the motor's side of its drive (ratio, "
            "efficiency, rotor inertia) against the motor's torque-speed line: peak and "
            "RMS torque, peak speed, margins, the first overload and the load-to-rotor "
            "inertia ratio. A joint without a drive is checked against its effort and "
            f"velocity limits. Exits {OVERLOAD} when a joint is overloaded."
        ),
    )
    p.add_argument("file", help="assembly file with keyframes")
    p.add_argument("--from", dest="start", required=True, help="keyframe to start from")
    p.add_argument("--to", dest="goal", required=True, help="keyframe to end at")
    p.add_argument("--via", help="keyframes on the way, comma-separated (as for move)")
    p.add_argument("--linear", action="store_true", help="straight-line moves of the tool")
    p.add_argument("--profile", choices=("trapezoid", "scurve"), default="trapezoid")
    p.add_argument("--dt", type=float, default=0.001, help="sampling interval, s")
    p.add_argument("--speed", type=float, help="speed limit for joints without a drive")
    p.add_argument("--accel", type=float, help="acceleration limit for joints without a drive")
    p.add_argument("--jerk", type=float, help="jerk limit for joints without a drive")
    p.add_argument("--tool", help="tool point of straight-line moves, LIMB or LIMB:POINT")
    p.add_argument("--no-payload", action="store_true", help="leave the payloads out")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(run=_loads)


def _num(x: float | None, scale: float = 1.0) -> str:
    return "-" if x is None else f"{x * scale:.4g}"


def report_text(report: LoadReport, duration: float) -> str:
    """The report as a table, one joint a row."""
    lines = [f"loads along a {duration:.4g} s motion (joint side: N m or N, rad/s or m/s; "
             "motor side: N m, rad/s):",
             f"  {'joint':14} {'peak':>9} {'rms':>9} {'speed':>9} {'motor pk':>9} "
             f"{'motor rms':>9} {'motor w':>9} {'margin':>8} {'ratio J':>8} {'overload':>9}"]
    for j in report.joints:
        share = None if j.torque_margin_share is None else j.torque_margin_share
        lines.append(
            f"  {j.name:14} {_num(j.peak_torque):>9} {_num(j.rms_torque):>9} "
            f"{_num(j.peak_speed):>9} {_num(j.motor_peak_torque):>9} "
            f"{_num(j.motor_rms_torque):>9} {_num(j.motor_peak_speed):>9} "
            f"{'-' if share is None else f'{100 * share:.1f}%':>8} "
            f"{_num(j.inertia_ratio):>8} "
            f"{'-' if j.first_overload is None else f'{j.first_overload:.4g} s':>9}")
    if report.first_overload is None:
        lines.append("no joint is overloaded")
    else:
        when, who = report.first_overload
        lines.append(f"overload: joint '{who}' first at {when:.4g} s")
    note = massless_note(report.massless)
    if note:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def _loads(args: argparse.Namespace) -> int:
    assembly = load_assembly(robot_path(args.file))
    kind = "linear" if args.linear else "joint"
    steps = [(args.start, kind), *parse_steps(args.via or "", kind), (args.goal, kind)]
    limits = axis_limits(assembly, speed=args.speed, acceleration=args.accel, jerk=args.jerk)
    plan = plan_motion(assembly, steps, profile=args.profile, limits=limits, dt=args.dt,
                       tool=args.tool)
    report = motion_loads(assembly, plan, payload=not args.no_payload)
    if args.json:
        json.dump({"duration": plan.duration, **report.to_dict()}, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(report_text(report, plan.duration))
    return OVERLOAD if report.overloaded else 0
