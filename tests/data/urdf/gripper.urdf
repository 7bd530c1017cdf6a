<?xml version="1.0"?>
<!-- Written for the tests: a wrist and a parallel gripper whose right finger mimics
     the left one (multiplier -1, an offset), and a tool frame on a fixed joint. -->
<robot name="test_gripper">
  <material name="grey"><color rgba="0.5 0.5 0.55 1"/></material>
  <link name="mount">
    <visual><geometry><cylinder radius="0.04" length="0.02"/></geometry><material name="grey"/></visual>
  </link>
  <link name="wrist">
    <visual><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><box size="0.06 0.12 0.06"/></geometry></visual>
  </link>
  <link name="left_finger"/>
  <link name="right_finger"/>
  <link name="tool"/>
  <joint name="wrist_roll" type="revolute">
    <origin xyz="0 0 0.01" rpy="0 0 0.3"/>
    <parent link="mount"/><child link="wrist"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="5" velocity="2"/>
  </joint>
  <joint name="finger_joint" type="prismatic">
    <origin xyz="0 0.02 0.07" rpy="0 0 0"/>
    <parent link="wrist"/><child link="left_finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <joint name="finger_mimic" type="prismatic">
    <origin xyz="0 -0.02 0.07" rpy="0 0 3.141592653589793"/>
    <parent link="wrist"/><child link="right_finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger_joint" multiplier="1" offset="0.001"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0 0.12" rpy="3.141592653589793 0 1.5707963267948966"/>
    <parent link="wrist"/><child link="tool"/>
  </joint>
</robot>
