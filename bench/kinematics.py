"""Kinematics speed and IK success: ours beside the Robotics Toolbox, Pinocchio and IKPy.

    .venv/bin/pip install -e '.[bench]'            # roboticstoolbox-python, pin, ikpy
    .venv/bin/python -m bench.kinematics            # 200 IK targets per arm
    .venv/bin/python -m bench.kinematics --quick    # 40 targets, fewer FK configurations
    .venv/bin/python -m bench.kinematics --closed-form   # only the closed form's tables
    .venv/bin/python -m bench.kinematics --quick --no-cold --drag-steps 0   # shortest

Ours is the compiled engine (app.kinematics.compiled, numba) unless a row says
"numpy" (the vectorised reference, app.kinematics.ik's numpy engine). First, the
compile time: the kernels compiled from nothing in a fresh process with an
empty numba cache (``--no-cold`` skips it), and loaded from the cache in this
one. At the end, a table of the goals of issue 10, each with our figure, the
peers' and whether it is met; the dragged handle's latency (handle pose to
published joints, the real builder on the Puma, bench/ik_drag.py) is measured
with ``--drag-steps`` steps (0 skips it).

Three arms: the Puma 560 (robots/puma560.chain.json, standard D-H), the
seven-axis Franka Panda (robots/panda.chain.json, modified D-H) and the
library's seven-axis robots/arm7.json (parts and hinges; its path to the
gripper tip written as a chain). Every peer is given the same arm: the
toolbox's own D-H models (Puma560, Panda without its gripper; for arm7 an ETS
of our chain), and Pinocchio and IKPy models built from our compiled chain;
before timing, each peer's forward kinematics is checked against ours (1e-9).

Printed per arm: forward kinematics per call (µs) and batched (configurations a
second; the peers without a batch call are looped), the Jacobian per call, and
inverse kinematics over random reachable targets within limits (random q, posed
by our FK): the share solved and the median time per solve. Every answer of
every solver is checked the same strict way, by our FK: position within
TOL.ik_position, orientation within TOL.ik_orientation, and every joint within
its limits; a peer's own success flag is never used. A missing package is
reported and its rows left out.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np

from app.engine.files import ROBOTS_DIR
from app.engine.model import Assembly
from app.engine.rotations import rotation_angle
from app.engine.tolerances import TOL
from app.engine.transforms import elementary
from app.formats import load_assembly
from app.kinematics import compiled
from app.kinematics.chain import Chain, assembly_to_chain, load_chain
from app.kinematics.ik import random_q, solve_ik, solve_ik_batch
from app.kinematics.jacobian import jacobian, kinematics
from bench.pose import best

Solver = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: The book's successive approximation is slow: it (and the numpy engine) gets the
#: first APPROX_TARGETS targets (--quick: 10).
APPROX_TARGETS = 40
APPROX_LABEL = "ours approx (book 9.4, 4 restarts; the first targets)"
NUMPY_LABEL = "ours LM, numpy reference (the first targets)"
OURS_LABEL = "ours LM (compiled)"
RTB_STRICT = "rtb ik_LM (tol 1e-14)"
#: Passes of each single-solve solver over the targets (a target's time is its best).
PASSES = 3
#: Targets of the batched solve, per arm (--quick: a fifth).
BATCH_TARGETS = 5000


def per_call(fn: Callable[[np.ndarray], object], qs: np.ndarray) -> float:
    """Seconds per call, best of 5 passes over qs."""
    return best(lambda: [fn(q) for q in qs], 5) / len(qs)


def check(chain: Chain, q: np.ndarray, target: np.ndarray) -> bool:
    """The one strict verdict for every solver: our FK, our tolerances, the limits."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (chain.dof,) or not np.all(np.isfinite(q)):
        return False
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
        return False
    T = chain.forward(q)
    return bool(
        np.linalg.norm(T[:3, 3] - target[:3, 3]) <= TOL.ik_position
        and rotation_angle(T[:3, :3].T @ target[:3, :3]) <= TOL.ik_orientation
    )


# -- the peers -------------------------------------------------------------------------
class Peer:
    name = ""

    def fk(self, q: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def fk_batch(self, qs: np.ndarray) -> object:
        return [self.fk(q) for q in qs]

    jac: Callable[[np.ndarray], np.ndarray] | None = None
    solvers: dict[str, Solver]


class Ours(Peer):
    """The compiled engine: FK and Jacobian one configuration a call
    (app.kinematics.compiled.Single), batches and IK through app.kinematics.ik."""

    name = "ours (compiled)"

    def __init__(self, chain: Chain, assembly: Assembly | None = None) -> None:
        self.chain = chain
        kin = kinematics(chain)
        prog = compiled.program(kin)
        one = compiled.Single(prog)
        self.fk = one.forward
        self.fk_batch = lambda Q: compiled.forward(prog, Q)
        self.jac = one.jacobian
        self.solvers = {
            OURS_LABEL: lambda T, q0: solve_ik(kin, T, seed=q0).q,
            NUMPY_LABEL: lambda T, q0: solve_ik(kin, T, seed=q0, engine="numpy").q,
            APPROX_LABEL: lambda T, q0: (
                solve_ik(kin, T, seed=q0, method="approx", restarts=4).q
            ),
        }
        if assembly is not None:  # the same arm as an assembly (its tool's path as a chain)
            whole = kinematics(assembly)
            self.solvers["ours LM on the assembly (compiled)"] = lambda T, q0: (
                solve_ik(whole, T, seed=q0).q
            )


class OursNumpy(Peer):
    """The numpy reference: app.kinematics.chain.forward and jacobian."""

    name = "ours (numpy reference)"

    def __init__(self, chain: Chain) -> None:
        self.fk = chain.forward
        self.fk_batch = chain.forward
        self.jac = lambda q: jacobian(chain, q)
        self.solvers = {}


class Toolbox(Peer):
    name = "roboticstoolbox"

    def __init__(self, robot) -> None:
        import roboticstoolbox as rtb

        self.rtb = rtb
        self.ets = robot.ets()
        self.fk = self.ets.eval
        self.fk_batch = self.ets.fkine
        self.jac = self.ets.jacob0
        self.solvers = {
            "rtb ik_LM (tol 1e-6)": lambda T, q0: self.ets.ik_LM(T, q0=q0).q,
            RTB_STRICT: lambda T, q0: self.ets.ik_LM(T, q0=q0, tol=1e-14).q,
        }


class Pinocchio(Peer):
    """Built joint by joint from our compiled chain (its F's as joint placements)."""

    name = "pinocchio"

    def __init__(self, chain: Chain) -> None:
        import pinocchio as pin

        self.pin = pin
        model = pin.Model()
        parent = 0
        joint_models = {
            (0, False): pin.JointModelRX,
            (1, False): pin.JointModelRY,
            (2, False): pin.JointModelRZ,
            (0, True): pin.JointModelPX,
            (1, True): pin.JointModelPY,
            (2, True): pin.JointModelPZ,
        }
        for j in range(chain.dof):
            kind = ("t" if chain.prismatic[j] else "r") + "xyz"[chain.axis[j]]
            F = chain.constants[j] @ elementary(kind, chain.offset[j])  # the offset, fixed
            parent = model.addJoint(
                parent,
                joint_models[int(chain.axis[j]), bool(chain.prismatic[j])](),
                pin.SE3(F[:3, :3], F[:3, 3]),
                f"j{j + 1}",
            )
        tool = chain.constants[-1]
        self.frame = model.addFrame(
            pin.Frame("tool", parent, pin.SE3(tool[:3, :3], tool[:3, 3]), pin.FrameType.OP_FRAME)
        )
        model.lowerPositionLimit = chain.limits[:, 0].copy()
        model.upperPositionLimit = chain.limits[:, 1].copy()
        self.model, self.data = model, model.createData()
        self.solvers = {"pinocchio CLIK (docs example)": self.clik}

    def fk(self, q: np.ndarray) -> np.ndarray:
        self.pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame].homogeneous

    def jac(self, q: np.ndarray) -> np.ndarray:
        return self.pin.computeFrameJacobian(
            self.model, self.data, q, self.frame, self.pin.LOCAL_WORLD_ALIGNED
        )

    def clik(self, T: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """Pinocchio's documented inverse-kinematics example (damped pseudo-inverse
        on the log6 error, step 0.1, 1000 iterations), with eps tightened to 1e-10."""
        pin = self.pin
        goal = pin.SE3(T[:3, :3], T[:3, 3])
        q = q0.copy()
        for _ in range(1000):
            pin.framesForwardKinematics(self.model, self.data, q)
            iMd = self.data.oMf[self.frame].actInv(goal)
            err = pin.log(iMd).vector
            if np.linalg.norm(err) < 1e-10:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, self.frame, pin.LOCAL)
            J = -pin.Jlog6(iMd.inverse()) @ J
            v = -J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(6), err)
            q = pin.integrate(self.model, q, v * 0.1)
        return q


def _rpy(R: np.ndarray) -> np.ndarray:
    """IKPy's extrinsic roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array(
        [
            math.atan2(R[2, 1], R[2, 2]),
            -math.asin(max(-1.0, min(1.0, R[2, 0]))),
            math.atan2(R[1, 0], R[0, 0]),
        ]
    )


class IKPy(Peer):
    """Built link by link from our compiled chain."""

    name = "ikpy"

    def __init__(self, chain: Chain) -> None:
        from ikpy.chain import Chain as IKChain
        from ikpy.link import OriginLink, URDFLink

        links = [OriginLink()]
        for j in range(chain.dof):
            F = chain.constants[j]
            axis = np.eye(3)[chain.axis[j]]
            kind = "prismatic" if chain.prismatic[j] else "revolute"
            links.append(
                URDFLink(
                    f"j{j + 1}",
                    F[:3, 3],
                    _rpy(F[:3, :3]),
                    rotation=None if chain.prismatic[j] else axis,
                    translation=axis if chain.prismatic[j] else None,
                    bounds=tuple(chain.limits[j]),
                    joint_type=kind,
                )
            )
        tool = chain.constants[-1]
        links.append(URDFLink("tool", tool[:3, 3], _rpy(tool[:3, :3]), joint_type="fixed"))
        self.chain = IKChain(links, active_links_mask=[False] + [True] * chain.dof + [False])
        self.dof = chain.dof
        self.solvers = {"ikpy (scipy, orientation all)": self.ik}

    def full(self, q: np.ndarray) -> list:
        return [0.0, *q, 0.0]

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.chain.forward_kinematics(self.full(q))

    def ik(self, T: np.ndarray, q0: np.ndarray) -> np.ndarray:
        out = self.chain.inverse_kinematics(
            T[:3, 3], T[:3, :3], orientation_mode="all", initial_position=self.full(q0)
        )
        return np.asarray(out[1:-1])


def toolbox_model(name: str, chain: Chain):
    """The toolbox's own D-H model of the Puma 560 and the Panda (gripper
    removed); for other arms an ETS of our compiled chain (constant SE3 steps)."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    if name == "puma560":
        return rtb.models.DH.Puma560()
    if name == "panda":
        panda = rtb.models.DH.Panda()
        panda.tool = SE3()
        return panda
    E = rtb.ET
    ets = E.SE3(SE3(chain.constants[0], check=False))
    for j in range(chain.dof):
        move = (E.tx, E.ty, E.tz) if chain.prismatic[j] else (E.Rx, E.Ry, E.Rz)
        ets = ets * move[chain.axis[j]](qlim=chain.limits[j])
        if chain.offset[j]:
            ets = ets * move[chain.axis[j]](float(chain.offset[j]))
        ets = ets * E.SE3(SE3(chain.constants[j + 1], check=False))
    return rtb.Robot(ets, name=chain.name)


def peers(name: str, chain: Chain, assembly: Assembly | None) -> list[Peer]:
    out: list[Peer] = [Ours(chain, assembly), OursNumpy(chain)]
    try:
        out.append(Toolbox(toolbox_model(name, chain)))
    except ImportError as e:
        print(f"(roboticstoolbox-python not available: {e})")
    for cls, package in ((Pinocchio, "pin"), (IKPy, "ikpy")):
        try:
            out.append(cls(chain))
        except ImportError as e:
            print(f"({package} not available: {e})")
    return out


def arm(name: str) -> tuple[Chain, Assembly | None]:
    """A shipped chain file, or an assembly and its path to the last limb's
    last point written as a chain (app.kinematics.chain.assembly_to_chain)."""
    if (ROBOTS_DIR / f"{name}.chain.json").exists():
        return load_chain(ROBOTS_DIR / f"{name}.chain.json"), None
    assembly = load_assembly(ROBOTS_DIR / f"{name}.json")
    last = assembly.limbs[-1]
    chain = assembly_to_chain(assembly, last.name, assembly.shapes[last.shape].points[-1])
    assert chain.joint_names == assembly.joint_names
    return chain, assembly


# -- the run ---------------------------------------------------------------------------
def table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def drag_pairs(chain: Chain, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n reachable targets (posed from random joints within limits) and seeds
    whose tool is 5 mm from each (a random direction, the orientation kept: a
    few Gauss-Newton steps from the target's joints), the seeds within limits:
    a handle dragged 5 mm between two frames."""
    kin = kinematics(chain)
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    goals, seeds = [], []
    while len(goals) < n:
        q = random_q(kin, 1, rng)[0]
        T = chain.forward(q)
        step = rng.normal(size=3)
        want = T[:3, 3] + 0.005 * step / np.linalg.norm(step)
        s = q.copy()
        for _ in range(6):
            Ts, jac = kin.forward_jacobian(s)
            gap = np.r_[want - Ts[0, 0, :3, 3], np.zeros(3)]
            s = s + np.linalg.lstsq(jac[0, 0], gap, rcond=None)[0]
        moved = np.linalg.norm(chain.forward(s)[:3, 3] - T[:3, 3])
        if np.all((s >= lo) & (s <= hi)) and abs(moved - 0.005) < 1e-4:
            goals.append(T)
            seeds.append(s)
    return np.array(goals), np.array(seeds)


def run_arm(name: str, targets: int, batch: int, rng: np.random.Generator) -> dict:
    """Print the arm's two tables; return the figures the goals need."""
    chain, assembly = arm(name)
    kin = kinematics(chain)
    arms = peers(name, chain, assembly)
    qs = random_q(kin, 200, rng)
    for peer in arms[1:]:  # the same arm for everyone
        worst = max(np.abs(np.asarray(peer.fk(q)) - chain.forward(q)).max() for q in qs[:20])
        assert worst < 1e-9, f"{peer.name} does not model the same arm ({worst:g})"
    print(f"\n== {chain.name}: {chain.dof} axes ==")
    big = random_q(kin, batch, rng)
    ours_fk = per_call(arms[0].fk, qs)
    ours_batch = batch / best(lambda: arms[0].fk_batch(big), 3)
    ours_jac = per_call(arms[0].jac, qs)
    figures: dict = {"fk": {}, "jac": {}, "ik": {}}
    rows = [
        [
            "",
            "FK per call (µs)",
            "ratio",
            "FK batched (configs/s)",
            "ratio",
            "Jacobian per call (µs)",
            "ratio",
        ]
    ]
    for peer in arms:
        fk = ours_fk if peer is arms[0] else per_call(peer.fk, qs)
        n = batch if peer is arms[0] else min(batch, 20000)
        sub = big[:n]
        rate = ours_batch if peer is arms[0] else n / best(lambda p=peer, s=sub: p.fk_batch(s), 3)
        jac = ours_jac if peer is arms[0] else (per_call(peer.jac, qs) if peer.jac else None)
        figures["fk"][peer.name] = fk
        figures["jac"][peer.name] = jac
        rows.append(
            [
                peer.name,
                f"{fk * 1e6:.1f}",
                f"{fk / ours_fk:.2f}",
                f"{rate:,.0f}",
                f"{rate / ours_batch:.3f}",
                "—" if jac is None else f"{jac * 1e6:.1f}",
                "—" if jac is None else f"{jac / ours_jac:.2f}",
            ]
        )
    print(table(rows))

    goal_q = random_q(kin, targets, rng)
    goals = chain.forward(goal_q)
    q0 = np.clip(np.zeros(chain.dof), chain.limits[:, 0], chain.limits[:, 1])
    rows = [["IK solver", "solved (our check)", f"median ms (best of {PASSES} passes)", "ratio",
             "max ms (1st pass)"]]
    results = []
    solvers = [(label, solve) for peer in arms for label, solve in peer.solvers.items()]
    timed: dict[str, list[list[float]]] = {label: [] for label, _ in solvers}
    solved: dict[str, int] = {}
    # Every solver passes over the targets in turn, PASSES rounds (the slow ones
    # once): a target's time is its best pass, so a burst of other work on the
    # machine does not land on one solver only.
    for rnd in range(PASSES):
        for label, solve in solvers:
            few = label in (APPROX_LABEL, NUMPY_LABEL)
            if few and rnd:
                continue
            times, ok = [], 0
            for T in goals[: APPROX_TARGETS if targets > 40 else 10] if few else goals:
                t = time.perf_counter()
                q = solve(T, q0.copy())
                times.append(time.perf_counter() - t)
                ok += check(chain, q, T)
            timed[label].append(times)
            solved.setdefault(label, ok)  # the first pass's answers
    for label, _ in solvers:
        best_times = np.min(timed[label], axis=0)
        results.append((label, solved[label], len(best_times), float(np.median(best_times)),
                        float(np.max(timed[label][0]))))
    # Batched: many targets at once, from the same seed, in parallel threads.
    many = chain.forward(random_q(kin, batch_targets(batch), rng))
    t = time.perf_counter()
    batch_result = solve_ik_batch(kin, many, seeds=q0)
    elapsed = time.perf_counter() - t
    ok = sum(check(chain, q, T) for q, T in zip(batch_result.q, many, strict=True))
    label = (f"ours LM batched ({len(many)} at once, {compiled.numba_threads()} threads; "
             "per target)")
    results.insert(1, (label, ok, len(many), elapsed / len(many), elapsed))
    figures["batch"] = (len(many) / elapsed, ok, len(many))
    # The dragged handle: a reachable target, seeded from joints whose tool is 5 mm away.
    near, seeds = drag_pairs(chain, targets, rng)
    times, ok = [], 0
    for T, seed in zip(near, seeds, strict=True):
        t = time.perf_counter()
        q = solve_ik(kin, T, seed=seed, restarts=0).q
        times.append(time.perf_counter() - t)
        ok += check(chain, q, T)
    figures["drag"] = (ok, targets)
    results.insert(
        2,
        (
            "ours LM, reachable target seeded 5 mm away (dragged handle, no restarts)",
            ok,
            targets,
            float(np.median(times)),
            max(times),
        ),
    )
    # The same as before this bench knew better: the target itself moved 5 mm (maybe out of reach).
    shift = rng.normal(size=(targets, 3))
    moved = goals.copy()
    moved[:, :3, 3] += 0.005 * shift / np.linalg.norm(shift, axis=1, keepdims=True)
    times, ok = [], 0
    for T, seed in zip(moved, goal_q, strict=True):
        t = time.perf_counter()
        q = solve_ik(kin, T, seed=seed, restarts=0).q
        times.append(time.perf_counter() - t)
        ok += check(chain, q, T)
    results.insert(
        3,
        (
            "ours LM, target moved 5 mm from a pose (may be out of reach; no restarts)",
            ok,
            targets,
            float(np.median(times)),
            max(times),
        ),
    )
    ours_median = results[0][3]
    for label, ok, count, med, worst in results:
        figures["ik"][label] = (ok, count, med)
        rows.append(
            [
                label,
                f"{ok}/{count} ({100 * ok / count:.1f}%)",
                f"{med * 1e3:.3f}",
                f"{med / ours_median:.2f}",
                f"{worst * 1e3:.1f}",
            ]
        )
    print(table(rows))
    return figures


def batch_targets(batch: int) -> int:
    return BATCH_TARGETS if batch >= 1_000_000 else BATCH_TARGETS // 5


def cold_compile() -> tuple[float, float] | None:
    """(wall, CPU) seconds to compile every kernel in a fresh process with an
    empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        code = (
            "import time; t = time.perf_counter(); c = time.process_time(); "
            "from app.kinematics import compiled; compiled.warm(); "
            "print(time.perf_counter() - t, time.process_time() - c)"
        )
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=False)
    if out.returncode:
        print(out.stderr)
        return None
    wall, cpu = out.stdout.split()[-2:]
    return float(wall), float(cpu)


def server_drag(steps: int) -> dict | None:
    """The real builder on robots/puma.json: handle pose to published joints (bench/ik_drag.py)."""
    from bench.ik_drag import ROBOTS, run

    return run(*ROBOTS["Puma (puma.json)"], steps)


def goals_table(figs: dict, drag: dict | None, compile_s: tuple) -> str:
    """Each goal of issue 10 with our figure, the peers' and met / not met."""
    rows = [["goal", "ours", "peers", "met"]]

    def peer_ms(f: dict, label: str) -> str:
        hit = f["ik"].get(label)
        return "—" if hit is None else f"{hit[2] * 1e3:.3f} ms ({hit[0]}/{hit[1]})"

    for name, f in figs.items():
        if name not in ("puma560", "panda"):
            continue
        ok, count, med = f["ik"][OURS_LABEL]
        rtb = f["ik"].get(RTB_STRICT)
        met = rtb is not None and ok == count and med <= rtb[2]
        peers_text = (
            f"rtb {peer_ms(f, RTB_STRICT)}; rtb tol 1e-6 {peer_ms(f, 'rtb ik_LM (tol 1e-6)')}; "
            f"pin {peer_ms(f, 'pinocchio CLIK (docs example)')}; "
            f"ikpy {peer_ms(f, 'ikpy (scipy, orientation all)')}"
        )
        rows.append([f"{name}: single solve median <= rtb ik_LM, 100% solved",
                     f"{med * 1e3:.3f} ms ({ok}/{count})", peers_text,
                     "met" if met else "NOT met"])
    for name, need in (("puma560", 20000), ("panda", 5000)):
        if name in figs:
            rate, ok, count = figs[name]["batch"]
            rows.append([f"{name}: batched >= {need:,} targets/s", f"{rate:,.0f}/s ({ok}/{count})",
                         "—", "met" if rate >= need and ok == count else "NOT met"])
    for name, f in figs.items():
        for what, key in (("FK", "fk"), ("Jacobian", "jac")):
            ours = f[key]["ours (compiled)"]
            rtb = f[key].get("roboticstoolbox")
            others = "; ".join(
                f"{p} {v * 1e6:.1f} µs" for p, v in f[key].items()
                if p != "ours (compiled)" and v is not None
            )
            rows.append([f"{name}: {what} per call <= rtb", f"{ours * 1e6:.2f} µs", others,
                         "met" if rtb is not None and ours <= rtb else "NOT met"])
    for name, f in figs.items():
        ok, count = f["drag"]
        rows.append([f"{name}: drag seeded 5 mm away solved >= 99.5%",
                     f"{ok}/{count} ({100 * ok / count:.1f}%)", "—",
                     "met" if ok >= 0.995 * count else "NOT met"])
    if drag is not None:
        med = float(np.median(drag["solved"]))
        n = len(drag["solved"])
        rows.append(["puma.json: drag handle to published pose <= 2 ms median",
                     f"{med:.2f} ms (reached {drag['reached']}/{n})", "—",
                     "met" if med <= 2.0 else "NOT met"])
        rows.append(["puma.json: drag handle to a viser client / a page receiving it",
                     f"{np.median(drag['viser']):.2f} / {np.median(drag['page']):.2f} ms", "—",
                     "(report)"])
        rows.append(["puma.json: builder drag steps reached >= 99.5%",
                     f"{drag['reached']}/{n}", "—",
                     "met" if drag["reached"] >= 0.995 * n else "NOT met"])
    cold, cached = compile_s
    fresh = "—" if cold is None else f"{cold[0]:.0f} s wall, {cold[1]:.0f} s CPU"
    rows.append(["compile: first call (fresh cache) / from numba's cache",
                 f"{fresh} / {cached:.2f} s", "—", "(report)"])
    return table(rows)


# -- the closed form (app.kinematics.analytic) -------------------------------------------
def _median_us(fn: Callable[[int], object], n: int) -> float:
    """Median µs of fn(i) over i < n, after one warm-up pass."""
    for i in range(min(n, 20)):
        fn(i)
    times = []
    for i in range(n):
        t = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t)
    return float(np.median(times)) * 1e6


def _first_use(empty_cache: bool) -> float:
    """Seconds app.kinematics.analytic.warm_up() takes in a fresh process: with
    an empty numba cache (compiling) or with the module's own (loading)."""
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache) if empty_cache else None
        out = subprocess.run(
            [sys.executable, "-c", "from app.kinematics.analytic import warm_up; print(warm_up())"],
            capture_output=True,
            text=True,
            check=True,
            env=env,
        )
    return float(out.stdout.split()[-1])


def run_closed_form(targets: int, rng: np.random.Generator) -> None:
    """The closed form beside LM and the toolbox's analytic Puma solver
    (``ikine_a``), every answer checked by our FK, our tolerances and the limits."""
    from app.kinematics.goals import parse_goal
    from app.kinematics.ik import closed_form, closed_form_solutions

    chain = load_chain(ROBOTS_DIR / "puma560.chain.json")
    kin = kinematics(chain)
    cf = closed_form(kin)
    assert cf is not None and cf.kind == "spherical wrist"
    goal_q = random_q(kin, targets, rng)
    goals = chain.forward(goal_q)
    q0 = np.clip(np.zeros(chain.dof), chain.limits[:, 0], chain.limits[:, 1])
    compiled, loaded = _first_use(empty_cache=True), _first_use(empty_cache=False)
    print(
        f"\n== closed form: {chain.name} ({cf.kind}); first use in a new process "
        f"(analytic.warm_up): {compiled:.1f} s compiling, {loaded:.2f} s from numba's cache =="
    )
    rows = [["per target", "solved (our check)", "median µs", "ratio"]]
    results: list[tuple[str, int, float]] = []
    seeds = q0[None]
    one = [parse_goal(T, 1, batched=False) for T in goals]
    results.append(
        (
            "closed form: 8 branches, compiled (no check)",
            -1,
            _median_us(
                lambda i: cf.solver.candidates(one[i].p[:, 0], one[i].R[:, 0], seeds), targets
            ),
        )
    )
    sets = [closed_form_solutions(kin, T, seed=q0) for T in goals]
    ok = sum(bool(len(s)) and check(chain, s[0], T) for s, T in zip(sets, goals, strict=True))
    results.append(
        (
            "closed form: every solution, checked by FK, within limits",
            ok,
            _median_us(lambda i: closed_form_solutions(kin, goals[i], seed=q0), targets),
        )
    )
    answers = [solve_ik(kin, T, seed=q0).q for T in goals]
    ok = sum(check(chain, q, T) for q, T in zip(answers, goals, strict=True))
    results.append(
        (
            "solve_ik (closed form first)",
            ok,
            _median_us(lambda i: solve_ik(kin, goals[i], seed=q0), targets),
        )
    )
    answers = [solve_ik(kin, T, seed=q0, closed_form=False).q for T in goals]
    ok = sum(check(chain, q, T) for q, T in zip(answers, goals, strict=True))
    results.append(
        (
            "solve_ik, closed_form=False (LM)",
            ok,
            _median_us(lambda i: solve_ik(kin, goals[i], seed=q0, closed_form=False), targets),
        )
    )
    batch = solve_ik_batch(kin, goals, seeds=q0)
    per = best(lambda: solve_ik_batch(kin, goals, seeds=q0), 3) / targets * 1e6
    ok = sum(check(chain, q, T) for q, T in zip(batch.q, goals, strict=True))
    results.append((f"solve_ik_batch, {targets} at once (closed form first)", ok, per))
    try:
        robot = toolbox_model("puma560", chain)
        answers = [robot.ikine_a(T).q for T in goals]
        ok = sum(check(chain, q, T) for q, T in zip(answers, goals, strict=True))
        results.append(
            (
                "rtb Puma560.ikine_a (analytic, one solution)",
                ok,
                _median_us(lambda i: robot.ikine_a(goals[i]), targets),
            )
        )
    except ImportError as e:
        print(f"(roboticstoolbox-python not available: {e})")
    base = results[1][2]
    for label, ok, us in results:
        rows.append(
            [
                label,
                "—" if ok < 0 else f"{ok}/{targets} ({100 * ok / targets:.1f}%)",
                f"{us:.1f}",
                f"{us / base:.2f}",
            ]
        )
    print(table(rows))
    full = chain.with_limits(np.tile([-np.pi, np.pi], (chain.dof, 1)))
    spread = [len(closed_form_solutions(full, T)) for T in goals]
    print(
        "solutions per random target: own limits "
        + ", ".join(f"{k}: {c}" for k, c in enumerate(np.bincount([len(s) for s in sets])) if c)
        + "; full-turn limits "
        + ", ".join(f"{k}: {c}" for k, c in enumerate(np.bincount(spread)) if c)
    )
    rows = [["the library's other arms", "kind", "solved (our check)", "median µs per target"]]
    for name in ("puma.json", "scara.json", "gantry.json"):
        model = load_assembly(ROBOTS_DIR / name)
        k = kinematics(model)
        other = closed_form(k)
        qs = random_q(k, targets, rng)
        Ts = k.forward(qs)[:, 0]
        found = [closed_form_solutions(k, T) for T in Ts]
        path = k.paths[0][0]
        ok = sum(bool(len(f)) and check(path, f[0], T) for f, T in zip(found, Ts, strict=True))
        us = _median_us(lambda i, k=k, Ts=Ts: closed_form_solutions(k, Ts[i]), targets)
        rows.append([name, other.kind, f"{ok}/{targets}", f"{us:.1f}"])
    print(table(rows))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="40 IK targets, 200,000 FK configs")
    parser.add_argument("--closed-form", action="store_true", help="only the closed-form tables")
    parser.add_argument("--no-cold", action="store_true",
                        help="skip compiling from an empty cache in a fresh process")
    parser.add_argument("--drag-steps", type=int, default=100,
                        help="steps of the builder's handle drag on the Puma (0: skip)")
    args = parser.parse_args()
    targets, batch = (40, 200_000) if args.quick else (200, 1_000_000)
    cold = None if args.no_cold else cold_compile()
    t = time.perf_counter()
    compiled.warm()
    cached = time.perf_counter() - t
    rng = np.random.default_rng(2026)
    print(
        f"IK targets per arm: {targets}; batched FK over {batch:,} configurations; "
        f"success = our FK within {TOL.ik_position:g} m and {TOL.ik_orientation:g} rad, "
        f"within limits; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}"
    )
    figs = {}
    if not args.closed_form:
        figs = {name: run_arm(name, targets, batch, rng) for name in ("puma560", "panda", "arm7")}
    run_closed_form(targets, rng)
    if figs:
        drag = server_drag(args.drag_steps) if args.drag_steps > 0 else None
        print(f"\n== goals (issue 10); load average now {os.getloadavg()[0]:.1f} ==")
        print(goals_table(figs, drag, (cold, cached)))


if __name__ == "__main__":
    main()
