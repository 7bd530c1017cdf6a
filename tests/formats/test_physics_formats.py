"""Mass and limits through URDF and MJCF: <inertial> in (origin rpy turned) and out,
<limit effort velocity>, MJCF <inertial>, actuator force ranges and gravity; round
trips to 1e-12; a massless part never written with a made-up mass."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from app.dynamics.mass import limb_masses
from app.formats.mjcf import MASS_FLOOR, mjcf_string
from app.formats.urdf import parse_urdf, rpy_matrix, urdf_to_assembly
from app.formats.urdf_export import EFFORT, VELOCITY, assembly_to_urdf
from tests.dynamics.references import bare
from tests.dynamics.robots import massless_link, walker
from tests.helpers import assert_close

TURNED = """<robot name="r">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0.1 -0.2 0.3" rpy="0.4 -0.7 1.1"/>
      <mass value="2.5"/>
      <inertia ixx="0.04" iyy="0.03" izz="0.02" ixy="0.001" ixz="-0.002" iyz="0.003"/>
    </inertial>
  </link>
  <link name="tip"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="bad"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.5" rpy="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="35.5" velocity="2.25"/></joint>
  <joint name="j2" type="continuous"><parent link="arm"/><child link="tip"/>
    <axis xyz="1 0 0"/><limit effort="4" velocity="0"/></joint>
  <joint name="j3" type="fixed"><parent link="arm"/><child link="bad"/></joint>
</robot>"""


def imported():
    return urdf_to_assembly(parse_urdf(TURNED), ".")


def test_urdf_inertial_origin_rpy_is_turned_into_the_link_frame():
    result = imported()
    a = result.assembly
    arm = a.shapes["arm"].inertial
    R = rpy_matrix([0.4, -0.7, 1.1])
    I0 = np.array([[0.04, 0.001, -0.002], [0.001, 0.03, 0.003], [-0.002, 0.003, 0.02]])
    assert arm.mass == 2.5
    assert_close(arm.com, [0.1, -0.2, 0.3], atol=1e-15)
    assert_close(arm.matrix, R @ I0 @ R.T, atol=1e-15)
    # pinocchio reads the same file: its body inertia about the com, in the link frame
    good = TURNED.replace('<joint name="j3" type="fixed"><parent link="arm"/><child link="bad"/>'
                          '</joint>', "")
    good = good[: good.index('<link name="bad">')] + good[good.index('<joint name="j1"'):]
    model = pin.buildModelFromXML(good)
    inertia = model.inertias[model.getJointId("j1")]
    assert_close(inertia.inertia, arm.matrix, atol=1e-12)
    assert_close(inertia.lever, arm.com, atol=1e-12)


def test_a_zero_mass_is_massless_and_a_bad_inertia_a_warning():
    result = imported()
    assert result.assembly.shapes["tip"].inertial is None
    assert result.assembly.shapes["bad"].inertial is None
    assert any(w.startswith("link 'bad': inertial: the inertia breaks the triangle inequality")
               and "imported without its mass (1 kg)" in w for w in result.warnings)
    assert not any("'tip'" in w for w in result.warnings)


def test_urdf_limits_carry_effort_and_velocity():
    a = imported().assembly
    assert (a.limb("arm").effort, a.limb("arm").velocity) == (35.5, 2.25)
    assert (a.limb("tip").effort, a.limb("tip").velocity) == (4.0, None)  # 0: none


def test_urdf_round_trip_keeps_mass_and_limits():
    a = walker()
    back = urdf_to_assembly(parse_urdf(assembly_to_urdf(a)), ".").assembly
    ours, theirs = limb_masses(a, payload=False), limb_masses(back)
    for limb in a.limbs:
        i, j = a.index[limb.name], back.index[limb.name]
        assert theirs.mass[j] == pytest.approx(ours.mass[i], rel=1e-12)
        assert_close(theirs.com[j], ours.com[i], atol=1e-12)
        assert_close(theirs.inertia[j], ours.inertia[i], atol=1e-12)
    assert (back.limb("wrist").effort, back.limb("wrist").velocity) == (12.0, 3.0)
    again = assembly_to_urdf(back)
    assert urdf_to_assembly(parse_urdf(again), ".").assembly.limb("wrist").effort == 12.0
    # a limited joint without figures gets the ones URDF requires; a continuous one none
    assert (back.limb("mast").effort, back.limb("mast").velocity) == (EFFORT, VELOCITY)
    assert (back.limb("knee_l").effort, back.limb("knee_l").velocity) == (None, None)


def test_mjcf_carries_the_masses_gravity_and_effort_to_mujoco():
    a = bare(walker(payload=False)).with_gravity([0.1, 0.2, -3.7])
    text, _ = mjcf_string(a)
    assert 'mass="0.001"' not in text and "boundmass" not in text
    m = mujoco.MjModel.from_xml_string(text)
    assert_close(m.opt.gravity, [0.1, 0.2, -3.7], atol=1e-15)
    masses = limb_masses(a)
    for i, limb in enumerate(a.limbs):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, limb.name)
        assert m.body_mass[b] == pytest.approx(masses.mass[i], rel=1e-12)
        assert_close(m.body_ipos[b], masses.com[i], atol=1e-12)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[b])
        R = R.reshape(3, 3)
        assert_close(R @ np.diag(m.body_inertia[b]) @ R.T, masses.inertia[i], atol=1e-12)
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "wrist")
    assert m.nu == 1 and list(m.actuator_forcerange[k]) == [-12.0, 12.0]


def test_a_massless_moving_body_gets_only_mujocos_floor():
    text, _ = mjcf_string(massless_link())
    assert f'boundmass="{MASS_FLOOR!r}"' in text
    m = mujoco.MjModel.from_xml_string(text)
    assert m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "a")] == MASS_FLOOR
    body_a = text.split('<body name="a"')[1].split("<body")[0]
    assert "<inertial" not in body_a  # the file states no mass for the part


@pytest.mark.parametrize("path", ["panda_description/urdf/panda.urdf",
                                  "baxter_description/urdf/baxter.urdf"])
def test_real_urdfs_keep_their_mass_and_limits_through_our_export(path):
    from app.formats.urdf import read_urdf
    from tests.formats.references import robots_dir

    a = read_urdf(robots_dir() / path).assembly
    back = urdf_to_assembly(parse_urdf(assembly_to_urdf(bare(a))), ".").assembly
    ours, theirs = limb_masses(a), limb_masses(back)
    for limb in a.limbs:
        i, j = a.index[limb.name], back.index[limb.name]
        assert theirs.mass[j] == pytest.approx(ours.mass[i], rel=1e-12, abs=1e-300)
        assert_close(theirs.com[j], ours.com[i], atol=1e-12)
        assert_close(theirs.inertia[j], ours.inertia[i], atol=1e-12)
        if limb.moves and limb.limits is not None:
            assert back.limb(limb.name).effort == limb.effort
            assert back.limb(limb.name).velocity == limb.velocity
    assert sum(lb.effort is not None for lb in a.limbs) >= 7
