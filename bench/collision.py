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
  survivors, the exact closest pair); ours, given transforms: ``check_transforms`` of
  one pose's limb transforms (what the server does after a slider move: it has them
  already); ours, batched: ``check(assembly, Q)`` for all poses at once, divided by
  their number; ours, batched verdicts: ``check(assembly, Q, closest=False)`` (the
  colliding pairs only: coal's boolean collide, no depth and no distance);
- pybullet: ``resetJointState`` per joint, ``performCollisionDetection``,
  ``getContactPoints``;
- MuJoCo: ``qpos``, ``mj_kinematics``, ``mj_collision``.

pybullet and MuJoCo report contacts (the verdict and the depth of touching pairs, no
distance for separated ones): the like-for-like figure is ours, batched verdicts
(verdicts / MuJoCo); ours, batched also gives the closest pair's exact distance.
Times are CPU time, the best of 5 runs.

Then the builder's hot path on the Panda: a slider move (``EditSession.set_values``)
with and without app.server.collisions.CollisionWatch listening (it only hands
the change to its worker), and the worker's check of each move (the time from
the move to the report).

Then the same moves reaching the pages (the issue's goal: under 20 ms): the real
server (app.server.run.Builder, viser included) on the Panda, a page's /api/live
socket listening over loopback; each move is ``set_values`` as the page's slider
sends it, alternately into a collision and out of it (so every move changes the
verdict and the report is pushed), and the times are from the call to the page
socket receiving the new pose, and to it receiving the collisions message of that
revision; three set-ups interleaved: no collision watch, the watch checking each
change at once (as before), and the watch checking it once the pages' pose message
is sent (app.server.live_hub.Hub.state_sent, now).

Last, the batched verdicts (``check(..., closest=False)``, what IK answers, the
solutions, the cloud and motions use) beside the full check, on the same poses.
The machine is shared and the figures are noisy: read the ratios, measured side by
side in one run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import pybullet as pb

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.collision import check, check_transforms, collision_model, find_pairs  # noqa: E402
from app.collision.broad import broad_phase  # noqa: E402
from app.engine.model import Assembly  # noqa: E402
from app.engine.pose import pose_batch  # noqa: E402
from app.formats.mjcf import export_mjcf, joint_name  # noqa: E402
from app.formats.urdf import read_urdf  # noqa: E402
from app.formats.urdf_export import urdf_joint_names, write_urdf  # noqa: E402
from tests.formats.references import robots_dir, sample_values  # noqa: E402

ROBOTS = {"Panda, 7 axes (hulls)": "panda_description/urdf/panda.urdf",
          "ANYmal B, 12 joints (primitives)": "anymal_b_simple_description/robots/anymal.urdf"}


def per_pose(fn, n: int, rounds: int = 5) -> float:
    """Seconds of CPU per pose of ``fn`` (which checks ``n`` poses), the best of ``rounds``
    (CPU time: on the shared machine the wall time is mostly other people's work)."""
    best = np.inf
    for _ in range(rounds):
        t = time.process_time()
        fn()
        best = min(best, (time.process_time() - t) / n)
    return best


def moving_values(a: Assembly, q: np.ndarray) -> list[dict[int, float]]:
    """Each pose's value of every moving limb (mimics included), by limb index."""
    out = []
    for qn in q:
        b = a.with_joint_vector(qn)
        out.append({i: lb.value for i, lb in enumerate(b.limbs) if lb.moves})
    return out


def ours(a: Assembly, q: np.ndarray) -> tuple[float, float, float, float, int]:
    check(a, q[:2])  # the model built and cached
    model, T = collision_model(a), pose_batch(a, q)
    single = per_pose(lambda: [check(a, qn) for qn in q], len(q))
    given = per_pose(lambda: [check_transforms(model, Tn) for Tn in T], len(q))
    batched = per_pose(lambda: check(a, q), len(q))
    verdicts = per_pose(lambda: check(a, q, closest=False), len(q))
    return single, given, batched, verdicts, int(check(a, q).colliding.any(axis=1).sum())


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
    hits: list[bool] = []

    def run() -> None:
        hits.clear()
        for v in values:
            for i, x in v.items():
                pb.resetJointState(robot, index[i], x, physicsClientId=client)
            pb.performCollisionDetection(physicsClientId=client)
            hits.append(bool(pb.getContactPoints(robot, robot, physicsClientId=client)))

    t = per_pose(run, len(values))
    pb.disconnect(client)
    return t, sum(hits)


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
    hits: list[bool] = []

    def run() -> None:
        hits.clear()
        for row in qpos:
            data.qpos[:] = row
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            hits.append(data.ncon > 0)

    return per_pose(run, len(values)), sum(hits)


def hot_path(a: Assembly, q: np.ndarray) -> tuple[float, float, float]:
    """Per move: set_values alone, set_values until the watch reports the move's verdict
    (its first report; the closest pair follows once the pose has stayed), the watch's
    verdict check."""
    import threading

    from app.server.collisions import CollisionWatch
    from app.server.state import EditSession

    moves = [dict(zip(a.joint_names, qn.tolist(), strict=True)) for qn in q]
    times = []
    for watching in (False, True):
        session = EditSession(a, file="bench")
        watch = CollisionWatch(session) if watching else None
        reported = threading.Condition()
        checks: dict[int, float] = {}

        def heard(report, reported=reported, checks=checks) -> None:
            with reported:
                checks.setdefault(report.revision, report.seconds)
                reported.notify_all()

        if watch is not None:
            watch.wait(60)
            watch.subscribe(heard)
        t = time.perf_counter()
        for values in moves:
            revision = session.set_values(values).revision
            if watch is not None:  # one move at a time, as a slider sends them
                with reported:
                    reported.wait_for(lambda r=revision, c=checks: r in c, 10)
        times.append((time.perf_counter() - t) / len(moves))
        if watch is not None:
            times.append(float(np.median(list(checks.values()))))
            watch.close()
    return times[0], times[1], times[2]


#: The page's side, run in a process of its own (as a browser is): each text message's
#: arrival time (the machine-wide monotonic clock), type and revision, one JSON line each.
PAGE = """
import asyncio, json, sys, time
from websockets.asyncio.client import connect

async def main():
    async with connect(sys.argv[1], max_size=None, compression=None) as ws:
        print(json.dumps({"type": "ready"}), flush=True)
        async for text in ws:
            t = time.perf_counter()
            if isinstance(text, str):
                m = json.loads(text)
                print(json.dumps({"t": t, "type": m.get("type"),
                                  "revision": m.get("revision", -1)}), flush=True)

asyncio.run(main())
"""


class PageSocket:
    """A page's /api/live socket in a process of its own (so the page's work holds none of
    the server's interpreter): (arrival time, message summary) of each text message."""

    def __init__(self, url: str) -> None:
        self.messages: list[tuple[float, dict]] = []
        self._arrived = threading.Condition()
        self._ready = threading.Event()
        self._child = subprocess.Popen([sys.executable, "-c", PAGE, url],
                                       stdout=subprocess.PIPE, text=True)
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        self._ready.wait(30)

    def _read(self) -> None:
        assert self._child.stdout is not None
        for line in self._child.stdout:
            m = json.loads(line)
            if m["type"] == "ready":
                self._ready.set()
                continue
            with self._arrived:
                self.messages.append((m["t"], m))
                self._arrived.notify_all()

    def first(self, test, timeout: float = 10.0) -> float:
        """The arrival time of the first message ``test(msg)`` accepts (waits for it)."""
        with self._arrived:
            found: list[float] = []

            def seen() -> bool:
                found.extend(t for t, msg in self.messages if test(msg))
                return bool(found)

            if not self._arrived.wait_for(seen, timeout):
                raise TimeoutError("no such message arrived")
            return found[0]

    def clear(self) -> None:
        with self._arrived:
            self.messages.clear()

    def close(self) -> None:
        self._child.terminate()
        self._child.wait(5)
        self._thread.join(2)


def page_path(a: Assembly, q_hit: np.ndarray, q_free: np.ndarray, moves: int,
              watch: bool = True, first: bool = True) -> tuple[list[float], list[float]]:
    """Per move (ms): set_values to the page's pose message, and to its collisions message
    (``watch`` false: the server's collision watch closed first, the pose message alone;
    ``first`` false: the watch checks each change at once, not after the pages' pose
    message is sent, as before Hub.state_sent)."""
    from app.server.run import Builder

    b = Builder(a, port=0).start()
    try:
        page = PageSocket(f"ws://127.0.0.1:{b.port}/api/live")
        b.app.state.collisions.wait(60)
        if not watch:
            b.app.state.collisions.close()
        elif not first:
            b.app.state.collisions.after(None)
        time.sleep(0.5)
        pose_ms: list[float] = []
        report_ms: list[float] = []
        for k in range(moves):
            q = (q_hit if k % 2 == 0 else q_free)[k // 2 % len(q_hit)]
            page.clear()
            t0 = time.perf_counter()
            change = b.session.set_values(dict(zip(a.joint_names, q.tolist(), strict=True)),
                                          origin="bench")
            rev = change.revision
            t_pose = page.first(lambda m, r=rev: m.get("type") in ("state", "pose")
                                and m.get("revision", -1) >= r)
            pose_ms.append(1000 * (t_pose - t0))
            if watch:
                t_rep = page.first(lambda m, r=rev: m.get("type") == "collisions"
                                   and m.get("revision", -1) >= r)
                report_ms.append(1000 * (t_rep - t0))
            time.sleep(0.03)  # a slider's pace, about 30 moves a second
        page.close()
    finally:
        b.stop()
    return pose_ms, report_ms


def verdicts_only(a: Assembly, q: np.ndarray, rounds: int = 3
                  ) -> tuple[float, float, float, int, int]:
    """Per pose (s of CPU, the best of ``rounds`` interleaved): the full batched check, the
    verdicts-only one with the bounding spheres alone, and with the boxes' test too; and
    the coal calls of the last two."""
    for boxes in (False, True):
        r = check(a, q, closest=False, boxes=boxes)
        assert np.array_equal(r.colliding, check(a, q).colliding)
    model = collision_model(a)
    T = pose_batch(a, q)
    calls = [int((broad_phase(model, T, 0.0, boxes, tight=False)[0] <= 0).sum())
             for boxes in (False, True)]
    best = [np.inf, np.inf, np.inf]
    runs = (lambda: check(a, q), lambda: check(a, q, closest=False, boxes=False),
            lambda: check(a, q, closest=False, boxes=True))
    for _ in range(rounds):
        for k, fn in enumerate(runs):
            t = time.process_time()
            fn()
            best[k] = min(best[k], (time.process_time() - t) / len(q))
    return best[0], best[1], best[2], calls[0], calls[1]


def median_p95(ms: list[float]) -> str:
    s = sorted(ms)
    return f"{statistics.median(s):.1f} / {s[min(len(s) - 1, int(0.95 * len(s)))]:.1f}"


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
            single, given, batched, verdicts, n_ours = ours(a, q)
            t_pb, n_pb = bullet(a, values, Path(tmp))
            t_mj, n_mj = mj(a, values, Path(tmp))
        rows.append((label, len(m.geometries), len(m.pairs), single, given, batched, verdicts,
                     t_pb, t_mj, (n_ours, n_pb, n_mj)))
    print(f"{args.poses} random poses each; CPU microseconds per pose, the best of 5 runs. What "
          "each computes: ours single / given transforms / batched: the verdicts and the "
          "exact closest pair's signed distance (the depth when colliding); ours verdicts "
          "(closest=False): the colliding pairs only (coal's boolean collide, no depth, no "
          "distance); pybullet: contact points (verdict and depth of touching pairs); "
          "MuJoCo mj_collision: contacts (verdict and depth of touching pairs), no "
          "distance for separated pairs\n")
    print("| robot | geoms | pairs | ours single | ours, given transforms | ours batched | "
          "ours batched, verdicts | pybullet | MuJoCo | batched / pybullet | "
          "batched / MuJoCo | verdicts / MuJoCo | poses colliding (ours, pybullet, MuJoCo) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for label, g, k, s, t, b, v, p, j, hits in rows:
        print(f"| {label} | {g} | {k} | {s * 1e6:.0f} | {t * 1e6:.0f} | {b * 1e6:.0f} | "
              f"{v * 1e6:.0f} | {p * 1e6:.0f} | {j * 1e6:.0f} | {b / p:.2f} | {b / j:.2f} | "
              f"{v / j:.2f} | {hits} |")


    a = read_urdf(robots_dir() / ROBOTS_HOT).assembly
    a = a.with_allowed_collisions([p.pair for p in find_pairs(a, 300)])
    q = sample_values(a, min(args.poses, 100), 1)
    alone, watched, worker = hot_path(a, q)
    print(f"\nSlider moves on the Panda (hulls), {len(q)} moves, milliseconds per move:\n")
    print("| set_values alone | set_values + collision watch (move to its verdict) | "
          "the watch's verdict check alone (median) |")
    print("|---:|---:|---:|")
    print(f"| {alone * 1e3:.2f} | {watched * 1e3:.2f} | {worker * 1e3:.2f} |")

    q = sample_values(a, 400, 2)
    hit = check(a, q, closest=False).colliding.any(axis=1)
    q_hit, q_free = q[hit], q[~hit]
    moves = min(args.poses, 40)
    runs: dict[str, tuple[list[float], list[float]]] = {}
    for _ in range(2):  # the three set-ups interleaved, twice
        for name, watch, first in (("bare", False, True), ("at once", True, False),
                                   ("pose first", True, True)):
            pose, report = page_path(a, q_hit, q_free, moves, watch=watch, first=first)
            runs.setdefault(name, ([], []))
            runs[name][0].extend(pose)
            runs[name][1].extend(report)
    print(f"\nSlider moves on the Panda reaching a page (the real server, viser running), "
          f"{2 * moves} moves per set-up (two interleaved runs of {moves}) alternately into "
          f"and out of a collision ({len(q_hit)} colliding poses of 400 drawn), "
          "milliseconds from set_values, median / p95 (goal: under 20); load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs:\n")
    print("| set-up | pose message | collisions message |")
    print("|---|---:|---:|")
    for name, label in (("bare", "no collision watch"),
                        ("at once", "watch checking at once (before)"),
                        ("pose first", "watch checking once the pose is sent (now)")):
        pose, report = runs[name]
        print(f"| {label} | {median_p95(pose)} | {median_p95(report) if report else '-'} |")

    print(f"\nBatched verdicts only (closest=False) beside the full check, {args.poses} "
          "poses, CPU microseconds per pose (the best of 3 interleaved runs), and the "
          "geometry pairs reaching coal:\n")
    print("| robot | full check | verdicts, spheres | verdicts, spheres + boxes | "
          "pairs the broad phase leaves (spheres, + boxes) | full / verdicts+boxes | "
          "spheres / + boxes |")
    print("|---|---:|---:|---:|---|---:|---:|")
    for label, rel in ROBOTS.items():
        r = read_urdf(robots_dir() / rel).assembly
        r = r.with_allowed_collisions([p.pair for p in find_pairs(r, 300)])
        qq = sample_values(r, args.poses, 0)
        full, spheres, boxes, n_s, n_b = verdicts_only(r, qq)
        print(f"| {label} | {full * 1e6:.0f} | {spheres * 1e6:.0f} | {boxes * 1e6:.0f} | "
              f"{n_s}, {n_b} | {full / boxes:.2f} | {spheres / boxes:.2f} |")


ROBOTS_HOT = "panda_description/urdf/panda.urdf"

if __name__ == "__main__":
    main()
