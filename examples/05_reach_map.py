"""A reachability map: which voxels around a robot its tool reaches, and the reachable volume.

Shows: :class:`app.kinematics.reach_run.MapJob` (robot, voxel edge, orientations
per voxel: 0 is position only) and :func:`app.kinematics.reach_run.run_map`, which
solves IK for every voxel centre within reach and writes the map as an ``.npz``
(resumable: the chunks already solved are kept beside it). Each reached voxel's
answer is checked here by forward kinematics. Coarse (10 cm voxels) and position
only so that it runs in seconds; ``robot-builder reach`` makes finer maps, with
orientations, on Dask clusters (docs/scale.md).

Run::

    python examples/05_reach_map.py [OUT_DIR]

Writes ``scara_reach.npz`` into OUT_DIR ($ROBOT_BUILDER_EXAMPLES_OUT, else a new
temporary folder); ``numpy.load`` reads it.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from app import load_assembly
from app.engine.resources import ROBOTS_DIR
from app.kinematics import kinematics
from app.kinematics.reach_run import MapJob, run_map

VOXEL = 0.1  # m


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def main() -> int:
    out = out_dir()
    robot = load_assembly(ROBOTS_DIR / "scara.json")
    job = MapJob(robot, voxel=VOXEL, orientations=0)
    result = run_map(job, out / "scara_reach.npz")
    reached = result.reached
    print(f"{robot.name}: {len(result.index)} voxels of {VOXEL * 100:g} cm within reach, "
          f"{int(reached.sum())} reached")
    print(f"reachable volume {result.volume:.4f} m³")

    # every reached voxel's answer, put back through forward kinematics
    kin = kinematics(robot)  # the default tool, as the map's
    tips = kin.forward(result.q[reached])[:, 0, :3, 3]
    miss = np.linalg.norm(tips - result.centers[reached], axis=1)
    print(f"checked by FK: the answers reach their voxel centres within {miss.max():.2e} m")
    low, high = result.centers[reached].min(axis=0), result.centers[reached].max(axis=0)
    print(f"reached centres span x {low[0]:+.2f}..{high[0]:+.2f}, y {low[1]:+.2f}..{high[1]:+.2f}, "
          f"z {low[2]:+.2f}..{high[2]:+.2f} m")
    print(f"wrote {out / 'scara_reach.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
