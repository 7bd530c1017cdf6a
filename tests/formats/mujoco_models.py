"""MJCF models the tests and bench.mjcf_import_frames read, and how they are posed: random
qpos (hinges and slides within their ranges, balls any unit quaternion, free joints
where the file puts them, joint couplings applied) and MuJoCo's frames beside ours."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pybullet_data

from app.engine.pose import limb_transforms
from app.formats.mjcf_import import joint_values

DATA = Path(__file__).parents[1] / "data" / "mjcf"
ROBOT = DATA / "robot.xml"
MUJOCO_TEST = Path(mujoco.__file__).parent / "testdata" / "model.xml"
PYBULLET = Path(pybullet_data.getDataPath()) / "mjcf"
MODELS = [ROBOT, MUJOCO_TEST] + [PYBULLET / f"{n}.xml" for n in (
    "ant", "humanoid", "humanoid_symmetric_no_ground", "inverted_double_pendulum",
    "inverted_pendulum", "pusher", "reacher", "striker", "thrower", "capsule_fromtoX")]
_J = mujoco.mjtJoint


def random_qpos(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """Hinges and slides within their ranges (a turn / half a metre each way without),
    balls any unit quaternion, free joints at qpos0; joint couplings applied."""
    q = model.qpos0.copy()
    for j in range(model.njnt):
        adr, kind = model.jnt_qposadr[j], int(model.jnt_type[j])
        if kind in (int(_J.mjJNT_HINGE), int(_J.mjJNT_SLIDE)):  # (an enum is not `in` a
            # tuple of numpy ints, nor a numpy int in a tuple of enums: compare ints)
            wide = np.pi if kind == int(_J.mjJNT_HINGE) else 0.5
            lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-wide, wide)
            q[adr] = rng.uniform(lo, hi)
        elif kind == int(_J.mjJNT_BALL):
            v = rng.normal(size=4)
            q[adr : adr + 4] = v / np.linalg.norm(v)
    for e in range(model.neq):
        if int(model.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT) and model.eq_obj2id[e] >= 0:
            a1, a2 = model.jnt_qposadr[model.eq_obj1id[e]], model.jnt_qposadr[model.eq_obj2id[e]]
            c = model.eq_data[e]
            x = q[a2] - model.qpos0[a2]
            q[a1] = model.qpos0[a1] + c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3 + c[4] * x**4
    return q


def posed(imported, qpos):
    """(MjData after mj_kinematics at qpos, our (L, 4, 4) at the same joint values)."""
    m, a = imported.model, imported.assembly
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    values = joint_values(imported, qpos)
    q = np.array([values.get(n, a.limb(n).value) for n in a.joint_names])
    return d, limb_transforms(a, q)


def body_limb(model, b: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
