"""Inverse dynamics speed: our RNEA (compiled and numpy) beside pinocchio and MuJoCo.

    .venv/bin/python -m bench.dynamics            # UR5 and Panda, 10,000 and 100,000 samples
    .venv/bin/python -m bench.dynamics --quick    # fewer repeats, 10,000 samples only
    .venv/bin/python -m bench.dynamics --per-call # only the one-call rows, 3 rounds

Robots: example-robot-data's UR5 (6 joints) and Franka Panda (7 joints and a
finger pair, one a mimic: 8 free joints), read by our URDF import. Before timing,
our torques are checked against pinocchio's (``pin.rnea`` on the original file)
and MuJoCo's (``mj_inverse`` on our MJCF export, constraints off) to 1e-9.

Rows: one call (one sample) and a batch of n samples (time per sample):

- ours compiled: app.dynamics.compiled.InverseDynamics (one sample, checked
  once, as pinocchio's model/data), app.dynamics.compiled.rnea on the robot's
  tree (numba; a batch runs in parallel over the machine's cores); "per call
  (assembly)" adds app.dynamics.torques.joint_torques' look-ups;
- ours numpy: app.dynamics.reference.rnea (vectorised over samples);
- pinocchio: ``pin.rnea`` in a Python loop, and ``pin.rneaInParallel`` (its own
  batched call, a ModelPool, as many threads as cores);
- MuJoCo: ``mj_inverse`` in a Python loop (it has no batched inverse).

Each row gives the wall time and the CPU time (all threads) per sample, and each
over pinocchio's per-call ``pin.rnea``; InverseDynamics and ``pin.rnea`` are timed
in alternating rounds of 1,000 calls (the shortest round of each), the line under
each table gives their ratio. The machine is shared and small (2 cores):
figures are noisy, ratios measured side by side in one run are what to read, and
on a crowded machine the CPU column is the steadier one.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from app.dynamics import compiled, reference
from app.dynamics.torques import joint_torques
from app.dynamics.tree import tree_of
from app.engine.model import Assembly
from app.formats.urdf import read_urdf

ROBOTS = {"UR5": "ur_description/urdf/ur5_robot.urdf",
          "Panda": "panda_description/urdf/panda.urdf"}


def best(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Shortest wall time and shortest CPU time (all threads) of ``repeat`` runs of
    ``fn`` (seconds): on a crowded machine the CPU time is the steadier figure."""
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(wall), min(cpu)


def side_by_side(fns: dict[str, Callable[[], object]], k: int, rounds: int
                 ) -> dict[str, tuple[float, float]]:
    """Per-call wall and CPU time (seconds) of each of ``fns``: ``rounds`` rounds of
    ``k`` calls of each in turn, the shortest round of each kept. Alternating short
    runs puts every function under the same load (this machine is shared): their
    ratio is steadier than that of runs one after the other."""
    wall = {label: float("inf") for label in fns}
    cpu = dict(wall)
    for _ in range(rounds):
        for label, fn in fns.items():
            t, c = time.perf_counter(), time.process_time()
            for _ in range(k):
                fn()
            wall[label] = min(wall[label], time.perf_counter() - t)
            cpu[label] = min(cpu[label], time.process_time() - c)
    return {label: (wall[label] / k, cpu[label] / k) for label in fns}


def robots_dir():
    import importlib.metadata
    from pathlib import Path

    files = importlib.metadata.files("example-robot-data")
    panda = next(f for f in files if str(f).endswith("panda_description/urdf/panda.urdf"))
    return Path(panda.locate()).parents[2]


class Pinocchio:
    """pinocchio's model of the original file, fed our joint vectors."""

    def __init__(self, path, assembly: Assembly) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        tree = tree_of(assembly)
        self.tree = tree
        ids = [self.model.getJointId(assembly.limbs[i].joint_name) for i in tree.limb]
        self.iq = [self.model.joints[j].idx_q for j in ids]
        self.iv = [self.model.joints[j].idx_v for j in ids]
        assert all(self.model.joints[j].nq == 1 for j in ids), "continuous joints: not here"
        self.E = tree.selection()

    def convert(self, q, qd, qdd):
        """Our (n, J) -> pinocchio's (n, nq), (n, nv), (n, nv)."""
        t = self.tree
        n = len(q)
        Q = np.tile(self.pin.neutral(self.model), (n, 1))
        V, A = np.zeros((n, self.model.nv)), np.zeros((n, self.model.nv))
        Q[:, self.iq] = q[:, t.source] * t.gain + t.offset
        V[:, self.iv], A[:, self.iv] = qd @ self.E.T, qdd @ self.E.T
        return Q, V, A

    def torques(self, Q, V, A):
        return np.array([self.pin.rnea(self.model, self.data, Q[s], V[s], A[s])
                         for s in range(len(Q))])[:, self.iv] @ self.E


class Mujoco:
    """MuJoCo's model of our MJCF export (no mesh files: the masses are explicit)."""

    def __init__(self, assembly: Assembly) -> None:
        import mujoco

        from app.engine.model import Shape
        from app.formats.mjcf import joint_name, mjcf_string

        bare = assembly.with_shapes({k: Shape.create(k, s.points, s.lines, s.color, (),
                                                     inertial=s.inertial)
                                     for k, s in assembly.shapes.items()})
        text, _ = mjcf_string(bare)
        self.mj = mujoco
        self.m = mujoco.MjModel.from_xml_string(text)
        self.m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.d = mujoco.MjData(self.m)
        t = tree_of(assembly)
        self.tree, self.E = t, t.selection()
        ids = [mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, joint_name(assembly, int(i)))
               for i in t.limb]
        self.qa, self.va = self.m.jnt_qposadr[ids], self.m.jnt_dofadr[ids]

    def convert(self, q, qd, qdd):
        t = self.tree
        return q[:, t.source] * t.gain + t.offset, qd @ self.E.T, qdd @ self.E.T

    def torques(self, Q, V, A):
        out = np.empty((len(Q), len(self.va)))
        d, m, inverse = self.d, self.m, self.mj.mj_inverse
        for s in range(len(Q)):
            d.qpos[self.qa], d.qvel[self.va], d.qacc[self.va] = Q[s], V[s], A[s]
            inverse(m, d)
            out[s] = d.qfrc_inverse[self.va]
        return out @ self.E


def samples(assembly: Assembly, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lim = assembly.joint_limits()
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    J = len(lo)
    return rng.uniform(lo, hi, (n, J)), rng.uniform(-2, 2, (n, J)), rng.uniform(-5, 5, (n, J))


def bench_robot(name: str, path, sizes: list[int], repeat: int, *, per_call_only: bool = False
                ) -> list[tuple[str, float, float]]:
    a = read_urdf(path).assembly
    tree = tree_of(a)
    pn, mj = Pinocchio(path, a), Mujoco(a)
    q, qd, qdd = samples(a, 50)
    ours = compiled.rnea(tree, q, qd, qdd, a.gravity)
    err_pin = np.abs(ours - pn.torques(*pn.convert(q, qd, qdd))).max()
    err_mj = np.abs(ours - mj.torques(*mj.convert(q, qd, qdd))).max()
    err_np = np.abs(ours - reference.rnea(tree, q, qd, qdd, a.gravity)).max()
    assert max(err_pin, err_mj, err_np) < 1e-9, (err_pin, err_mj, err_np)
    print(f"\n{name}: {len(a.joint_names)} free joints, {len(a.limbs)} limbs; largest "
          f"difference from pinocchio {err_pin:.1e}, MuJoCo {err_mj:.1e}, numpy {err_np:.1e} "
          "(N m or N)")
    g = a.gravity
    one = [x[:1].copy() for x in (q, qd, qdd)]
    Q1, V1, A1 = (x[0] for x in pn.convert(*one))
    M1 = [x[:1] for x in mj.convert(*one)]
    calls = 2000 * repeat
    rows: list[tuple[str, float, float]] = []

    def add(label: str, fn: Callable[[], object], k: int, repeat: int) -> None:
        wall, cpu = best(fn, repeat)
        rows.append((label, wall / k, cpu / k))

    def per_call(label: str, fn: Callable[[], object], k: int = calls) -> None:
        add(label, lambda: [fn() for _ in range(k)], k, 3)

    solver = compiled.InverseDynamics(tree, g)
    q1, qd1, qdd1 = (x[0].copy() for x in one)
    paired = side_by_side({
        "ours compiled, per call (InverseDynamics)": lambda: solver(q1, qd1, qdd1),
        "pinocchio pin.rnea, per call": lambda: pn.pin.rnea(pn.model, pn.data, Q1, V1, A1)},
        1000, 10 * repeat)
    rows += [(label, wall, cpu) for label, (wall, cpu) in paired.items()]
    if per_call_only:
        return rows
    per_call("ours compiled, per call (tree)", lambda: compiled.rnea(tree, *one, g))
    per_call("ours compiled, per call (assembly)",
             lambda: joint_torques(a, one[0], one[1], one[2]))
    per_call("ours numpy, per call", lambda: reference.rnea(tree, *one, g), 200)
    per_call("MuJoCo mj_inverse, per call", lambda: mj.torques(*M1))
    pool = pn.pin.ModelPool(pn.model, os.cpu_count() or 1)
    for n in sizes:
        q, qd, qdd = samples(a, n, seed=n)
        Q, V, A = pn.convert(q, qd, qdd)
        Qt, Vt, At = (np.asfortranarray(x.T) for x in (Q, V, A))
        MQ = mj.convert(q, qd, qdd)
        add(f"ours compiled, batch of {n:,}",
            lambda q=q, qd=qd, qdd=qdd: compiled.rnea(tree, q, qd, qdd, g), n, repeat)
        if n <= 10_000:
            add(f"ours numpy, batch of {n:,}",
                lambda q=q, qd=qd, qdd=qdd: reference.rnea(tree, q, qd, qdd, g), n, 1)
        add(f"pinocchio pin.rnea loop, {n:,}",
            lambda Q=Q, V=V, A=A: [pn.pin.rnea(pn.model, pn.data, Q[s], V[s], A[s])
                                   for s in range(len(Q))], n, 1)
        tau = np.zeros((pn.model.nv, n), order="F")
        add(f"pinocchio rneaInParallel({os.cpu_count()}), {n:,}",
            lambda Qt=Qt, Vt=Vt, At=At, tau=tau: pn.pin.rneaInParallel(
                os.cpu_count() or 1, pool, Qt, Vt, At, tau), n, repeat)
        add(f"MuJoCo mj_inverse loop, {n:,}", lambda MQ=MQ: mj.torques(*MQ), n, 1)
    return rows


def table(rows: list[tuple[str, float, float]]) -> None:
    ref = next(r for r in rows if r[0] == "pinocchio pin.rnea, per call")
    print(f"{'':40s} {'wall µs':>9s} {'÷ pin':>7s} {'CPU µs':>9s} {'÷ pin':>7s}  per sample")
    for label, wall, cpu in rows:
        print(f"{label:40s} {wall * 1e6:9.2f} {wall / ref[1]:7.2f} {cpu * 1e6:9.2f} "
              f"{cpu / ref[2]:7.2f}")
    ours = next(r for r in rows if r[0] == "ours compiled, per call (InverseDynamics)")
    print(f"per call, InverseDynamics ÷ pin.rnea: {ours[1] / ref[1]:.2f} wall, "
          f"{ours[2] / ref[2]:.2f} CPU (goal: within 2)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--per-call", action="store_true",
                        help="only one call's rows (InverseDynamics beside pin.rnea), 3 rounds")
    parser.add_argument("--sizing", action="store_true",
                        help="only the load report and the motor suggestion of the Panda's move")
    args = parser.parse_args()
    if args.sizing:
        sizing_report(3)
        return
    sizes = [10_000] if args.quick else [10_000, 100_000]
    repeat = 1 if args.quick else 3
    t = time.perf_counter()
    a = read_urdf(robots_dir() / ROBOTS["UR5"]).assembly
    compiled.rnea(tree_of(a), *samples(a, 100))  # compile, or load from numba's cache
    print(f"compile (or cache load) of the kernels: {time.perf_counter() - t:.1f} s")
    print(f"cores: {os.cpu_count()}; the machine is shared: figures are noisy")
    if args.per_call:
        for round_ in range(3):
            for name, path in ROBOTS.items():
                print(f"\nround {round_ + 1}:", end="")
                table(bench_robot(name, robots_dir() / path, sizes, 3, per_call_only=True))
        return
    for name, path in ROBOTS.items():
        table(bench_robot(name, robots_dir() / path, sizes, repeat))
    sizing_report(repeat)


def sizing_report(repeat: int) -> None:
    """The load report (app.motion.loads) of a 1 kHz joint move of about 5 s on the Panda:
    its torques, mass-matrix diagonal and motor figures at every sample."""
    from app.motion.coordinated import plan_joint_move
    from app.motion.loads import motion_loads

    a = read_urdf(robots_dir() / ROBOTS["Panda"]).assembly
    J = len(a.joint_names)
    lim = a.joint_limits()
    q0 = a.joint_values()
    q1 = np.clip(q0 + np.r_[1.0, 0.8, -0.9, -1.2, 1.1, 1.0, -0.9, np.zeros(J - 7)],
                 lim[:, 0], lim[:, 1])
    plan = plan_joint_move(a.joint_names, q0, q1, np.tile([0.3, 0.6, 6.0], (J, 1)),
                           profile="scurve", dt=0.001)
    motion_loads(a, plan)
    wall, cpu = best(lambda: motion_loads(a, plan), max(3, repeat))
    print(f"\nload report of a {plan.duration:.2f} s, {len(plan.times):,}-sample (1 kHz) move on "
          f"the Panda: {wall * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU (goal: under 100 ms)")
    from app.engine.motor_library import motor_library
    from app.motion.suggest import STANDARD_RATIOS, suggest_motors

    pairs = len(motor_library()) * len(STANDARD_RATIOS)
    for label, add in (("suggestion", False), ("suggestion with the motors' masses", True)):
        s = suggest_motors(a, plan, add_motor_mass=add)
        wall, cpu = best(lambda add=add: suggest_motors(a, plan, add_motor_mass=add), repeat)
        print(f"{label} ({J} joints x {pairs} motor-ratio pairs, {s.rounds} rounds): "
              f"{wall * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU ({wall / s.rounds * 1e3:.1f} ms "
              "a round)")


if __name__ == "__main__":
    main()
