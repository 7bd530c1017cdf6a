"""Self-collision check time per pose: ours (app/collision) beside pybullet and MuJoCo.

    .venv/bin/python bench/collision.py               # 200 poses each
    .venv/bin/python bench/collision.py --poses 500

Two robots of example-robot-data: the Franka Panda (7 axes; its collision meshes,
each checked as its convex hull) and ANYmal B (12 joints; boxes, cylinders and
spheres), with the pairs ``find_pairs`` proposes (300 random poses) allowed, as
a user of MoveIt's setup assistant would. All three tools check the same
geometry: ours reads the URDF; pybullet
loads our URDF export of that robot (self-collision on, the allowed pairs
filtered off with setCollisionFilterPair); MuJoCo loads our MJCF export (the
allowed pairs as <exclude>). One pose is: set the joints, then

- ours, single: ``check(assembly, q)`` (pose, broad phase, coal's distances for the
  survivors, the exact closest pair); ours, given transforms: ``check_transforms``
  of one pose's limb transforms (what the server does after a slider move: it has
  them already); ours, batched: ``check(assembly, Q)`` for all poses at once,
  divided by their number;
- pybullet: ``resetJointState`` per joint, ``performCollisionDetection``,
  ``getContactPoints``;
- MuJoCo: ``qpos``, ``mj_kinematics``, ``mj_collision``.

pybullet and MuJoCo report contacts only (no distance for separated pairs);
ours also gives the closest pair's exact distance.

Then the builder's hot path on the Panda: a slider move (``EditSession.set_values``)
with and without app.server.collisions.CollisionWatch listening (it only hands
the change to its worker), and the worker's check of each move (the time from
the move to the report). The machine is shared and the
figures are noisy: read the ratios, measured side by side in one run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import pybullet as pb

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.collision import check, check_transforms, collision_model, find_pairs  # noqa: E402
from app.engine.model import Assembly  # noqa: E402
from app.engine.pose import pose_batch  # noqa: E402
from app.formats.mjcf import export_mjcf, joint_name  # noqa: E402
from app.formats.urdf import read_urdf  # noqa: E402
from app.formats.urdf_export import urdf_joint_names, write_urdf  # noqa: E402
from tests.formats.references import robots_dir, sample_values  # noqa: E402

ROBOTS = {"Panda, 7 axes (hulls)": "panda_description/urdf/panda.urdf",
          "ANYmal B, 12 joints (primitives)": "anymal_b_simple_description/robots/anymal.urdf"}


def per_pose(fn, n: int) -> float:
    t = time.perf_counter()
    fn()
    return (time.perf_counter() - t) / n


def moving_values(a: Assembly, q: np.ndarray) -> list[dict[int, float]]:
    """Each pose's value of every moving limb (mimics included), by limb index."""
    out = []
    for qn in q:
        b = a.with_joint_vector(qn)
        out.append({i: lb.value for i, lb in enumerate(b.limbs) if lb.moves})
    return out


def ours(a: Assembly, q: np.ndarray) -> tuple[float, float, float, int]:
    check(a, q[:2])  # the model built and cached
    model, T = collision_model(a), pose_batch(a, q)
    single = per_pose(lambda: [check(a, qn) for qn in q], len(q))
    given = per_pose(lambda: [check_transforms(model, Tn) for Tn in T], len(q))
    batched = per_pose(lambda: check(a, q), len(q))
    return single, given, batched, int(check(a, q).colliding.any(axis=1).sum())


def bullet(a: Assembly, values: list[dict[int, float]], folder: Path) -> tuple[float, int]:
    write_urdf(a, folder / "r.urdf")
    client = pb.connect(pb.DIRECT)
    robot = pb.loadURDF(str(folder / "r.urdf"), useFixedBase=True,
                        flags=pb.URDF_USE_SELF_COLLISION, physicsClientId=client)
    links = {pb.getJointInfo(robot, j, physicsClientId=client)[12].decode(): j
             for j in range(pb.getNumJoints(robot, physicsClientId=client))}
    joints = {pb.getJointInfo(robot, j, physicsClientId=client)[1].decode(): j
              for j in range(pb.getNumJoints(robot, physicsClientId=client))}
    root = pb.getBodyInfo(robot, physicsClientId=client)[0].decode()
    links[root] = -1
    for pair in a.allowed_pairs:
        x, y = (links[n] for n in pair)
        pb.setCollisionFilterPair(robot, robot, x, y, 0, physicsClientId=client)
    names = urdf_joint_names(a)
    index = {i: joints[names[lb.name]] for i, lb in enumerate(a.limbs) if lb.moves}
    hits = 0

    def run() -> None:
        nonlocal hits
        for v in values:
            for i, x in v.items():
                pb.resetJointState(robot, index[i], x, physicsClientId=client)
            pb.performCollisionDetection(physicsClientId=client)
            hits += bool(pb.getContactPoints(robot, robot, physicsClientId=client))

    t = per_pose(run, len(values))
    pb.disconnect(client)
    return t, hits


def mj(a: Assembly, values: list[dict[int, float]], folder: Path) -> tuple[float, int]:
    export_mjcf(a, folder / "r.xml")
    model = mujoco.MjModel.from_xml_path(str(folder / "r.xml"))
    data = mujoco.MjData(model)
    adr = {i: model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                  joint_name(a, i))] for i in values[0]}
    qpos = np.tile(model.qpos0, (len(values), 1))
    for n, v in enumerate(values):
        for i, x in v.items():
            qpos[n, adr[i]] = x
    hits = 0

    def run() -> None:
        nonlocal hits
        for row in qpos:
            data.qpos[:] = row
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            hits += data.ncon > 0

    return per_pose(run, len(values)), hits


def hot_path(a: Assembly, q: np.ndarray) -> tuple[float, float, float]:
    """Per move: set_values alone, set_values with the watch, the watch's check."""
    from app.server.collisions import CollisionWatch
    from app.server.state import EditSession

    moves = [dict(zip(a.joint_names, qn.tolist(), strict=True)) for qn in q]
    times = []
    for watching in (False, True):
        session = EditSession(a, file="bench")
        watch = CollisionWatch(session) if watching else None
        if watch is not None:
            watch.wait(60)
        t = time.perf_counter()
        checks = []
        for values in moves:
            session.set_values(values)
            if watch is not None:  # one move at a time, as a slider sends them
                checks.append(watch.wait(10).seconds)
        times.append((time.perf_counter() - t) / len(moves))
        if watch is not None:
            times.append(float(np.median(checks)))
            watch.close()
    return times[0], times[1], times[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--poses", type=int, default=200)
    args = parser.parse_args()
    rows = []
    for label, rel in ROBOTS.items():
        a = read_urdf(robots_dir() / rel).assembly
        a = a.with_allowed_collisions([p.pair for p in find_pairs(a, 300)])
        m = collision_model(a)
        q = sample_values(a, args.poses, 0)
        values = moving_values(a, q)
        with tempfile.TemporaryDirectory() as tmp:
            single, given, batched, n_ours = ours(a, q)
            t_pb, n_pb = bullet(a, values, Path(tmp))
            t_mj, n_mj = mj(a, values, Path(tmp))
        rows.append((label, len(m.geometries), len(m.pairs), single, given, batched, t_pb, t_mj,
                     (n_ours, n_pb, n_mj)))
    print(f"{args.poses} random poses each; microseconds per pose (ratio: ours batched / "
          "the other)\n")
    print("| robot | geoms | pairs | ours single | ours, given transforms | ours batched | "
          "pybullet | MuJoCo | batched / pybullet | batched / MuJoCo | "
          "poses colliding (ours, pybullet, MuJoCo) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for label, g, k, s, t, b, p, j, hits in rows:
        print(f"| {label} | {g} | {k} | {s * 1e6:.0f} | {t * 1e6:.0f} | {b * 1e6:.0f} | "
              f"{p * 1e6:.0f} | {j * 1e6:.0f} | {b / p:.2f} | {b / j:.2f} | {hits} |")


    a = read_urdf(robots_dir() / ROBOTS_HOT).assembly
    a = a.with_allowed_collisions([p.pair for p in find_pairs(a, 300)])
    q = sample_values(a, min(args.poses, 100), 1)
    alone, watched, worker = hot_path(a, q)
    print(f"\nSlider moves on the Panda (hulls), {len(q)} moves, milliseconds per move:\n")
    print("| set_values alone | set_values + collision watch (move to report) | "
          "the watch's check alone (median) |")
    print("|---:|---:|---:|")
    print(f"| {alone * 1e3:.2f} | {watched * 1e3:.2f} | {worker * 1e3:.2f} |")


ROBOTS_HOT = "panda_description/urdf/panda.urdf"

if __name__ == "__main__":
    main()
