"""Reach maps (app.kinematics.reach, reach_run): voxels a second, beside the
Robotics Toolbox's ik_LM per target and a plain FK-sampling map, in one run.

    .venv/bin/python -m bench.reach            # the tables below (5 minutes, shared machine)
    .venv/bin/python -m bench.reach --quick    # smaller boxes, no Dask table

Arms: the Puma 560 (robots/puma560.chain.json, 6 axes) and the Franka Panda
(robots/panda.chain.json, 7 axes). Tables:

1. maps at 5 cm: the whole position-only map of each arm (the goal: the
   7-axis arm's under 60 s), and a 50-orientation map of a box of voxels in
   front of it; voxels a second and the time per voxel;
2. the toolbox's ik_LM (C++, Levenberg-Marquardt, its default 30 iterations
   and 100 searches, joint limits on) on voxel centres of the same grid, one
   target at a time: position only (mask) and full poses of the same
   orientations; its time per target, and our time per voxel over it (the goal:
   at most 0.1 for a position map);
3. a plain FK-sampling map of the same grid: random joint values within limits,
   posed in batches, binned into voxels: the voxels it hits of those our map
   reaches, and its time; of the voxels it hits that our map does not claim,
   those whose centre IK reaches with 100 restarts are our map's misses (the
   rest have a sample inside but not their centre reachable): our recall;
4. time against voxel count: the same box at 5 cm and at 2.5 cm (8 times the voxels);
5. time against Dask workers on this machine (distributed.LocalCluster, one
   thread each): the same map, 1 and 2 workers, beside in-process.

Every figure is of one run on a shared, small machine (2 cores used by other
jobs too): the ratios measured side by side mean more than the times.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from app.engine.files import ROBOTS_DIR
from app.kinematics.chain import load_chain
from app.kinematics.ik import random_q, solve_ik_batch
from app.kinematics.jacobian import kinematics
from app.kinematics.reach import make_grid, map_voxels, reach_sphere, sphere_orientations
from app.kinematics.reach_run import MapJob, load_map, run_map
from bench.kinematics import toolbox_model

ARMS = {"puma560 (6 axes)": "puma560.chain.json", "panda (7 axes)": "panda.chain.json"}


def table(title: str, header: list[str], rows: list[list]) -> None:
    print(f"\n{title}")
    cells = [header] + [[c if isinstance(c, str) else f"{c:.4g}" for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    for k, r in enumerate(cells):
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            print("  ".join("-" * w for w in widths))


def box_around(centre: np.ndarray, half: float) -> tuple[float, ...]:
    """A cube of half-edge ``half`` (m) about ``centre``."""
    return (*(centre - half), *(centre + half))


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def toolbox_per_target(chain, centres: np.ndarray, R: np.ndarray | None) -> tuple[float, float]:
    """The toolbox's ik_LM, one target at a time: seconds per target, and the share solved."""
    robot = toolbox_model("ets", chain).ets()
    np.random.seed(0)
    solved, t = 0, time.perf_counter()
    for i, c in enumerate(centres):
        T = np.eye(4)
        T[:3, 3] = c
        if R is None:
            sol = robot.ik_LM(T, mask=[1, 1, 1, 0, 0, 0], joint_limits=True)
        else:
            T[:3, :3] = R[i % len(R)]
            sol = robot.ik_LM(T, joint_limits=True)
        solved += bool(sol.success)
    return (time.perf_counter() - t) / len(centres), solved / len(centres)


def fk_sampling(kin, grid, samples: int) -> tuple[np.ndarray, float]:
    """Voxels (bool over the grid) hit by ``samples`` random configurations, and the time."""
    t = time.perf_counter()
    hit = np.zeros(grid.shape, dtype=bool)
    rng = np.random.default_rng(0)
    for start in range(0, samples, 100_000):
        q = random_q(kin, min(100_000, samples - start), rng)
        p = kin.forward(q, check=False)[:, 0, :3, 3]
        cell = np.round((p - grid.origin) / grid.voxel).astype(np.int64)
        ok = np.all((cell >= 0) & (cell < grid.shape), axis=1)
        hit[tuple(cell[ok].T)] = True
    return hit, time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller boxes, no Dask table")
    parser.add_argument("--targets", type=int, default=60, help="toolbox targets per kind")
    args = parser.parse_args()
    half = 0.1 if args.quick else 0.15
    R50 = sphere_orientations(50)
    maps, peers, sampling = [], [], []
    work = Path(tempfile.mkdtemp(prefix="bench-reach-"))
    for label, file in ARMS.items():
        chain = load_chain(ROBOTS_DIR / file)
        kin = kinematics(chain)
        sphere = reach_sphere(kin)
        warm = make_grid(0.2, sphere.centre - 0.2, sphere.centre + 0.2)
        map_voxels(kin, warm, warm.coordinates()[:4], R50[:2])  # compile before timing
        map_voxels(kin, warm, warm.coordinates()[:4])
        job = MapJob(chain, voxel=0.05)
        pos, t_pos = timed(lambda job=job, file=file: run_map(job, work / f"{file}.npz"))
        maps.append([label, "position, whole map", len(pos.index), t_pos,
                     len(pos.index) / t_pos, 1e3 * t_pos / len(pos.index),
                     float(pos.reached.mean())])
        # the orientation map: a box about the voxel of best manipulability
        box = box_around(pos.centers[np.argmax(pos.manipulability)], half)
        grid = make_grid(0.05, box[:3], box[3:])
        coords = grid.coordinates()
        vm, t_ori = timed(lambda kin=kin, grid=grid, coords=coords: map_voxels(
            kin, grid, coords, R50))
        maps.append([label, f"50 orientations, {grid.size}-voxel box", grid.size, t_ori,
                     grid.size / t_ori, 1e3 * t_ori / grid.size, float(vm.index.mean())])
        # the toolbox on voxels of the same maps: within reach (position), the box (poses)
        rng = np.random.default_rng(1)
        some = pos.centers[rng.choice(len(pos.index), args.targets, replace=False)]
        tb_pos, ok_pos = toolbox_per_target(chain, some, None)
        some = grid.centres(coords[rng.choice(grid.size, args.targets, replace=True)])
        tb_ori, ok_ori = toolbox_per_target(chain, some, R50[rng.permutation(50)])
        ours_pos = t_pos / len(pos.index)
        ours_ori = t_ori / grid.size / 50
        peers.append([label, 1e3 * tb_pos, ok_pos, float(pos.reached.mean()), 1e3 * ours_pos,
                      ours_pos / tb_pos, 1e3 * tb_ori, ok_ori, float(vm.index.mean()),
                      1e3 * ours_ori, ours_ori / tb_ori])
        full = job.grid
        samples = 2_000_000 if not args.quick else 300_000
        hit, t_fk = fk_sampling(kin, full, samples)
        ours = np.zeros(full.shape, dtype=bool)
        ours[tuple(job.coords[pos.reached].T)] = True
        # of the voxels sampling hits and we do not, how many centres IK reaches with
        # 100 restarts (our map's misses), against how many we reach (its recall)
        extra = np.argwhere(hit & ~ours)
        check = solve_ik_batch(kin, full.centres(extra), restarts=100).success
        sampling.append([label, samples, t_fk, int(hit.sum()), int(ours.sum()),
                         float((hit & ours).sum() / ours.sum()), len(extra), int(check.sum()),
                         float(ours.sum() / (ours.sum() + check.sum())), t_pos])
    table("1. maps at 5 cm", ["arm", "map", "voxels", "s", "voxels/s", "ms/voxel",
                              "mean index"], maps)
    table("2. the toolbox's ik_LM per target beside our time per voxel (ms); position: "
          "voxels within reach, poses: the box's voxels and orientations",
          ["arm", "rtb pos ms", "rtb solved", "we reach", "ours ms/voxel", "ours/rtb",
           "rtb pose ms", "rtb solved", "we reach", "ours ms/(voxel·orient.)", "ours/rtb"],
          peers)
    table("3. FK sampling on the same grid (whole 5 cm map)",
          ["arm", "samples", "FK s", "voxels hit", "voxels we reach", "share of ours hit",
           "hit, not ours", "of which IK reaches", "our recall", "our map s"], sampling)

    chain = load_chain(ROBOTS_DIR / "panda.chain.json")
    panda = load_map(work / "panda.chain.json.npz")
    middle = panda.centers[np.argmax(panda.manipulability)]
    box = box_around(middle, 0.3 if not args.quick else 0.2)
    growth = []
    for voxel in (0.05, 0.025):
        job = MapJob(chain, voxel=voxel, bounds=box)
        m, t = timed(lambda job=job, voxel=voxel: run_map(job, work / f"grow-{voxel}.npz"))
        growth.append([f"{voxel * 100:g} cm", len(m.index), t, len(m.index) / t])
    growth[1].append(growth[1][2] / growth[0][2])
    growth[0].append(1.0)
    table("4. time against voxel count (panda, position only, one box)",
          ["voxel", "voxels", "s", "voxels/s", "time ratio"], growth)
    if args.quick:
        return
    from distributed import LocalCluster

    big = box_around(middle, 0.5)
    job = MapJob(chain, voxel=0.05, bounds=big, chunk=512)
    _, t_here = timed(lambda: run_map(job, work / "here.npz"))
    rows = [["in process (numba threads)", t_here, 1.0]]
    for n in (1, 2):
        with LocalCluster(n_workers=n, threads_per_worker=1, host="127.0.0.1",
                          dashboard_address=None) as cluster:
            warm = MapJob(chain, voxel=0.2, bounds=box_around(middle, 0.3), chunk=8)
            run_map(warm, work / f"warm-{n}.npz", scheduler=cluster.scheduler_address)
            again = MapJob(chain, voxel=0.05, bounds=big, chunk=512)
            _, t = timed(lambda again=again, n=n, cluster=cluster: run_map(
                again, work / f"dask-{n}.npz", scheduler=cluster.scheduler_address))
            same = (work / f"dask-{n}.npz").read_bytes() == (work / "here.npz").read_bytes()
            rows.append([f"dask, {n} worker{'s' * (n > 1)}{'' if same else ' (DIFFERS)'}", t,
                         t / t_here])
    table(f"5. time against Dask workers (panda, position only, {len(job.coords)} voxels; "
          "workers warmed up first)", ["scheduler", "s", "time / in process"], rows)


if __name__ == "__main__":
    main()
