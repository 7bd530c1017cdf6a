<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="finger_gap" value="0.02"/>
  <!-- a link on a revolute joint; the block parameter is the joint's origin -->
  <xacro:macro name="segment" params="name parent length axis rpy lower upper **origin">
    <link name="${name}">
      <visual>
        <origin xyz="0 0 ${length / 2}" rpy="${rpy}"/>
        <geometry><cylinder radius="${length / 10}" length="${length}"/></geometry>
      </visual>
    </link>
    <joint name="${name}_joint" type="revolute">
      <parent link="${parent}"/><child link="${name}"/>
      <xacro:insert_block name="origin"/>
      <axis xyz="${axis}"/>
      <limit lower="${lower}" upper="${upper}" effort="10" velocity="1"/>
    </joint>
  </xacro:macro>
  <xacro:macro name="finger" params="name parent side reach leader:=''">
    <link name="${name}_finger">
      <visual><geometry><box size="0.01 0.01 0.05"/></geometry></visual>
    </link>
    <joint name="${name}_finger_joint" type="prismatic">
      <parent link="${parent}"/><child link="${name}_finger"/>
      <origin xyz="${side * finger_gap} 0 ${reach}" rpy="0 0 ${0 if side > 0 else pi}"/>
      <axis xyz="1 0 0"/>
      <limit lower="0" upper="${finger_gap * 2}" effort="5" velocity="0.1"/>
      <xacro:if value="${side &lt; 0 and leader != ''}">
        <mimic joint="${leader}" multiplier="1" offset="0"/>
      </xacro:if>
    </joint>
  </xacro:macro>
</robot>
