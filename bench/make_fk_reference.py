"""Write tests/data/kinematics_reference.json: forward kinematics and Jacobians
of the shipped chains computed by an independent source, the Robotics Toolbox
for Python (``pip install -e '.[bench]'``).

    .venv/bin/python bench/make_fk_reference.py

- Puma 560: ``rtb.models.DH.Puma560()`` (the toolbox's own D-H table);
- Panda: ``rtb.models.DH.Panda()`` with its gripper tool removed (our chain
  ends at the flange, 0.107 m past joint 7);
- the book's Puma of 9.3.1: the toolbox's ETS built from the book's sequence.

Each entry holds 16 random joint vectors (seeded), the 4x4 tool transforms
and the world-frame Jacobians (``jacob0``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import roboticstoolbox as rtb
from spatialmath import SE3

OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "kinematics_reference.json"


def book_puma() -> rtb.ETS:
    E = rtb.ET
    return (
        E.tz(0.66)
        * E.Rz()
        * E.ty(0.15)
        * E.Ry()
        * E.tx(0.432)
        * E.Ry()
        * E.tx(0.432)
        * E.Rx()
        * E.Ry()
        * E.Rx()
        * E.tx(0.12)
    )


def main() -> None:
    rng = np.random.default_rng(20261212)
    panda = rtb.models.DH.Panda()
    panda.tool = SE3()
    robots = {
        "puma560.chain.json": rtb.models.DH.Puma560(),
        "panda.chain.json": panda,
        "puma_book.chain.json": book_puma(),
    }
    out = {"source": f"roboticstoolbox-python {rtb.__version__}", "robots": {}}
    for name, robot in robots.items():
        n = robot.n
        q = rng.uniform(-np.pi, np.pi, size=(16, n))
        out["robots"][name] = {
            "q": q.tolist(),
            "transform": [np.asarray(robot.fkine(x).A).tolist() for x in q],
            "jacobian": [np.asarray(robot.jacob0(x)).tolist() for x in q],
        }
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
