<?xml version="1.0"?>
<!-- A tilted hexarotor carrying a three-joint arm (README.md beside this folder's
     package.xml): an airframe in the style of RotorS descriptions (a base_link, its mass
     on a welded base_link_inertia, six rotor links on continuous joints, an IMU link, a
     mounting plate) and a shoulder pitch, an elbow pitch and a wrist roll ending in a
     gripper and its tool0 frame. Joint 1's axis (base_link's y axis) passes through the
     centre of mass of everything rigidly attached to base_link (the rotors too), which is
     computed below from the parts; base_link's own origin is 2 cm off it.
     Expand with `xacro hexarotor_arm.urdf.xacro [arm_length:=0.3 ...]`. -->
<robot name="hexarotor_arm" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:include filename="$(find drake_aerial_hexarotor_arm)/urdf/macros.xacro"/>

  <!-- The distance from base_link's z axis to each rotor hub (m). -->
  <xacro:arg name="arm_length" default="0.3"/>
  <!-- The tilt of the rotors' thrust axes about base_link's x axis, alternately + and -
       (degrees). -->
  <xacro:arg name="rotor_tilt_deg" default="55"/>
  <!-- The upper arm's and the forearm's lengths (m). -->
  <xacro:arg name="link1_length" default="0.16"/>
  <xacro:arg name="link2_length" default="0.14"/>
  <!-- The arm joints' viscous damping (N m s/rad). -->
  <xacro:arg name="joint_damping" default="0.01"/>
  <!-- How far along joint 1's axis the shoulder sits from the lumped centre of mass (m). -->
  <xacro:arg name="shoulder_offset" default="0.04"/>

  <xacro:property name="arm_length" value="${float(xacro.arg('arm_length'))}"/>
  <xacro:property name="tilt" value="${radians(float(xacro.arg('rotor_tilt_deg')))}"/>
  <xacro:property name="link1_length" value="${float(xacro.arg('link1_length'))}"/>
  <xacro:property name="link2_length" value="${float(xacro.arg('link2_length'))}"/>
  <xacro:property name="damping" value="${float(xacro.arg('joint_damping'))}"/>
  <xacro:property name="shoulder_offset" value="${float(xacro.arg('shoulder_offset'))}"/>

  <!-- The parts rigidly attached to base_link: mass (kg) and centre of mass in
       base_link's frame (m). -->
  <xacro:property name="electronics_mass" value="0.15"/>
  <xacro:property name="electronics_com" value="${[-0.01, 0.005, 0.0]}"/>
  <xacro:property name="airframe_mass" value="1.45"/>
  <xacro:property name="airframe_com" value="${[0.025, 0.0, 0.01]}"/>
  <xacro:property name="imu_mass" value="0.015"/>
  <xacro:property name="imu_xyz" value="${[-0.03, 0.01, 0.04]}"/>
  <xacro:property name="plate_mass" value="0.25"/>
  <xacro:property name="plate_xyz" value="${[0.03, 0.0, -0.05]}"/>
  <!-- The plate's centre of mass in its own frame: its thickness hangs below the mount. -->
  <xacro:property name="plate_com" value="${[0.0, 0.0, -0.003]}"/>
  <xacro:property name="rotor_mass" value="0.005"/>
  <xacro:property name="rotor_height" value="0.035"/>
  <xacro:property name="rotor_angles" value="${[k * pi / 3 for k in python.range(6)]}"/>

  <!-- Their lumped centre of mass (the rotors' at their hubs, on their spin axes). -->
  <xacro:property name="lumped_mass"
                  value="${electronics_mass + airframe_mass + imu_mass + plate_mass + 6 * rotor_mass}"/>
  <xacro:property name="rotor_sums"
                  value="${[python.sum([arm_length * cos(a) for a in rotor_angles]),
                            python.sum([arm_length * sin(a) for a in rotor_angles]),
                            6 * rotor_height]}"/>
  <xacro:property name="com"
                  value="${[(electronics_mass * electronics_com[i] + airframe_mass * airframe_com[i]
                             + imu_mass * imu_xyz[i] + plate_mass * (plate_xyz[i] + plate_com[i])
                             + rotor_mass * rotor_sums[i]) / lumped_mass for i in python.range(3)]}"/>

  <material name="carbon"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="propeller"><color rgba="0.6 0.75 0.9 0.6"/></material>
  <material name="aluminium"><color rgba="0.7 0.72 0.75 1"/></material>
  <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>
  <material name="green"><color rgba="0.1 0.7 0.2 1"/></material>

  <!-- The airframe's reference frame: the flight controller's, on the centre plate. Its
       own inertial is the electronics'; the rest of the airframe's mass is on
       base_link_inertia, as in RotorS. -->
  <link name="base_link">
    <xacro:box_inertial m="${electronics_mass}" x="0.1" y="0.08" z="0.04"
                        xyz="${' '.join(str(v) for v in electronics_com)}"/>
    <visual>
      <geometry><mesh filename="${meshes}/central_body.obj"/></geometry>
      <material name="carbon"/>
    </visual>
    <xacro:rotor_arm_visual angle="${rotor_angles[0]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <xacro:rotor_arm_visual angle="${rotor_angles[1]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <xacro:rotor_arm_visual angle="${rotor_angles[2]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <xacro:rotor_arm_visual angle="${rotor_angles[3]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <xacro:rotor_arm_visual angle="${rotor_angles[4]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <xacro:rotor_arm_visual angle="${rotor_angles[5]}" arm_length="${arm_length}" height="${rotor_height - 0.01}"/>
    <collision>
      <geometry><box size="0.2 0.2 0.07"/></geometry>
    </collision>
  </link>

  <!-- The airframe's mass (frame, motors, battery), its principal axes turned 0.05 rad
       about z. -->
  <link name="base_link_inertia">
    <inertial>
      <origin xyz="${' '.join(str(v) for v in airframe_com)}" rpy="0 0 0.05"/>
      <mass value="${airframe_mass}"/>
      <inertia ixx="0.035" ixy="0" ixz="0" iyy="0.046" iyz="0" izz="0.075"/>
    </inertial>
  </link>
  <joint name="base_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0"/>
  </joint>

  <!-- The IMU, mounted upside down and turned 90 degrees. -->
  <link name="imu_link">
    <xacro:box_inertial m="${imu_mass}" x="0.03" y="0.03" z="0.01"/>
    <visual>
      <geometry><mesh filename="${meshes}/imu.obj"/></geometry>
      <material name="green"/>
    </visual>
  </link>
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="imu_link"/>
    <origin xyz="${' '.join(str(v) for v in imu_xyz)}" rpy="${pi} 0 ${pi / 2}"/>
  </joint>

  <!-- The plate the arm's shoulder bracket is bolted to, under the airframe. -->
  <link name="mounting_plate">
    <xacro:box_inertial m="${plate_mass}" x="0.16" y="0.12" z="0.006"
                        xyz="${' '.join(str(v) for v in plate_com)}"/>
    <visual>
      <origin xyz="${' '.join(str(v) for v in plate_com)}"/>
      <geometry><mesh filename="${meshes}/mounting_plate.obj"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="${' '.join(str(v) for v in plate_com)}"/>
      <geometry><box size="0.16 0.12 0.006"/></geometry>
    </collision>
  </link>
  <joint name="mounting_plate_joint" type="fixed">
    <parent link="base_link"/>
    <child link="mounting_plate"/>
    <origin xyz="${' '.join(str(v) for v in plate_xyz)}"/>
  </joint>

  <!-- Rotors 0 to 5 at 60 degree steps (rotor 0 on +x), tilted alternately by +tilt and
       -tilt; their spins are not in the file (the platform's rotor_spins, or alternating
       from counter-clockwise). -->
  <xacro:rotor index="0" angle="${rotor_angles[0]}" tilt="${tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>
  <xacro:rotor index="1" angle="${rotor_angles[1]}" tilt="${-tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>
  <xacro:rotor index="2" angle="${rotor_angles[2]}" tilt="${tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>
  <xacro:rotor index="3" angle="${rotor_angles[3]}" tilt="${-tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>
  <xacro:rotor index="4" angle="${rotor_angles[4]}" tilt="${tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>
  <xacro:rotor index="5" angle="${rotor_angles[5]}" tilt="${-tilt}" parent="base_link"
               arm_length="${arm_length}" height="${rotor_height}" mass="${rotor_mass}" radius="0.1"/>

  <!-- The arm. Joint 1 pitches about base_link's y axis through the lumped centre of
       mass, its origin shoulder_offset along the axis from it; at zero angles the arm
       points along base_link's x axis. -->
  <link name="upper_arm">
    <xacro:cylinder_x_inertial m="0.12" r="0.016" l="${link1_length}" xyz="${link1_length / 2} 0 0"/>
    <xacro:link_visuals length="${link1_length}" housing_rpy="${pi / 2} 0 0" material="orange"/>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="${com[0]} ${com[1] + shoulder_offset} ${com[2]}"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="4" velocity="6"/>
    <dynamics damping="${damping}" friction="0"/>
  </joint>

  <link name="forearm">
    <xacro:cylinder_x_inertial m="0.09" r="0.016" l="${link2_length}" xyz="${link2_length / 2} 0 0.003"/>
    <xacro:link_visuals length="${link2_length}" housing_rpy="${pi / 2} 0 0" material="orange"/>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="${link1_length} 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="3" velocity="6"/>
    <dynamics damping="${damping}" friction="0"/>
  </joint>

  <link name="wrist">
    <xacro:cylinder_x_inertial m="0.05" r="0.016" l="0.04" xyz="0.02 0 0"/>
    <xacro:link_visuals length="0.04" housing_rpy="0 ${pi / 2} 0" material="carbon"/>
  </link>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="${link2_length} 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" effort="1" velocity="8"/>
    <dynamics damping="${damping}" friction="0"/>
  </joint>

  <!-- The gripper (welded to the wrist) and its tool frame tool0 at the fingertips, its z
       axis along the arm (the tool's approach direction). -->
  <link name="gripper">
    <xacro:box_inertial m="0.03" x="0.04" y="0.05" z="0.02" xyz="0.02 0 0"/>
    <visual>
      <origin xyz="0.02 0 0"/>
      <geometry><box size="0.04 0.05 0.02"/></geometry>
      <material name="green"/>
    </visual>
    <collision>
      <origin xyz="0.02 0 0"/>
      <geometry><box size="0.04 0.05 0.02"/></geometry>
    </collision>
  </link>
  <joint name="gripper_joint" type="fixed">
    <parent link="wrist"/>
    <child link="gripper"/>
    <origin xyz="0.04 0 0"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0_joint" type="fixed">
    <parent link="gripper"/>
    <child link="tool0"/>
    <origin xyz="0.05 0 0" rpy="0 ${pi / 2} 0"/>
  </joint>

</robot>
