"""Frame agreement of the MJCF import with MuJoCo, model by model.

    .venv/bin/python -m bench.mjcf_import_frames              # 50 random qpos each
    .venv/bin/python -m bench.mjcf_import_frames --samples 10

For each model of tests/formats/mujoco_models.py (the hand-written test robot,
MuJoCo's own test model, pybullet's MJCF robots): import it (app.formats.mjcf_import;
the time is the import's, MuJoCo's compile included), then at random qpos
(hinges and slides within range, balls any unit quaternion, couplings applied)
the largest difference between every body's MuJoCo ``xpos``/``xmat`` and our
T_limb at the values the import maps that qpos to.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.formats.mjcf_import import read_mjcf  # noqa: E402
from tests.formats.mujoco_models import MODELS, body_limb, posed, random_qpos  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=50)
    args = parser.parse_args()
    print(f"{'model':<38} {'bodies':>6} {'joints':>6} {'limbs':>6} {'import ms':>9} "
          f"{'worst frame diff':>16}")
    rng = np.random.default_rng(0)
    overall = 0.0
    for path in MODELS:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            imported = read_mjcf(path, out=Path(tmp) / "x.json")
            ms = 1000 * (time.perf_counter() - t)
        m, a = imported.model, imported.assembly
        worst = 0.0
        ids = [a.index[body_limb(m, b)] for b in range(1, m.nbody)]
        for _ in range(args.samples):
            d, T = posed(imported, random_qpos(m, rng))
            worst = max(worst, float(np.abs(T[ids, :3, 3] - d.xpos[1:]).max()),
                        float(np.abs(T[ids, :3, :3] - d.xmat[1:].reshape(-1, 3, 3)).max()))
        overall = max(overall, worst)
        print(f"{path.parent.name + '/' + path.name:<38} {m.nbody - 1:>6} {m.njnt:>6} "
              f"{len(a.limbs):>6} {ms:>9.1f} {worst:>16.2e}")
    print(f"worst over every model: {overall:.2e}")


if __name__ == "__main__":
    main()
