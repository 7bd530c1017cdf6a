"""The ``simulate`` command: the robot in MuJoCo under gravity, each joint a position
servo holding its pose or tracking a plan (app.formats.simulation, docs/simulation.md)."""

from __future__ import annotations

import argparse
import time

from app.cli.engine import add_set_option, apply_settings, positive_number
from app.cli.robots import robot_path
from app.engine.files import read_json, write_json_atomic
from app.formats import load_assembly, writer_for
from app.formats.simulation import hold_targets, plan_targets, simulate


def _simulate(args: argparse.Namespace) -> int:
    writer_for(args.out)  # a .json (checked before anything runs)
    assembly = apply_settings(load_assembly(robot_path(args.file)), args.set)
    targets = (hold_targets(assembly) if args.hold
               else plan_targets(assembly, read_json(args.plan)))
    start = time.perf_counter()
    log = simulate(assembly, targets, args.seconds, payload=args.payload or 0.0)
    wall = time.perf_counter() - start
    write_json_atomic(args.out, log.to_dict())
    print(f"wrote {args.out}: {args.seconds:g} s simulated in {wall:.2f} s "
          f"({args.seconds / wall:.1f}x real time), {len(log.time)} samples")
    width = max([len(n) for n in log.joint_names] + [5])
    print(f"  {'joint':<{width}}  {'max error':>10}  {'peak torque':>11}  {'effort':>8}")
    for k, name in enumerate(log.joint_names):
        peak = float(abs(log.torque[:, k]).max()) if len(log.time) else 0.0
        effort = "-" if log.effort[k] == float("inf") else f"{log.effort[k]:.4g}"
        mark = "  saturated" if log.saturated[k] else ""
        print(f"  {name:<{width}}  {log.max_error[k]:>10.3g}  {peak:>11.4g}  {effort:>8}{mark}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="run the robot in MuJoCo: servos holding a pose or tracking a plan",
        description=(
            "Simulate FILE in MuJoCo (its MJCF export, in memory) under gravity for "
            "--seconds, every joint a position servo within its effort (the limb's, or "
            "its drive's) holding the limbs' values (--hold) or tracking a plan "
            "(--plan P.json, from robot-builder move ... --out P.json). Writes --out "
            "LOG.json: time, q and torque per joint, saturated and max_error per joint "
            "(docs/simulation.md)."
        ),
    )
    p.add_argument("file")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--hold", action="store_true", help="hold the limbs' values")
    what.add_argument("--plan", help="a motion plan (JSON) to track")
    p.add_argument("--seconds", type=positive_number, required=True, help="simulated time (s)")
    p.add_argument("--out", required=True, help="LOG.json")
    p.add_argument("--payload", type=positive_number, default=None, metavar="KG",
                   help="a point mass at the deepest limb's origin (kg)")
    add_set_option(p)
    p.set_defaults(run=_simulate)


__all__ = ["register"]
