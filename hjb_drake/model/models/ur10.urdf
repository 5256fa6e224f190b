<?xml version="1.0"?>
<!--
  UR10 (CB-series) arm for hjb_drake.

  Kinematics: published UR10 standard Denavit-Hartenberg parameters
    d     = [0.1273, 0, 0, 0.163941, 0.1157, 0.0922] m
    a     = [0, -0.612, -0.5723, 0, 0, 0] m
    alpha = [pi/2, 0, 0, pi/2, -pi/2, 0], theta offsets = 0
    T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
  Link i's frame is DH frame i-1 rotated by q_i about its z axis, so every
  revolute joint turns about local z.  The constant part Tz(d_i) Tx(a_i)
  Rx(alpha_i) is the origin (xyz="a_i 0 d_i", rpy="alpha_i 0 0") of the next
  joint; the last one (i = 6) is the origin of the fixed joint to tool0, so
  X_base_tool0(q) equals the DH product T_01 ... T_56 exactly.
  "base" is the UR controller base frame (no world link; weld it in code).

  Collision / visual geometry: primitives only (cylinders), placed where the
  physical UR10 bodies are.  The upper-arm tube runs parallel to the DH line
  a2 but offset by 0.220941 m along the J2/J3 axes (shoulder offset), the
  forearm tube by 0.049041 m (shoulder offset - elbow offset 0.1719); the
  remaining d4 - 0.049041 m to the J5 axis is the wrist-1 housing.  Each
  joint housing is a cylinder coaxial with its joint axis.

  Inertia: each link (mass from the published UR10 values) is modelled as a
  solid, uniform cylinder: radius r and length L of the link's main body
  (the tube for the upper arm and forearm, the joint housing otherwise), with
  the centre of mass at the cylinder centre; I_axis = m r^2 / 2,
  I_perp = m (3 r^2 + L^2) / 12, expressed in link-frame axes.
  Gains are not set here; damping is zero.
-->
<robot name="ur10">
  <material name="ur_grey">
    <color rgba="0.75 0.75 0.78 1.0"/>
  </material>
  <material name="ur_blue">
    <color rgba="0.30 0.55 0.80 1.0"/>
  </material>

  <link name="base">
    <!-- inertia: solid cylinder r=0.075 L=0.05 along link z -->
    <inertial>
      <origin xyz="0.0 0.0 0.025" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00645833333" ixy="0" ixz="0" iyy="0.00645833333" iyz="0" izz="0.01125"/>
    </inertial>
    <visual name="base_housing_visual">
      <origin xyz="0.0 0.0 0.025" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.05"/>
      </geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="base_housing">
      <origin xyz="0.0 0.0 0.025" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.05"/>
      </geometry>
    </collision>
  </link>

  <link name="shoulder_link">
    <!-- inertia: solid cylinder r=0.075 L=0.235941 along link y -->
    <inertial>
      <origin xyz="0.0 -0.0429705 0.1273" rpy="0 0 0"/>
      <mass value="7.1"/>
      <inertia ixx="0.042921367" ixy="0" ixz="0" iyy="0.01996875" iyz="0" izz="0.042921367"/>
    </inertial>
    <visual name="shoulder_pan_housing_visual">
      <origin xyz="0.0 0.0 0.08865" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.0773"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="shoulder_pan_housing">
      <origin xyz="0.0 0.0 0.08865" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.0773"/>
      </geometry>
    </collision>
    <visual name="shoulder_lift_housing_visual">
      <origin xyz="0.0 -0.0429705 0.1273" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.235941"/>
      </geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_lift_housing">
      <origin xyz="0.0 -0.0429705 0.1273" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.235941"/>
      </geometry>
    </collision>
  </link>

  <link name="upper_arm_link">
    <!-- inertia: solid cylinder r=0.06 L=0.612 along link x -->
    <inertial>
      <origin xyz="-0.306 0.0 0.220941" rpy="0 0 0"/>
      <mass value="12.7"/>
      <inertia ixx="0.02286" ixy="0" ixz="0" iyy="0.4078224" iyz="0" izz="0.4078224"/>
    </inertial>
    <visual name="upper_arm_shoulder_housing_visual">
      <origin xyz="0.0 0.0 0.220941" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.12"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_shoulder_housing">
      <origin xyz="0.0 0.0 0.220941" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.075" length="0.12"/>
      </geometry>
    </collision>
    <visual name="upper_arm_tube_visual">
      <origin xyz="-0.306 0.0 0.220941" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.612"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_tube">
      <origin xyz="-0.306 0.0 0.220941" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.612"/>
      </geometry>
    </collision>
    <visual name="upper_arm_elbow_housing_visual">
      <origin xyz="-0.612 0.0 0.220941" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_elbow_housing">
      <origin xyz="-0.612 0.0 0.220941" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
    </collision>
  </link>

  <link name="forearm_link">
    <!-- inertia: solid cylinder r=0.045 L=0.5723 along link x -->
    <inertial>
      <origin xyz="-0.28615 0.0 0.049041" rpy="0 0 0"/>
      <mass value="4.27"/>
      <inertia ixx="0.004323375" ixy="0" ixz="0" iyy="0.118706815" iyz="0" izz="0.118706815"/>
    </inertial>
    <visual name="forearm_elbow_housing_visual">
      <origin xyz="0.0 0.0 0.082491" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.1569"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_elbow_housing">
      <origin xyz="0.0 0.0 0.082491" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.06" length="0.1569"/>
      </geometry>
    </collision>
    <visual name="forearm_tube_visual">
      <origin xyz="-0.28615 0.0 0.049041" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.5723"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_tube">
      <origin xyz="-0.28615 0.0 0.049041" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.5723"/>
      </geometry>
    </collision>
  </link>

  <link name="wrist_1_link">
    <!-- inertia: solid cylinder r=0.045 L=0.1149 along link z -->
    <inertial>
      <origin xyz="0.0 0.0 0.061491" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.003212835" ixy="0" ixz="0" iyy="0.003212835" iyz="0" izz="0.002025"/>
    </inertial>
    <visual name="wrist_1_housing_visual">
      <origin xyz="0.0 0.0 0.061491" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1149"/>
      </geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_housing">
      <origin xyz="0.0 0.0 0.061491" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1149"/>
      </geometry>
    </collision>
  </link>

  <link name="wrist_2_link">
    <!-- inertia: solid cylinder r=0.045 L=0.1157 along link z -->
    <inertial>
      <origin xyz="0.0 0.0 0.01285" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00324358167" ixy="0" ixz="0" iyy="0.00324358167" iyz="0" izz="0.002025"/>
    </inertial>
    <visual name="wrist_2_housing_visual">
      <origin xyz="0.0 0.0 0.01285" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1157"/>
      </geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_housing">
      <origin xyz="0.0 0.0 0.01285" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1157"/>
      </geometry>
    </collision>
  </link>

  <link name="wrist_3_link">
    <!-- inertia: solid cylinder r=0.045 L=0.1372 along link z -->
    <inertial>
      <origin xyz="0.0 0.0 0.0236" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000757339717" ixy="0" ixz="0" iyy="0.000757339717" iyz="0" izz="0.0003695625"/>
    </inertial>
    <visual name="wrist_3_housing_visual">
      <origin xyz="0.0 0.0 0.0236" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1372"/>
      </geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="wrist_3_housing">
      <origin xyz="0.0 0.0 0.0236" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.045" length="0.1372"/>
      </geometry>
    </collision>
  </link>

  <!-- Flange frame; massless, welded to wrist_3_link. -->
  <link name="tool0"/>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base"/>
    <child link="shoulder_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330.0" velocity="2.0943951023931953"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0.0 0.0 0.1273" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330.0" velocity="2.0943951023931953"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.612 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.141592653589793"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.5723 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54.0" velocity="3.141592653589793"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0.0 0.0 0.163941" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54.0" velocity="3.141592653589793"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0.0 0.0 0.1157" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="54.0" velocity="3.141592653589793"/>
    <dynamics damping="0.0"/>
  </joint>

  <joint name="wrist_3-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0.0 0.0 0.0922" rpy="0.0 0.0 0.0"/>
  </joint>

  <transmission name="shoulder_pan_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_pan_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="shoulder_lift_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_lift_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_1_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_2_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_3_joint_actuator">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
