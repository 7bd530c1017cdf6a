"""A reach map computed on a real Dask cluster (two worker processes on this
machine) is the same file, byte for byte, as the one computed in this process."""

from __future__ import annotations

import distributed
import numpy as np

from app.kinematics.reach_run import MapJob, load_map, run_map
from tests.kinematics.reach_chains import ARM6, ARM6_LIMITS, chain


def job(**kw):
    return MapJob(chain(ARM6, ARM6_LIMITS), voxel=0.25, chunk=40, **kw)


def test_a_dask_cluster_makes_the_same_map(tmp_path):
    here, there = tmp_path / "here.npz", tmp_path / "there.npz"
    run_map(job(orientations=3), here)
    seen = []
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster.scheduler_address) as client:
        client.wait_for_workers(2)
        assert len(client.scheduler_info()["workers"]) == 2
        run_map(job(orientations=3), there, scheduler=cluster.scheduler_address,
            progress=lambda d, t: seen.append((d, t)))
    assert len(seen) == job().chunks + 1 and seen[-1][0] == seen[-1][1]
    assert here.read_bytes() == there.read_bytes()
    m = load_map(there)
    assert 0 < np.mean(m.index > 0) < 1 and len(set(m.index.tolist())) > 2
