<?xml version="1.0"?>
<!-- Written for the tests: a wheeled rover (continuous wheels, a steering joint with a
     mimic, fixed sensor frames with rpy) whose chassis mesh is found through
     package://urdf/meshes/... (this folder is named urdf), and a lidar mesh that is
     missing. -->
<robot name="test_rover">
  <link name="base_footprint"/>
  <link name="chassis">
    <visual><geometry><mesh filename="package://urdf/meshes/chassis.stl" scale="1 1 1"/></geometry></visual>
    <visual><origin xyz="0.15 0 0.08" rpy="0 0 0"/><geometry><mesh filename="package://rover/meshes/lidar.stl"/></geometry></visual>
    <visual><origin xyz="-0.1 0 0.07" rpy="0 0.2 0"/><geometry><box size="0.1 0.1 0.04"/></geometry></visual>
  </link>
  <link name="left_wheel">
    <visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></visual>
  </link>
  <link name="right_wheel">
    <visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></visual>
  </link>
  <link name="left_steer"/>
  <link name="right_steer"/>
  <link name="front_left_wheel"/>
  <link name="front_right_wheel"/>
  <link name="camera"/>
  <link name="camera_optical"/>
  <joint name="base_joint" type="fixed">
    <origin xyz="0 0 0.1"/>
    <parent link="base_footprint"/><child link="chassis"/>
  </joint>
  <joint name="left_wheel_joint" type="continuous">
    <origin xyz="-0.15 0.18 0"/>
    <parent link="chassis"/><child link="left_wheel"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="right_wheel_joint" type="continuous">
    <origin xyz="-0.15 -0.18 0" rpy="0 0 3.141592653589793"/>
    <parent link="chassis"/><child link="right_wheel"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="left_steer_joint" type="revolute">
    <origin xyz="0.15 0.16 0"/>
    <parent link="chassis"/><child link="left_steer"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="2" velocity="1"/>
  </joint>
  <joint name="right_steer_joint" type="revolute">
    <origin xyz="0.15 -0.16 0"/>
    <parent link="chassis"/><child link="right_steer"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="2" velocity="1"/>
    <mimic joint="left_steer_joint" multiplier="0.9" offset="0"/>
  </joint>
  <joint name="front_left_wheel_joint" type="continuous">
    <origin xyz="0 0.02 0"/>
    <parent link="left_steer"/><child link="front_left_wheel"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="front_right_wheel_joint" type="continuous">
    <origin xyz="0 -0.02 0"/>
    <parent link="right_steer"/><child link="front_right_wheel"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <origin xyz="0.2 0 0.1" rpy="0 0.3 0"/>
    <parent link="chassis"/><child link="camera"/>
  </joint>
  <joint name="camera_optical_joint" type="fixed">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
    <parent link="camera"/><child link="camera_optical"/>
  </joint>
</robot>
