"""Frame agreement of URDF import and export with yourdfpy and pinocchio.

    .venv/bin/python -m bench.urdf_frames              # every robot, 10 samples each
    .venv/bin/python -m bench.urdf_frames --samples 3

Prints, per robot, the largest absolute difference (over every link's 4x4 frame
and every sample of joint values drawn within the limits) between our limb
transforms and the link frames by yourdfpy and by pinocchio:

- import: every URDF of example-robot-data (robots nobody here wrote) and the
  ones written for the tests (tests/data/urdf/);
- export: every library robot (robots/) and the robots written for the tests,
  written to URDF and loaded back by both;
- round trip: URDF -> assembly -> URDF (yourdfpy on both files) and assembly ->
  URDF -> assembly (our poses of both).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from app.engine.pose import limb_transforms
from app.formats import export_assembly, load_assembly
from app.formats.urdf import read_urdf
from app.formats.urdf_export import urdf_joint_names
from tests.formats.references import (
    Pinocchio,
    missing_mimic_values,
    real_urdfs,
    robots_dir,
    sample_values,
    urdf_values,
    yourdfpy_frames,
)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "urdf"


def imported(path: Path, samples: int) -> tuple[str, float, float, float]:
    imp = read_urdf(path)
    a = imp.assembly
    names = {lb.name: lb.joint_name for lb in a.limbs}
    links = [lb.name for lb in a.limbs]
    pin = Pinocchio(path)
    held = missing_mimic_values(path, imp)  # mimics of a missing joint: yourdfpy's offset
    e_y = e_p = e_rt = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        again = Path(tmp) / "again.urdf"
        export_assembly(a, again)
        for q in sample_values(a, samples):
            posed = a.with_values(dict(zip(a.joint_names, q, strict=True)) | held)
            T = limb_transforms(posed)
            values = urdf_values(posed, names)
            Y = yourdfpy_frames(path, values, links)
            e_y = max(e_y, float(np.abs(T - Y).max()))
            e_p = max(e_p, float(np.abs(T - pin.frames(values, links)).max()))
            e_rt = max(e_rt, float(np.abs(Y - yourdfpy_frames(again, values, links)).max()))
    info = f"{len(a.limbs)} links, {len(a.joint_names)} joints, {len(a.mimics)} mimics"
    return info, e_y, e_p, e_rt


def exported(a, samples: int) -> tuple[str, float, float, float]:
    links = [lb.name for lb in a.limbs]
    e_y = e_p = e_rt = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        export_assembly(a, path)
        pin = Pinocchio(path)
        back = read_urdf(path).assembly
        names = urdf_joint_names(a)
        for q in sample_values(a, samples):
            posed = a.with_joint_vector(q)
            T = limb_transforms(posed)
            values = urdf_values(posed)
            e_y = max(e_y, float(np.abs(T - yourdfpy_frames(path, values, links)).max()))
            e_p = max(e_p, float(np.abs(T - pin.frames(values, links)).max()))
            b = back.with_values({names[n]: v for n, v in zip(a.joint_names, q, strict=True)})
            U = limb_transforms(b)[[back.index[n] for n in links]]
            e_rt = max(e_rt, float(np.abs(T - U).max()))
    info = f"{len(a.limbs)} limbs, {len(a.joint_names)} joints, {len(a.mimics)} mimics"
    return info, e_y, e_p, e_rt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10)
    args = parser.parse_args()
    from tests.formats.test_urdf_export import two_arms

    rows = []
    print(f"{'import (URDF -> assembly)':58} {'robot':34} {'yourdfpy':>9} {'pinocchio':>9} "
          f"{'URDF->URDF':>10}")
    paths = [robots_dir() / n for n in real_urdfs() if n != "ur_description/urdf/ur3.urdf"]
    paths += sorted(DATA.glob("*.urdf"))
    for path in paths:
        info, *errors = imported(path, args.samples)
        rows.append(errors)
        name = str(path.relative_to(robots_dir())) if robots_dir() in path.parents else \
            str(path.relative_to(ROOT))
        print(f"{name:58} {info:34} " + " ".join(f"{e:9.1e}" for e in errors[:2])
              + f" {errors[2]:10.1e}")
    print(f"\n{'export (assembly -> URDF)':58} {'robot':34} {'yourdfpy':>9} {'pinocchio':>9} "
          f"{'->assembly':>10}")
    robots = [(p.name, load_assembly(p)) for p in sorted((ROOT / "robots").glob("*.json"))]
    robots.append(("two arms (tests/formats)", two_arms()))
    for name, a in robots:
        info, *errors = exported(a, args.samples)
        rows.append(errors)
        print(f"{name:58} {info:34} " + " ".join(f"{e:9.1e}" for e in errors[:2])
              + f" {errors[2]:10.1e}")
    print(f"\nworst over {len(rows)} robots: {np.max(rows):.1e} (samples per robot: "
          f"{args.samples})")


if __name__ == "__main__":
    main()
