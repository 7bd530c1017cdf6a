"""``robot-builder collide``: self-collision verdicts at poses, and pairs to allow
(docs/collision.md)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from app.cli.robots import robot_path
from app.collision import check, find_pairs
from app.engine.errors import ModelError
from app.engine.files import read_json, save_assembly
from app.engine.model import Assembly
from app.formats import load_assembly

#: Most samples one file may hold.
MAX_SAMPLES = 100_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "collide",
        help="self-collision at poses: colliding pairs and the closest pair",
        description="Check a robot for self-collision at each pose of --samples (a JSON list "
        'of {"q": {NAME: value}}, NAME a limb or its joint_name, missing joints at the '
        "robot's own values), or at its own values; or propose pairs to allow "
        "(--find-pairs). Prints JSON.",
    )
    p.add_argument("file", metavar="FILE")
    p.add_argument("--samples", metavar="S.json", help="the poses to check")
    p.add_argument("--find-pairs", action="store_true",
                   help="sample random poses and propose pairs to allow (adjacent through "
                   "fixed joints, colliding at the robot's values, colliding almost always)")
    p.add_argument("--poses", type=int, default=1000, metavar="N",
                   help="random poses sampled by --find-pairs (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed of --find-pairs")
    p.add_argument("--out", metavar="ROBOT.json",
                   help="with --find-pairs: write the robot with the proposals allowed")
    p.set_defaults(run=_collide)


def _collide(args: argparse.Namespace) -> int:
    assembly = load_assembly(robot_path(args.file))
    if args.find_pairs:
        if args.samples:
            raise ModelError("--find-pairs samples its own poses; leave out --samples")
        found = find_pairs(assembly, args.poses, seed=args.seed)
        out: dict = {"proposals": [p.to_dict() for p in found]}
        if args.out:
            have = [list(p) for p in assembly.allowed_collisions]
            robot = assembly.with_allowed_collisions(have + [list(p.pair) for p in found])
            if Path(args.out).suffix.lower() != ".json":
                raise ModelError(f"--out writes the robot's own file (.json), not '{args.out}'")
            save_assembly(robot, Path(args.out))
            out["written"] = args.out
        print(json.dumps(out, indent=2))
        return 0
    if args.out:
        raise ModelError("--out is only for --find-pairs")
    q = (assembly.joint_values()[None] if args.samples is None
         else sample_poses(assembly, read_json(args.samples), args.samples))
    report = check(assembly, q)
    print(json.dumps({"results": [report.summary(n) for n in range(len(report))]}, indent=2))
    return 0


def sample_poses(assembly: Assembly, data: object, source: str) -> np.ndarray:
    """(N, J) joint vectors from a samples list ``[{"q": {NAME: value}}, ...]``; a joint a
    sample leaves out keeps the robot's value. A bad sample is a sentence naming it."""
    if not isinstance(data, list):
        raise ModelError('must hold a list of samples [{"q": {"joint": value}}, ...]',
                         source=source)
    if len(data) > MAX_SAMPLES:
        raise ModelError(f"holds {len(data)} samples, over the limit of {MAX_SAMPLES}",
                         source=source)
    out = np.empty((len(data), len(assembly.joint_names)))
    for n, sample in enumerate(data):
        where = f"sample {n}"
        if not isinstance(sample, Mapping) or set(sample) - {"q"}:
            raise ModelError(f'{where} must be an object {{"q": {{"joint": value}}}}',
                             source=source)
        values = sample.get("q", {})
        if not isinstance(values, Mapping):
            raise ModelError(f'{where}: q must be an object {{"joint": value}}', source=source)
        for name, value in values.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ModelError(f"{where}: the value of '{name}' must be a number",
                                 source=source)
        try:
            out[n] = assembly.with_values(values).joint_values()
        except ModelError as e:
            raise ModelError(f"{where}: {e.message}", source=source) from None
    return out
