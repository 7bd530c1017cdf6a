<?xml version="1.0"?>
<package format="3">
  <name>demo_description</name>
  <version>0.1.0</version>
  <description>A hand-written xacro robot for robot-builder's import tests.</description>
  <maintainer email="tests@example.com">tests</maintainer>
  <license>MIT</license>
</package>
