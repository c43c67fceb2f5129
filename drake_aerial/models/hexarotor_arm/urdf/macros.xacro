<?xml version="1.0"?>
<!-- Macros of the hexarotor arm: the inertials of solid boxes and cylinders, a rotor
     (a link on a continuous joint, its thrust axis the joint's axis: the rotor frame's
     z axis) and a rotor arm's visual on the airframe. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:property name="meshes" value="$(find drake_aerial_hexarotor_arm)/meshes"/>

  <!-- A solid box of mass m and sides x, y, z about its centre at `xyz` (link frame). -->
  <xacro:macro name="box_inertial" params="m x y z xyz:='0 0 0' rpy:='0 0 0'">
    <inertial>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <mass value="${m}"/>
      <inertia ixx="${m * (y * y + z * z) / 12}" ixy="0" ixz="0"
               iyy="${m * (x * x + z * z) / 12}" iyz="0"
               izz="${m * (x * x + y * y) / 12}"/>
    </inertial>
  </xacro:macro>

  <!-- A solid cylinder of mass m, radius r and length l along the link frame's x axis,
       its centre at `xyz`. -->
  <xacro:macro name="cylinder_x_inertial" params="m r l xyz">
    <inertial>
      <origin xyz="${xyz}"/>
      <mass value="${m}"/>
      <inertia ixx="${m * r * r / 2}" ixy="0" ixz="0"
               iyy="${m * (3 * r * r + l * l) / 12}" iyz="0"
               izz="${m * (3 * r * r + l * l) / 12}"/>
    </inertial>
  </xacro:macro>

  <!-- Rotor `index` at angle `angle` (rad) about the airframe's z axis, `arm_length` from
       the base_link origin and `height` above it, its thrust axis tilted by `tilt` (rad)
       about the base_link's x axis: direction (0, -sin(tilt), cos(tilt)), in the y-z
       plane, span(z1, z1_perp) of the arm's joint 1. -->
  <xacro:macro name="rotor" params="index angle tilt parent arm_length height mass radius">
    <link name="rotor_${index}">
      <inertial>
        <mass value="${mass}"/>
        <!-- A thin disc about its axis z. -->
        <inertia ixx="${mass * radius * radius / 4}" ixy="0" ixz="0"
                 iyy="${mass * radius * radius / 4}" iyz="0"
                 izz="${mass * radius * radius / 2}"/>
      </inertial>
      <visual>
        <geometry><mesh filename="${meshes}/propeller.obj"/></geometry>
        <material name="propeller"/>
      </visual>
      <collision>
        <geometry><mesh filename="${meshes}/propeller_collision.dae"/></geometry>
      </collision>
    </link>
    <joint name="rotor_${index}_joint" type="continuous">
      <parent link="${parent}"/>
      <child link="rotor_${index}"/>
      <origin xyz="${arm_length * cos(angle)} ${arm_length * sin(angle)} ${height}"
              rpy="${tilt} 0 0"/>
      <axis xyz="0 0 1"/>
    </joint>
  </xacro:macro>

  <!-- The tube from the airframe's centre to rotor `angle`'s hub, a visual of the link it
       is called in. -->
  <xacro:macro name="rotor_arm_visual" params="angle arm_length height">
    <visual>
      <origin xyz="${arm_length / 2 * cos(angle)} ${arm_length / 2 * sin(angle)} ${height}"
              rpy="0 ${pi / 2} ${angle}"/>
      <geometry><mesh filename="${meshes}/rotor_arm.obj" scale="1 1 ${arm_length}"/></geometry>
      <material name="carbon"/>
    </visual>
  </xacro:macro>

  <!-- An arm link of length `length` along its frame's x axis: its tube and the housing
       of the joint at its origin (about the frame's `housing_rpy`-turned z axis). -->
  <xacro:macro name="link_visuals" params="length housing_rpy material">
    <visual>
      <origin xyz="${length / 2} 0 0" rpy="0 ${pi / 2} 0"/>
      <geometry><mesh filename="${meshes}/link.obj" scale="1 1 ${length}"/></geometry>
      <material name="${material}"/>
    </visual>
    <visual>
      <origin rpy="${housing_rpy}"/>
      <geometry><mesh filename="${meshes}/joint.obj"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="${length / 2} 0 0" rpy="0 ${pi / 2} 0"/>
      <geometry><cylinder radius="0.016" length="${length}"/></geometry>
    </collision>
  </xacro:macro>

</robot>
