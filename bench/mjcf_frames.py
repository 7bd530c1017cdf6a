"""Frame agreement of the MJCF export with MuJoCo, robot by robot.

    .venv/bin/python bench/mjcf_frames.py              # every robot, 10 samples each
    .venv/bin/python bench/mjcf_frames.py --samples 3 --no-real

For each robot: write the MJCF (meshes beside it) into a temporary folder, load
it with ``mujoco.MjModel.from_xml_path``, and for joint values drawn within the
limits set ``qpos`` to the limbs' values, run ``mj_kinematics`` and take the
largest absolute difference between every body's ``xpos`` / ``xmat`` and our
T_limb. Robots: the library (robots/), the ones written for the tests
(tests/formats/robots.py: trees, prismatic and fixed joints, twists, mimics,
several roots, meshes), the test URDFs (tests/data/urdf/) and every URDF of
example-robot-data (robots nobody here wrote), imported by app.formats.urdf.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.engine.files import ROBOTS_DIR  # noqa: E402
from app.engine.model import Assembly  # noqa: E402
from app.engine.pose import limb_transforms  # noqa: E402
from app.formats import load_assembly  # noqa: E402
from app.formats.mjcf import export_mjcf, joint_name  # noqa: E402
from app.formats.urdf import read_urdf  # noqa: E402
from tests.formats.references import real_urdfs, robots_dir, sample_values  # noqa: E402
from tests.formats.robots import TEST_ROBOTS, meshed  # noqa: E402


def frame_error(model: mujoco.MjModel, data: mujoco.MjData, a: Assembly) -> float:
    for i, limb in enumerate(a.limbs):
        if limb.moves:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint_name(a, i))
            data.qpos[model.jnt_qposadr[j]] = limb.value
    mujoco.mj_kinematics(model, data)
    T = limb_transforms(a)
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, lb.name) for lb in a.limbs]
    return float(max(np.abs(data.xpos[ids] - T[:, :3, 3]).max(),
                     np.abs(data.xmat[ids].reshape(-1, 3, 3) - T[:, :3, :3]).max()))


def row(label: str, a: Assembly, samples: int) -> list[str]:
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        written = export_mjcf(a, Path(tmp) / "robot.xml")
        write_ms = 1000 * (time.perf_counter() - t)
        model = mujoco.MjModel.from_xml_path(str(written[0]))
    data = mujoco.MjData(model)
    worst = frame_error(model, data, a)
    for q in sample_values(a, samples):
        worst = max(worst, frame_error(model, data,
                                       a.with_values(dict(zip(a.joint_names, q, strict=True)))))
    mimics = len(a.mimics)
    return [label, str(len(a.limbs)), str(model.njnt), str(mimics), str(len(written) - 1),
            f"{write_ms:.0f}", f"{worst:.1e}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10)
    parser.add_argument("--no-real", action="store_true",
                        help="leave out example-robot-data's URDFs")
    args = parser.parse_args()
    robots: list[tuple[str, object]] = []
    robots += [(p.name, lambda p=p: load_assembly(p)) for p in sorted(ROBOTS_DIR.glob("*.json"))]
    robots += [(f"test: {k}", f) for k, f in sorted(TEST_ROBOTS.items())]
    tmp = tempfile.TemporaryDirectory()
    robots.append(("test: meshed", lambda: meshed(Path(tmp.name))))
    urdfs = sorted((ROOT / "tests" / "data" / "urdf").glob("*.urdf"))
    robots += [(f"urdf: {p.name}", lambda p=p: read_urdf(p).assembly) for p in urdfs]
    if not args.no_real:
        root = robots_dir()
        robots += [(f"erd: {r}", lambda r=r: read_urdf(root / r).assembly) for r in real_urdfs()]
    head = ["robot", "limbs", "joints", "mimics", "mesh files", "write ms", "max abs error"]
    widths = [max(28, *(len(label) for label, _ in robots)), 5, 6, 6, 10, 8, 13]
    def line(cells: list[str]) -> str:
        pairs = enumerate(zip(cells, widths, strict=True))
        return " | ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in pairs)

    print(line(head))
    print("-+-".join("-" * w for w in widths))
    rows, worst = [], 0.0
    for label, make in robots:  # each row as it is done (the real robots take a while)
        try:
            r = row(label, make(), args.samples)
        except Exception as e:  # a robot that cannot be read or loaded: say so, go on
            r = [label, "", "", "", "", "", f"failed: {type(e).__name__}: {e}"[:90]]
        else:
            worst = max(worst, float(r[-1]))
        rows.append(r)
        print(line(r), flush=True)
    print(f"\n{len(rows)} robots, {args.samples} samples each; worst {worst:.1e} (goal 1e-9)")
    tmp.cleanup()


if __name__ == "__main__":
    main()
