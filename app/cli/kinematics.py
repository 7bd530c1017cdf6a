"""Kinematics commands: ``fk``, ``ik`` and ``workspace`` (book 9.3 and 9.4).

FILE is an assembly or a chain file. Without ``--tool`` a chain's tool is its
own end frame and an assembly's the last point of its last limb; ``--tool
LIMB[:POINT]`` picks a limb and a point index on its shape (a chain is then
opened as its stick-figure assembly, whose limbs are named after the joints).
Joint values are radians or metres, or ``30deg``; a list that starts with a
minus sign is written with ``=`` (``--q=-0.5,0,0``), as argparse would
otherwise take it for an option.

``ik --targets T.json`` solves a JSON list of 4x4 poses (of [x, y, z] with
``--position-only``) as one batch and prints ``{"joint_names", "results":
[{"success", "q", "position_error", "orientation_error"}, ...]}`` in the
order given.

Exit codes: 0 done, 1 bad input (the error sentence on stderr), 2 for ``ik``
when the target (or any of the targets) was not reached (the JSON of the
closest pose is still printed on stdout).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from app.cli.engine import add_view_options, parse_quantity, parse_size, view_from_args
from app.cli.robots import ROBOT_HELP, robot_path
from app.engine.errors import ModelError
from app.engine.files import read_json, write_json_atomic
from app.engine.model import Assembly
from app.engine.transforms import check_transform
from app.formats import assembly_from_dict
from app.kinematics.chain import FORMAT as CHAIN_FORMAT
from app.kinematics.chain import Chain, chain_from_dict
from app.kinematics.ik import METHODS, Aim, all_solutions, keep_joint, solve_ik, solve_ik_batch
from app.kinematics.jacobian import Kinematics, kinematics, parse_tool
from app.kinematics.workspace import workspace_png, workspace_points

UNREACHED = 2
#: At most this many targets in one ``ik --targets`` file.
MAX_TARGETS = 10_000


def load_model(path: str) -> Chain | Assembly:
    """A chain file as a :class:`Chain`, anything else as an assembly (``path`` may name a
    robot of the workspace or the library: app.cli.robots)."""
    path = str(robot_path(path))
    data = read_json(path)
    try:
        if isinstance(data, dict) and data.get("format") == CHAIN_FORMAT:
            return chain_from_dict(data)
        return assembly_from_dict(data)
    except ModelError as e:
        raise e if e.source else e.with_source(path) from None


def parse_values(text: str, what: str) -> list[float]:
    """``V1,V2,...``: numbers, or angles written ``30deg``."""
    items = [t for t in text.split(",")]
    if not text.strip() or any(not t.strip() for t in items):
        raise ModelError(f"{what} must be comma-separated values such as 0.1,0.2,30deg")
    return [parse_quantity(t.strip(), what) for t in items]


def _tools(args: argparse.Namespace) -> list | None:
    return [parse_tool(t) for t in args.tool] if args.tool else None


def _fk(args: argparse.Namespace) -> int:
    kin = kinematics(load_model(args.file), _tools(args))
    q = parse_values(args.q, "--q")
    if len(q) != kin.dof:
        raise ModelError(
            f"--q has {len(q)} values but the robot has {kin.dof} joints "
            f"({', '.join(kin.joint_names)})"
        )
    T = kin.forward(np.array(q))[0]
    out = {"transform": T[0].tolist()} if len(T) == 1 else {"transforms": T.tolist()}
    print(json.dumps(out))
    return 0


def _target(args: argparse.Namespace, tools: int) -> np.ndarray:
    poses, positions = args.target_pose or [], args.target_position or []
    if bool(poses) == bool(positions):
        raise ModelError("give either --target-pose or --target-position (not both)")
    if poses:
        targets = []
        for text in poses:
            try:
                targets.append(np.array(json.loads(text), dtype=np.float64))
            except (json.JSONDecodeError, TypeError, ValueError):
                raise ModelError(
                    "--target-pose must be a 4x4 JSON list such as "
                    "[[1,0,0,0.5],[0,1,0,0],[0,0,1,0.3],[0,0,0,1]]"
                ) from None
            if targets[-1].shape != (4, 4):
                raise ModelError(f"--target-pose must be 4x4, not shape {targets[-1].shape}")
    else:
        targets = [np.array(parse_values(t, "--target-position")) for t in positions]
        if any(t.shape != (3,) for t in targets):
            raise ModelError("--target-position must be three values X,Y,Z (metres)")
    if len(targets) != tools:
        raise ModelError(f"give one target for each of the {tools} tools, not {len(targets)}")
    return np.array(targets if tools > 1 else targets[0])


def _batch_targets(path: str, position_only: bool, tools: int) -> np.ndarray:
    """The targets of a ``--targets`` file: a JSON list of 4x4 poses (of [x, y, z]
    with --position-only), each a list of one per tool when there are several:
    (N, 4, 4) / (N, 3), or (N, K, 4, 4) / (N, K, 3)."""
    data = read_json(path)
    what = "[x, y, z] positions" if position_only else "4x4 poses"
    if not isinstance(data, list) or not data:
        raise ModelError(f"--targets {path} must hold a non-empty JSON list of {what}")
    if len(data) > MAX_TARGETS:
        raise ModelError(f"--targets {path} has {len(data)} targets, over the {MAX_TARGETS} limit")
    core = (3,) if position_only else (4, 4)
    shape = core if tools == 1 else (tools, *core)
    out = np.empty((len(data), *shape))
    for i, item in enumerate(data):
        where = f"--targets {path}: target {i}"
        try:
            value = np.asarray(item, dtype=np.float64)
        except (TypeError, ValueError):
            value = None
        if value is None or value.shape != shape:
            each = "an [x, y, z] position" if position_only else "a 4x4 pose"
            one = each if tools == 1 else f"a list of {tools} ({each} for each tool)"
            flag = "" if position_only else " (positions need --position-only)"
            raise ModelError(f"{where} must be {one}{flag}")
        if not np.all(np.isfinite(value)):
            raise ModelError(f"{where} has a non-finite number")
        if not position_only:
            for T in value.reshape(-1, 4, 4):
                check_transform(T, where)
        out[i] = value
    return out


def _ik_batch(
    args: argparse.Namespace, kin: Kinematics, seed: list[float] | None, aim: Aim | None
) -> int:
    """``ik --targets``: one batch, the results in the order given."""
    targets = _batch_targets(args.targets, args.position_only, len(kin.tools))
    result = solve_ik_batch(kin, targets, seeds=seed, method=args.method, aim=aim)
    ori = result.orientation_error
    results = [
        {
            "success": bool(result.success[i]),
            "q": result.q[i].tolist(),
            "position_error": float(result.position_error[i]),
            "orientation_error": None if ori is None else float(ori[i]),
        }
        for i in range(len(targets))
    ]
    print(json.dumps({"joint_names": list(kin.joint_names), "results": results}))
    missed = int((~result.success).sum())
    if missed:
        print(f"not reached: {missed} of {len(targets)} targets", file=sys.stderr)
        return UNREACHED
    return 0


def _ik(args: argparse.Namespace) -> int:
    model = load_model(args.file)
    kin = kinematics(model, _tools(args))
    if args.targets is not None:
        if args.target_pose or args.target_position or args.all:
            raise ModelError("--targets takes no --target-pose, --target-position or --all")
    elif args.position_only:
        raise ModelError("--position-only goes with --targets (else use --target-position)")
    else:
        target = _target(args, len(kin.tools))
    seed = None if args.seed is None else parse_values(args.seed, "--seed")
    if seed is not None and len(seed) != kin.dof:
        raise ModelError(f"--seed has {len(seed)} values but the robot has {kin.dof} joints")
    if args.all and (args.keep or args.method != "lm"):
        raise ModelError("--all finds every solution with lm; it takes no --keep or --method")
    aim = None
    if args.keep:
        name, sep, text = args.keep.partition("=")
        aim = keep_joint(kin.model, name, parse_quantity(text, "--keep") if sep else 0.0)
    if args.targets is not None:
        return _ik_batch(args, kin, seed, aim)
    if args.all:
        result = all_solutions(kin, target, seed=seed)
    else:
        result = solve_ik(kin, target, seed=seed, method=args.method, aim=aim)
    out = result.to_dict()
    if not args.all:
        out["solutions"] = [out["q"]] if result.success else []
    print(json.dumps(out))
    if result.aim is not None and not result.aim["met"]:
        print(f"aim not met: {result.aim['note']}", file=sys.stderr)
    if not result.success:
        off = f"{result.position_error:.3g} m"
        if result.orientation_error is not None:
            off += f" and {result.orientation_error:.3g} rad"
        print(f"not reached: the closest pose found is {off} off the target", file=sys.stderr)
        return UNREACHED
    return 0


class _Bar:
    """A progress bar on stderr."""

    def __call__(self, done: int, total: int) -> None:
        filled = int(30 * done / total)
        sys.stderr.write(f"\rworkspace [{'#' * filled}{'.' * (30 - filled)}] {done}/{total}")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _workspace(args: argparse.Namespace) -> int:
    model = load_model(args.file)
    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".json"):
        raise ModelError(f"--out {args.out!r} must end in .png or .json")
    size = parse_size(args.size)
    ws = workspace_points(
        model, args.samples, parse_tool(args.tool) if args.tool else None, progress=_Bar()
    )
    if out.suffix.lower() == ".json":
        write_json_atomic(out, ws.to_dict())
    else:
        workspace_png(ws, out, view=view_from_args(args), size=size)
    m = ws.manipulability
    print(f"wrote {out}: {len(m)} tool points, manipulability {m.min():.3g} to {m.max():.3g}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    tool_help = "the tool: LIMB or LIMB:POINT (point index on the limb's shape)"
    p = sub.add_parser(
        "fk",
        help="forward kinematics: the tool's 4x4 world transform",
        description='Print {"transform": 4x4} of the tool at joint values --q.',
    )
    p.add_argument("file", help=ROBOT_HELP)
    p.add_argument(
        "--q",
        required=True,
        help="joint values V1,V2,... (rad or m, or 30deg); --q=-0.1,... when the first is negative",
    )
    p.add_argument("--tool", action="append", help=tool_help + "; repeat for several tools")
    p.set_defaults(run=_fk)

    p = sub.add_parser(
        "ik",
        help="inverse kinematics: joint values that put the tool on a target",
        description='Print {"success", "q", "position_error", "orientation_error", '
        '"solutions", ...}; exit 0 when reached, 2 when not (closest pose printed), '
        "1 on bad input.",
    )
    p.add_argument("file", help=ROBOT_HELP)
    p.add_argument("--target-pose", action="append", help="4x4 JSON pose of the tool; repeatable")
    p.add_argument("--target-position", action="append", help="X,Y,Z in metres; repeatable")
    p.add_argument("--tool", action="append", help=tool_help + "; one per target")
    p.add_argument(
        "--targets",
        metavar="T.json",
        help=f"a JSON list of 4x4 poses (at most {MAX_TARGETS:,}) solved as one batch; "
        'prints {"results": [{"success", "q", "position_error", "orientation_error"}, ...]}',
    )
    p.add_argument(
        "--position-only",
        action="store_true",
        help="with --targets: the list holds [x, y, z] positions",
    )
    p.add_argument("--seed", help="starting joint values V1,V2,...")
    p.add_argument("--all", action="store_true", help="every distinct solution")
    p.add_argument(
        "--method",
        choices=METHODS,
        default="lm",
        help="lm (damped least squares) or approx (the book's successive approximation)",
    )
    p.add_argument(
        "--keep",
        metavar="JOINT[=VALUE]",
        help="redundant arms: keep this joint near VALUE (default 0) in the null space",
    )
    p.set_defaults(run=_ik)

    p = sub.add_parser(
        "workspace",
        help="the cloud of reachable tool points, coloured by manipulability",
        description="Sample joint values within limits; write a PNG picture or JSON points.",
    )
    p.add_argument("file", help=ROBOT_HELP)
    p.add_argument("--samples", type=int, required=True, help="number of sampled configurations")
    p.add_argument("--out", required=True, help="FILE.png or FILE.json")
    p.add_argument("--tool", help=tool_help)
    add_view_options(p, default="front")
    p.set_defaults(run=_workspace)
