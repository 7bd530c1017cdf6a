"""Independent inverse dynamics for the tests: pinocchio (RNEA, CRBA, gravity) on a
URDF and MuJoCo (``mj_inverse``, the full mass matrix, the bias at rest) on the MJCF
export, with the joint vectors of an assembly mapped onto theirs (a mimic set from
its leader, its torque carried back by the multiplier)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from app.dynamics.tree import Tree
from app.engine.model import Assembly, Shape
from app.formats.mjcf import joint_name as mjcf_joint_name
from app.formats.mjcf import mjcf_string


def moving_states(tree: Tree, q, qd, qdd):
    """(n, K) values, rates and accelerations of every moving joint (mimics too)."""
    E = tree.selection()
    return q[:, tree.source] * tree.gain + tree.offset, qd @ E.T, qdd @ E.T


def pinocchio_dynamics(model: pin.Model, assembly: Assembly, tree: Tree, names: dict[str, str],
                       q, qd, qdd, gravity, payload: bool = False):
    """tau (n, J), M (n, J, J) and g (n, J) by pinocchio; ``names`` limb -> URDF joint.
    With ``payload`` each limb's payload is added to its link's body as a point mass."""
    model = model.copy()
    model.gravity.linear = np.asarray(gravity, dtype=float)
    if payload:
        for limb in assembly.limbs:
            if limb.payload is None:
                continue
            frame = model.frames[model.getFrameId(limb.name, pin.BODY)]
            c = frame.placement.act(np.asarray(limb.payload.com))
            model.inertias[frame.parentJoint] += pin.Inertia(limb.payload.mass, c,
                                                             np.zeros((3, 3)))
    data = model.createData()
    ids = [model.getJointId(names[assembly.limbs[i].name]) for i in tree.limb]
    E = tree.selection()
    qK, qdK, qddK = moving_states(tree, q, qd, qdd)
    n = len(q)
    tau, M, g = np.zeros((n, tree.free)), np.zeros((n, tree.free, tree.free)), \
        np.zeros((n, tree.free))
    v_of = [model.joints[j].idx_v for j in ids]
    for s in range(n):
        Q, V, A = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
        for k, j in enumerate(ids):
            joint = model.joints[j]
            if joint.nq == 2:  # continuous: cos, sin
                Q[joint.idx_q : joint.idx_q + 2] = np.cos(qK[s, k]), np.sin(qK[s, k])
            else:
                Q[joint.idx_q] = qK[s, k]
            V[joint.idx_v], A[joint.idx_v] = qdK[s, k], qddK[s, k]
        t = pin.rnea(model, data, Q, V, A)
        Mf = pin.crba(model, data, Q)
        Mf = np.triu(Mf) + np.triu(Mf, 1).T
        gf = pin.computeGeneralizedGravity(model, data, Q)
        tau[s] = t[v_of] @ E
        M[s] = E.T @ Mf[np.ix_(v_of, v_of)] @ E
        g[s] = gf[v_of] @ E
    return tau, M, g


def bare(assembly: Assembly) -> Assembly:
    """The same robot without its parts' meshes (the mass stays: explicit inertials)."""
    return assembly.with_shapes({
        k: Shape.create(k, s.points, s.lines, s.color, (), inertial=s.inertial)
        for k, s in assembly.shapes.items()
    })


def mujoco_dynamics(assembly: Assembly, tree: Tree, q, qd, qdd):
    """tau (n, J), M (n, J, J) and g (n, J) by MuJoCo on the MJCF export (constraints,
    i.e. the mimics' equalities and the limits, switched off: the rigid bodies alone)."""
    text, files = mjcf_string(assembly)
    assert not files, "give MuJoCo a robot without mesh files (see bare)"
    m = mujoco.MjModel.from_xml_string(text)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, mjcf_joint_name(assembly, int(i)))
           for i in tree.limb]
    qa, va = m.jnt_qposadr[ids], m.jnt_dofadr[ids]
    E = tree.selection()
    qK, qdK, qddK = moving_states(tree, q, qd, qdd)
    n = len(q)
    tau, M, g = np.zeros((n, tree.free)), np.zeros((n, tree.free, tree.free)), \
        np.zeros((n, tree.free))
    full = np.zeros((m.nv, m.nv))
    for s in range(n):
        d.qpos[qa], d.qvel[va], d.qacc[va] = qK[s], qdK[s], qddK[s]
        mujoco.mj_inverse(m, d)
        tau[s] = d.qfrc_inverse[va] @ E
        mujoco.mj_fullM(m, d, full)
        M[s] = E.T @ full[np.ix_(va, va)] @ E
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        g[s] = d.qfrc_bias[va] @ E
    return tau, M, g
