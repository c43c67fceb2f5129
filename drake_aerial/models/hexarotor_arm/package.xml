<?xml version="1.0"?>
<package format="2">
  <name>drake_aerial_hexarotor_arm</name>
  <version>0.1.0</version>
  <description>A tilted hexarotor aerial manipulator (xacro) shipped with drake_aerial.</description>
  <maintainer email="drake-aerial@example.invalid">drake_aerial</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>xacro</exec_depend>
</package>
