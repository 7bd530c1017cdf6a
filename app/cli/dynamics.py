"""``robot-builder dynamics``: the joint torques of samples of motion (docs/dynamics.md)."""

from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import numpy as np

from app.cli.engine import parse_quantity
from app.cli.robots import robot_path
from app.dynamics.mass import massless_note
from app.dynamics.samples import Samples, from_json, from_npz
from app.dynamics.torques import joint_torques, massless_limbs
from app.engine.errors import ModelError
from app.engine.files import read_json, write_bytes_atomic
from app.engine.model import Assembly
from app.formats import load_assembly


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dynamics",
        help="the torque (N m) or force (N) every joint exerts along samples of motion",
        description=(
            "Inverse dynamics of FILE: for each sample of q, qd, qdd, the torque "
            "(revolute, N m) or force (prismatic, N) each joint's actuator exerts, "
            "tau = M(q) qdd + C(q, qd) qd + g(q) under the robot's gravity (parts and "
            "payloads; no rotor inertia or friction; a mimic's torque carried by its "
            "leader). --samples is a .json or .npz file, or JSON text: a list of "
            '{"q": {NAME: v}, "qd": {...}, "qdd": {...}} (NAME a limb or its joint '
            "name; a missing q is the limb's value, missing rates 0), or arrays "
            '{"names": [...], "q": [[...]], "qd": [[...]], "qdd": [[...]]}; an .npz '
            "holds arrays names, q, qd, qdd of shape (n, dof). Prints "
            '{"torques": [{LIMB: tau}, ...]}, or with --out T.npz writes arrays names '
            "and torques (n, dof)."
        ),
    )
    p.add_argument("file")
    p.add_argument("--samples", required=True, metavar="S",
                   help="S.json, S.npz or JSON text (see above)")
    p.add_argument("--out", default=None, metavar="T.npz",
                   help="write arrays names and torques (n, dof) instead of printing")
    p.add_argument("--gravity", default=None, metavar="GX,GY,GZ",
                   help="gravity in m/s² (default the robot's, 0,0,-9.81)")
    p.add_argument("--no-payload", action="store_true",
                   help="leave the limbs' payloads out")
    p.set_defaults(run=_dynamics)


def parse_gravity(text: str) -> tuple[float, float, float]:
    """``GX,GY,GZ`` -> three finite numbers (m/s²)."""
    parts = text.split(",")
    if len(parts) != 3:
        raise ModelError(f"--gravity {text!r} must be written GX,GY,GZ (m/s²), e.g. 0,0,-9.81")
    gx, gy, gz = (parse_quantity(x, "--gravity") for x in parts)
    return gx, gy, gz


def read_samples(assembly: Assembly, text: str) -> Samples:
    """``--samples``: an .npz file, a JSON file, or JSON text."""
    if text.lower().endswith(".npz"):
        return from_npz(assembly, text)
    path = Path(text)
    if text.lower().endswith(".json") or (len(text) < 4096 and path.is_file()):
        return from_json(assembly, read_json(path))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ModelError(f"--samples is neither a file nor JSON ({e.msg} at column "
                         f"{e.colno})") from None
    return from_json(assembly, data)


def _dynamics(args: argparse.Namespace) -> int:
    assembly = load_assembly(robot_path(args.file))
    gravity = None if args.gravity is None else parse_gravity(args.gravity)
    if gravity is not None:
        assembly = assembly.with_gravity(gravity)
    if args.out is not None and not args.out.lower().endswith(".npz"):
        raise ModelError(f"--out {args.out!r} must end in .npz")
    samples = read_samples(assembly, args.samples)
    payload = not args.no_payload
    tau = joint_torques(assembly, samples.q, samples.qd, samples.qdd, payload=payload)
    note = massless_note(massless_limbs(assembly, payload=payload))
    if note:
        print(f"note: {note}", file=sys.stderr)
    if args.out is not None:
        out = Path(args.out)
        if not out.parent.is_dir():
            raise ModelError(f"cannot write '{out}': the folder '{out.parent}' does not exist")
        buffer = io.BytesIO()
        np.savez(buffer, names=np.array(samples.names), torques=tau)
        write_bytes_atomic(out, buffer.getvalue())
        print(f"wrote {out} ({len(tau)} samples, {len(samples.names)} joints)")
        return 0
    rows = [dict(zip(samples.names, map(float, row), strict=True)) for row in tau]
    json.dump({"torques": rows}, sys.stdout)
    sys.stdout.write("\n")
    return 0
