<?xml version="1.0"?>
<!-- Written for the tests: an arm whose joint origins turn every way (pitch at and
     near gimbal lock, a half-turn yaw, axes off the coordinate axes, a prismatic
     joint along a slanted axis) and a two-branch tree. -->
<robot name="test_twisted">
  <link name="base"/>
  <link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="l5"/><link name="l6"/><link name="branch"/><link name="tip"/>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.3" rpy="0.1 -0.2 0.3"/>
    <parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <origin xyz="0.1 0.02 0.2" rpy="0 1.5707963267948966 0"/>
    <parent link="l1"/><child link="l2"/>
    <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="revolute">
    <origin xyz="0.3 0 0" rpy="2.0 1.57079632 -1.0"/>
    <parent link="l2"/><child link="l3"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j4" type="continuous">
    <origin xyz="0.25 -0.05 0.01" rpy="0 0 3.14159265"/>
    <parent link="l3"/><child link="l4"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="j5" type="prismatic">
    <origin xyz="0 0.1 0" rpy="-0.7 0.4 2.5"/>
    <parent link="l4"/><child link="l5"/>
    <axis xyz="0 0.6 -0.8"/><limit lower="-0.1" upper="0.3" effort="1" velocity="1"/>
  </joint>
  <joint name="j6" type="revolute">
    <origin xyz="0.05 0.05 0.05" rpy="3.141592653589793 0 0"/>
    <parent link="l5"/><child link="l6"/>
    <axis xyz="0 0 -1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <origin xyz="0 0 0.08" rpy="1.2 -1.5707963267948966 0.4"/>
    <parent link="l6"/><child link="tip"/>
  </joint>
  <joint name="branch_joint" type="revolute">
    <origin xyz="-0.1 0 0.1" rpy="0 -1.5707963 3.1"/>
    <parent link="l1"/><child link="branch"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
