"""Posing speed: ours (from the joint values, batched) against the book's way.

    .venv/bin/python bench/pose.py            # 10, 100, 1,000 and 10,000 limbs
    .venv/bin/python bench/pose.py --quick    # 10, 100 and 1,000 limbs

For chains (depth = limbs) and random trees (shallow, bushy) of bars, prints the
time to pose once (transforms and all world points), the time per pose inside a
batch of value sets (10,000 sets, or as many as keep the output under 1 GB),
the batch's peak memory (tracemalloc), and the book's hinge-by-hinge procedure
(app/kinematics/book.py: rotate each hinge's part and everything attached to it, in turn)
side by side in the same run, as ratios. The last column is how far the book's
way puts a limb from where posing from the joint values does: rotating about
world-frame hinge lines far from the origin amplifies rounding at every level,
so on deep chains the book's way drifts (metres on a 1,000-limb chain), while
ours stays within 1e-13 of a plain sequential product.
"""

from __future__ import annotations

import argparse
import gc
import time
import tracemalloc

import numpy as np

from app.engine.model import Assembly, Limb, Shape
from app.engine.pose import pose, pose_batch, world_points
from app.kinematics.book import book_limb_transforms, subtrees

BAR = Shape.create(
    "bar",
    [[0, 0, 0], [0, 0, 0.1], [0.1, 0, 0.1], [0, 0.05, 0], [0.1, 0.05, 0.1]],
    [[0, 1], [1, 2], [0, 3], [3, 4], [2, 4]],
)


def robot(n: int, topology: str, seed: int = 0) -> Assembly:
    rng = np.random.default_rng(seed)
    limbs = [Limb("l0", "bar")]
    for i in range(1, n):
        parent = i - 1 if topology == "chain" else int(rng.integers(max(0, i - 8), i))
        limbs.append(
            Limb(
                f"l{i}",
                "bar",
                f"l{parent}",
                (1, 2),
                (0, 1),
                "prismatic" if i % 7 == 0 else "revolute",
            )
        )
    return Assembly.create(f"{topology}-{n}", {"bar": BAR}, limbs)


def best(fn, repeat: int) -> float:
    """Best of ``repeat`` wall-clock runs, seconds."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def row(n: int, topology: str) -> list[str]:
    a = robot(n, topology)
    rng = np.random.default_rng(1)
    J = len(a.joint_names)
    q = rng.uniform(-1, 1, J)
    pose(a, q)  # compile once, as the server does when a robot is opened
    ours = best(lambda: pose(a, q), 7 if n <= 1000 else 3)
    sub = subtrees(a)
    book_one = best(lambda: world_points(a, book_limb_transforms(a, q, sub)), 3 if n <= 1000 else 1)
    with np.errstate(all="ignore"):  # the book's way can overflow on deep chains
        drift = np.abs(book_limb_transforms(a, q, sub)[:, :3, 3] - pose(a, q).transforms[:, :3, 3])
    drift_text = f"{np.nanmax(drift):.1e}" if np.isfinite(drift).all() else "overflow"
    N = int(min(10_000, 2**30 // (n * 128)))
    Q = rng.uniform(-1, 1, (N, J))
    batch = best(lambda: pose_batch(a, Q), 2) / N
    gc.collect()
    tracemalloc.start()  # measured apart: tracing slows every allocation
    pose_batch(a, Q)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    k = 5 if n <= 1000 else 1
    t = time.perf_counter()
    with np.errstate(all="ignore"):
        for qi in Q[:k]:
            book_limb_transforms(a, qi, sub)
    book_batch = (time.perf_counter() - t) / k
    return [
        f"{n:,}",
        topology,
        f"{int(a.depth.max()):,}",
        f"{ours * 1e3:.3f}",
        f"{book_one * 1e3:.2f}",
        f"{book_one / ours:.0f}x",
        f"{batch * 1e6:.1f}",
        f"{book_batch * 1e6:.0f}",
        f"{book_batch / batch:.0f}x",
        f"{N:,}",
        f"{peak:.0f}",
        f"{ours / n * 1e6:.2f}",
        drift_text,
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="leave out the 10,000-limb rows")
    args = parser.parse_args()
    sizes = [10, 100, 1000] if args.quick else [10, 100, 1000, 10_000]
    head = [
        "limbs",
        "topology",
        "depth",
        "once ms",
        "book once ms",
        "ratio",
        "batch us/pose",
        "book us/pose",
        "ratio",
        "batch N",
        "peak MB",
        "once us/limb",
        "book off by m",
    ]
    rows = [row(n, topo) for n in sizes for topo in ("chain", "tree")]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print(" | ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    main()
