"""Motion commands: ``motor`` (book 9.1: a motor and its gear ratio) and
``move`` (a coordinated move between keyframes, written as CSV or JSON; with
``--check-collisions`` checked for self-collision along its samples first: a
motion that collides is one sentence naming its first colliding sample, exit 1,
nothing written)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from app.cli.robots import robot_path
from app.collision import checkable, first_collision
from app.engine.drive import load_figures, matched_pulley, ratio_table
from app.engine.errors import ModelError
from app.engine.files import write_json_atomic, write_text_atomic
from app.engine.motor import Motor
from app.formats import load_assembly
from app.motion.coordinated import axis_limits, parse_steps, plan_motion
from app.motion.plan import Plan


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def motor_report(args: argparse.Namespace) -> dict:
    """Everything the ``motor`` command prints, as a JSON-ready dict (SI units)."""
    motor = Motor.create(
        voltage=args.voltage,
        stall_torque=args.stall_torque,
        no_load_rpm=args.no_load_rpm,
        resistance=args.resistance,
        rotor_inertia=args.rotor_inertia,
        where="the motor",
    )
    mass = args.load_mass or 0.0
    if mass < 0 or not math.isfinite(mass):
        raise ModelError(f"--load-mass must be zero or more, not {args.load_mass}")
    if args.pulley is not None and not (args.pulley > 0 and math.isfinite(args.pulley)):
        raise ModelError(f"--pulley must be more than zero metres per radian, not {args.pulley}")
    if args.standing_force < 0 or not math.isfinite(args.standing_force):
        raise ModelError(f"--standing-force must be zero or more, not {args.standing_force}")
    half = motor.speed_at_max_power
    out: dict = {
        "k_v": motor.k_v,
        "k_t": motor.k_t,
        "k_mismatch": motor.k_mismatch,
        "warnings": list(motor.warnings),
        "stall_current": motor.stall_current,
        "no_load_speed": motor.no_load_speed,
        "max_power": motor.max_power,
        "speed_at_max_power": half,
        "heat_at_max_power": float(motor.heat(half)),
        "time_constant": motor.time_constant,
        "matched_pulley": _finite(matched_pulley(motor, mass)),
    }
    r = args.pulley if args.pulley is not None else out["matched_pulley"]
    out["pulley"] = r
    figures = (
        load_figures(motor, r, mass, standing=args.standing_force) if r is not None else {}
    )
    for key in ("max_acceleration", "top_speed", "standing_torque", "holding_heat"):
        out[key] = _finite(float(figures[key])) if key in figures else None
    if figures and figures["standing_torque"] >= motor.stall_torque:
        out["warnings"].append(
            f"the standing force needs {float(figures['standing_torque']):.4g} N m at the "
            "motor, more than its stall torque: raise the gear ratio"
        )
    table = ratio_table(motor, mass, standing=args.standing_force)
    out["ratio_table"] = [
        {k: _finite(float(v[i])) for k, v in table.items()} for i in range(len(table["factor"]))
    ]
    return out


def _motor_text(args: argparse.Namespace, rep: dict) -> str:
    lines = [
        f"motor: {args.voltage:g} V, stall torque {args.stall_torque:g} N m, "
        f"{args.no_load_rpm:g} rpm no load, {args.resistance:g} ohm, "
        f"rotor {args.rotor_inertia:g} kg m^2",
        f"  k_V = {rep['k_v']:.4g} V s/rad   k_T = {rep['k_t']:.4g} N m/A"
        f"   (differ by {100 * rep['k_mismatch']:.1f}%)",
        f"  stall current {rep['stall_current']:.4g} A   no-load speed "
        f"{rep['no_load_speed']:.4g} rad/s   time constant {1000 * rep['time_constant']:.4g} ms",
        f"  greatest power {rep['max_power']:.4g} W at {rep['speed_at_max_power']:.4g} rad/s"
        f" (heat there {rep['heat_at_max_power']:.4g} W)",
    ]
    lines += [f"  warning: {w}" for w in rep["warnings"]]
    if rep["pulley"] is not None:
        which = "given" if args.pulley is not None else "matched"
        lines.append(
            f"load {args.load_mass or 0:g} kg through the {which} pulley "
            f"r = {1000 * rep['pulley']:.4g} mm/rad: peak acceleration "
            f"{rep['max_acceleration']:.4g} m/s^2, top speed {rep['top_speed']:.4g} m/s"
        )
    if rep["ratio_table"]:
        lines.append(
            f"gear ratio around the match (r = {1000 * rep['matched_pulley']:.4g} mm/rad), "
            f"standing force {args.standing_force:g} N:"
        )
        head = ("ratio x", "r mm/rad", "accel m/s^2", "of best", "top m/s", "hold N m",
                "hold heat W")
        lines.append("  " + "".join(f"{h:>12}" for h in head))
        for row in rep["ratio_table"]:
            cells = (
                f"{row['factor']:.3g}", f"{1000 * row['pulley']:.4g}",
                f"{row['max_acceleration']:.4g}", f"{100 * row['relative_acceleration']:.0f}%",
                f"{row['top_speed']:.4g}", f"{row['standing_torque']:.4g}",
                f"{row['holding_heat']:.4g}",
            )
            lines.append("  " + "".join(f"{c:>12}" for c in cells))
    elif rep["matched_pulley"] is None:
        lines.append("(give --load-mass and --rotor-inertia for the matched ratio and the table)")
    return "\n".join(lines)


def _motor(args: argparse.Namespace) -> int:
    rep = motor_report(args)
    print(json.dumps(rep, indent=2) if args.json else _motor_text(args, rep))
    return 0


def _span(t0: float, t1: float) -> str:
    """A time span in seconds as printed, "   0.120-  0.480 s", or "at 0.120 s" (padded
    alike) for a run of one sample (the page's words; it said "0.120-  0.120 s")."""
    if f"{t0:.3f}" == f"{t1:.3f}":
        return f"{f'at {t0:.3f}':>15} s"
    return f"{t0:7.3f}-{t1:7.3f} s"


def plan_summary(plan: Plan) -> str:
    """A few lines: duration, samples, where each axis limits, peak use of limits."""
    lines = [f"{plan.profile} motion of {plan.duration:.4g} s, {len(plan.times)} samples:"]
    lines += [
        f"  {_span(s.t0, s.t1)}  {s.kind:6} {s.start} -> {s.goal}" for s in plan.segments
    ]
    lines.append("limited by:")
    lines += [
        f"  {_span(t0, t1)}  {who} {kind}"
        for t0, t1, who, kind in plan.limiting_runs()
        if who is not None
    ]
    lines.append("peak use of the limits (speed, acceleration):")
    lines += [
        f"  {n:12} {100 * v:5.1f}% {100 * a:5.1f}%"
        for n, (v, a) in zip(plan.joint_names, plan.peak_usage().tolist(), strict=True)
    ]
    return "\n".join(lines)


def _move(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() not in (".csv", ".json"):
        raise ModelError(f"--out {args.out!r} must end in .csv or .json")
    if not out.parent.is_dir():
        raise ModelError(f"--out {args.out!r}: the folder {str(out.parent)!r} does not exist")
    assembly = load_assembly(robot_path(args.file))
    kind = "linear" if args.linear else "joint"
    steps = [(args.start, kind), *parse_steps(args.via or "", kind), (args.goal, kind)]
    limits = axis_limits(assembly, speed=args.speed, acceleration=args.accel, jerk=args.jerk)
    plan = plan_motion(assembly, steps, profile=args.profile, limits=limits, dt=args.dt,
                       tool=args.tool)
    if args.check_collisions:
        if not checkable(assembly):
            raise ModelError("--check-collisions: the robot has no pair of limbs to check "
                             "(no collision geometry, or every pair allowed)")
        hit = first_collision(assembly, plan.times, plan.positions, plan.joint_names)
        if hit is not None:
            raise ModelError(
                f"the motion collides with itself: first at t = {hit.time:.4g} s (sample "
                f"{hit.index} of {len(plan.times)}): {hit.words}; nothing written")
    if out.suffix.lower() == ".csv":
        write_text_atomic(out, plan.to_csv())
    else:
        write_json_atomic(out, plan.to_dict())
    print(plan_summary(plan))
    if args.check_collisions:
        print(f"no self-collision at any of the {len(plan.times)} samples")
    print(f"wrote {out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "motor",
        help="a DC motor from its datasheet, and the gear ratio for a load (book 9.1)",
        description="k_V, k_T, stall current, power, time constant; with a load, the matched "
        "effective pulley, peak acceleration, top speed and a table against the gear ratio.",
    )
    p.add_argument("--voltage", type=float, required=True, help="rated voltage, V")
    p.add_argument("--stall-torque", type=float, required=True, help="stall torque, N m")
    p.add_argument("--no-load-rpm", type=float, required=True, help="no-load speed, rev/min")
    p.add_argument("--resistance", type=float, required=True, help="winding resistance, ohm")
    p.add_argument("--rotor-inertia", type=float, default=0.0, help="rotor inertia, kg m^2")
    p.add_argument("--load-mass", type=float, help="mass of the load, kg")
    p.add_argument("--pulley", type=float,
                   help="effective pulley: metres of load travel per radian of motor "
                   "(gearbox included); default the matched one")
    p.add_argument("--standing-force", type=float, default=0.0,
                   help="force always on the load (gravity, cutting), N")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(run=_motor)

    p = sub.add_parser(
        "move",
        help="plan a coordinated move between keyframes and write it as CSV or JSON",
        description="All axes start and finish together, each within its drive's speed, "
        "acceleration and jerk; --linear moves the tool in a straight line.",
    )
    p.add_argument("file", help="assembly file with keyframes (or a robot's name)")
    p.add_argument("--from", dest="start", required=True, help="keyframe to start from")
    p.add_argument("--to", dest="goal", required=True, help="keyframe to end at")
    p.add_argument("--via", help="keyframes on the way, comma-separated; prefix one with "
                   "'linear:' or 'joint:' to choose how to reach it")
    p.add_argument("--linear", action="store_true", help="straight-line moves of the tool")
    p.add_argument("--profile", choices=("trapezoid", "scurve"), default="trapezoid")
    p.add_argument("--out", required=True, help="FILE.csv or FILE.json")
    p.add_argument("--dt", type=float, default=0.01, help="sampling interval, s")
    p.add_argument("--speed", type=float, help="speed limit for joints without a drive")
    p.add_argument("--accel", type=float, help="acceleration limit for joints without a drive")
    p.add_argument("--jerk", type=float, help="jerk limit for joints without a drive")
    p.add_argument("--tool", help="tool point of straight-line moves, LIMB or LIMB:POINT "
                   "(default the last limb's last point)")
    p.add_argument("--check-collisions", action="store_true",
                   help="check every sample for self-collision first: a motion that "
                   "collides is refused (exit 1, its first collision named, nothing written)")
    p.set_defaults(run=_move)
