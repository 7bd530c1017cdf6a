"""Simulated seconds per wall second of the physics preview (app.formats.simulation).

    .venv/bin/python -m bench.simulate                 # 5 simulated s each
    .venv/bin/python -m bench.simulate --seconds 2

For each robot of the library with a joint, and for an imported quadruped (the
ant of pybullet's MJCF examples, read by app.formats.mjcf_import: its free root
is dropped, so it stands fixed to the world on its legs), the servos hold the
limbs' values for --seconds: the table gives the model's size (bodies, geoms,
driven joints), the wall time of the model's build (export, compile, the start
pose's contacts) and of the rollout, and their ratio to real time (above 1:
faster than real time). The machine is shared: the figures are noisy, and the
ratios of one run are what compare.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import pybullet_data

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.engine.files import ROBOTS_DIR  # noqa: E402
from app.engine.model import Assembly  # noqa: E402
from app.formats import load_assembly  # noqa: E402
from app.formats.mjcf_import import read_mjcf  # noqa: E402
from app.formats.simulation import hold_targets, sim_model, simulate  # noqa: E402


def robots() -> list[tuple[str, Assembly]]:
    out = []
    for path in sorted(ROBOTS_DIR.glob("*.json")):
        a = load_assembly(path)
        if any(lb.movable for lb in a.limbs):
            out.append((path.stem, a))
    with tempfile.TemporaryDirectory() as tmp:
        ant = read_mjcf(Path(pybullet_data.getDataPath()) / "mjcf" / "ant.xml",
                        out=Path(tmp) / "ant.json")
    out.append(("ant (MJCF import)", ant.assembly))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    print(f"{'robot':<20} {'bodies':>6} {'geoms':>6} {'joints':>6} {'build ms':>9} "
          f"{'run s':>7} {'x real time':>11}")
    for name, a in robots():
        t = time.perf_counter()
        model, idx = sim_model(a)
        build = time.perf_counter() - t
        t = time.perf_counter()
        simulate(a, hold_targets(a), args.seconds)
        run = time.perf_counter() - t
        print(f"{name:<20} {model.nbody - 1:>6} {model.ngeom:>6} {len(idx):>6} "
              f"{1000 * build:>9.1f} {run:>7.2f} {args.seconds / run:>11.1f}")


if __name__ == "__main__":
    main()
