"""Export a robot to MuJoCo (MJCF), then step it in MuJoCo: free, and held by PD control.

Shows: :func:`app.formats.export_assembly` (the format follows the extension:
``.xml`` is MJCF, beside ``.urdf``, ``.glb``, ``.stl`` ...) and the file in
MuJoCo's own Python bindings: the joints falling free under gravity, then the
exported motors (torque actuators limited to each joint's effort) driven by a
5 Hz PD loop holding the robot's pose (it sags by g / omega², as a PD loop must).
The shipped SCARA has no masses, so its parts get a density first. The
project's own physics preview, servos holding a pose or tracking a planned move,
is ``robot-builder simulate`` (``app.formats.simulation``, docs/simulation.md).

Run::

    python examples/04_mujoco.py [OUT_DIR]

Writes ``scara.xml`` (and its mesh files, if any) into OUT_DIR
($ROBOT_BUILDER_EXAMPLES_OUT, else a new temporary folder).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from app import load_assembly
from app.engine.edits import put_shape
from app.engine.inertia import Inertial
from app.engine.resources import ROBOTS_DIR
from app.formats import export_assembly


def out_dir() -> Path:
    """The folder given as the first argument, $ROBOT_BUILDER_EXAMPLES_OUT, or a new temp dir."""
    given = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("ROBOT_BUILDER_EXAMPLES_OUT")
    path = Path(given) if given else Path(tempfile.mkdtemp(prefix="robot-builder-example-"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def main() -> int:
    out = out_dir()
    robot = load_assembly(ROBOTS_DIR / "scara.json")
    shell = Inertial.from_dict({"density": 540.0}, "shell")  # kg/m³: thin-walled aluminium
    for name, shape in robot.shapes.items():  # the shipped robot has no masses
        robot = put_shape(robot, name, dataclasses.replace(shape, inertial=shell))
    xml = out / "scara.xml"
    print(export_assembly(robot, xml) or f"wrote {xml}")

    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    names = [model.joint(j).name for j in range(model.njnt)]
    start = data.qpos.copy()
    steps = round(0.5 / model.opt.timestep)
    for _ in range(steps):  # half a second with no motor holding anything
        mujoco.mj_step(model, data)
    print(f"MuJoCo: {model.nbody} bodies, joints {names}; after {data.time:.2f} s free "
          f"the joints moved {np.round(data.qpos - start, 4).tolist()}")

    # hold the pose with the exported motors: a PD loop on each actuated joint
    mujoco.mj_resetData(model, data)
    joint = model.actuator_trnid[:, 0]
    qadr, vadr = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    target = data.qpos[qadr].copy()
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    # gains for a critically damped 5 Hz loop on each joint's own inertia (kg m² or kg)
    omega = 2 * np.pi * 5.0
    kp, kd = inertia[vadr, vadr] * omega**2, 2 * inertia[vadr, vadr] * omega
    worst = np.zeros(model.nu)
    for _ in range(steps * 2):  # one second
        data.ctrl[:] = kp * (target - data.qpos[qadr]) - kd * data.qvel[vadr]
        mujoco.mj_step(model, data)
        worst = np.maximum(worst, np.abs(data.qpos[qadr] - target))
    print(f"held by PD for {data.time:.2f} s: largest error per joint "
          f"{np.round(worst, 5).tolist()}, final effort (N m, N) "
          f"{np.round(data.actuator_force, 3).tolist()}")
    # a PD loop sags under a constant load until kp * error = m g: error = g / omega²
    lift = [model.actuator(k).name for k in range(model.nu)].index("lift")
    print(f"the lift sags {abs(target[lift] - data.qpos[qadr[lift]]):.5f} m; "
          f"g / omega² = {9.81 / omega**2:.5f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
