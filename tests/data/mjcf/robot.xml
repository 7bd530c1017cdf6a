<!-- A hand-written MuJoCo model for the import tests: defaults and classes, an
     include, degree angles, eulerseq, fromto, meshdir, several joints in one body,
     a free root, a ball joint, a plane, slides, refs, actuators, a coupling. -->
<mujoco model="test robot">
  <compiler angle="degree" eulerseq="zyx" meshdir="assets" autolimits="true"/>
  <option gravity="0 0 -9.5"/>
  <default>
    <joint damping="0.1"/>
    <geom rgba="0.2 0.4 0.6 1" density="1000"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" rgba="0.9 0.1 0.1 1"/>
    </default>
    <default class="knee">
      <joint type="hinge" axis="0 1 0" range="-90 45"/>
    </default>
  </default>
  <asset>
    <mesh name="wedge" file="wedge.stl" scale="1 2 0.5"/>
    <mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <geom name="post" type="box" size="0.05 0.05 0.2" pos="1 1 0.2"/>
    <body name="base" pos="0 0 0.5" euler="30 10 5">
      <freejoint name="float"/>
      <geom type="box" size="0.2 0.1 0.05"/>
      <include file="parts/leg.xml"/>
      <body name="arm" pos="-0.2 0 0.05" quat="0.9 0.1 0.3 0.2">
        <joint name="arm_yaw" type="hinge" axis="0 0 1" pos="0.01 0 0" ref="20" range="-170 170"/>
        <joint name="arm_pitch" type="hinge" axis="1 1 0" pos="0 0.02 0"/>
        <joint name="arm_slide" type="slide" axis="0 0 1" range="-0.1 0.3" ref="0.05"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
        <geom class="visual" type="mesh" mesh="wedge" pos="0 0 0.15" euler="0 90 0"/>
        <geom type="mesh" mesh="wedge" pos="0 0 0.15" euler="0 90 0" group="3"/>
        <body name="wrist" pos="0 0 0.3" xyaxes="0 1 0 -1 0 0">
          <joint name="wrist_ball" type="ball" pos="0 0 0.01"/>
          <geom type="ellipsoid" size="0.03 0.02 0.04"/>
          <geom type="mesh" mesh="tetra"/>
          <body name="finger_a" pos="0.02 0 0.05">
            <joint name="finger_a" type="slide" axis="1 0 0" range="0 0.04"/>
            <geom type="cylinder" fromto="0 0 0 0 0 0.05" size="0.005"/>
          </body>
          <body name="finger_b" pos="-0.02 0 0.05">
            <joint name="finger_b" type="slide" axis="-1 0 0" range="0 0.04"/>
            <geom type="sphere" size="0.01"/>
          </body>
          <body name="tool" pos="0 0 0.1" axisangle="1 0 0 45"/>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="base" body2="wrist"/>
  </contact>
  <equality>
    <joint joint1="finger_b" joint2="finger_a" polycoef="0.001 1 0 0 0"/>
  </equality>
  <actuator>
    <motor joint="arm_yaw" ctrlrange="-1 1" gear="50"/>
    <position joint="arm_pitch" kp="100" forcerange="-30 20"/>
    <motor joint="hip" ctrlrange="-2 2" gear="10"/>
  </actuator>
</mujoco>
