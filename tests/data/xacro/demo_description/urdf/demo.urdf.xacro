<?xml version="1.0"?>
<!-- macros, properties, math, conditionals, includes, args and $(find) -->
<robot name="demo" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="arm_length" default="0.4"/>
  <xacro:arg name="use_gripper" default="true"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="tilt_deg" default="15"/>

  <xacro:include filename="$(find demo_description)/urdf/macros.xacro"/>
  <xacro:property name="joints" value="${xacro.load_yaml('$(find demo_description)/config/joints.yaml')}"/>
  <xacro:property name="L" value="$(arg arm_length)"/>
  <xacro:property name="tilt" value="${radians($(arg tilt_deg))}"/>
  <xacro:property name="P" value="$(arg prefix)"/>

  <link name="${P}base">
    <visual><geometry><mesh filename="package://demo_description/meshes/link.stl" scale="2 2 1"/></geometry></visual>
  </link>
  <xacro:segment name="${P}upper" parent="${P}base" length="${L}" axis="0 1 0"
                 rpy="0 ${tilt} ${pi/6}" lower="${joints['shoulder']['lower']}" upper="${joints['shoulder']['upper']}">
    <origin xyz="0 0 ${0.1 + 0.05}" rpy="0 0 0"/>
  </xacro:segment>
  <xacro:segment name="${P}fore" parent="${P}upper" length="${L * 0.75}" axis="1 0 0"
                 rpy="${-tilt} 0 0" lower="${-pi/2}" upper="${pi/2}">
    <origin xyz="0 0 ${L}" rpy="0 ${sin(tilt) * 0.1} 0"/>
  </xacro:segment>
  <xacro:if value="$(arg use_gripper)">
    <xacro:finger name="${P}left" parent="${P}fore" side="1" reach="${L * 0.75}"/>
    <xacro:finger name="${P}right" parent="${P}fore" side="-1" reach="${L * 0.75}"
                  leader="${P}left_finger_joint"/>
  </xacro:if>
  <xacro:unless value="$(arg use_gripper)">
    <link name="${P}tool"/>
    <joint name="${P}tool_joint" type="fixed">
      <parent link="${P}fore"/><child link="${P}tool"/>
      <origin xyz="0 0 ${L * 0.75}" rpy="${pi} 0 0"/>
    </joint>
  </xacro:unless>
</robot>
