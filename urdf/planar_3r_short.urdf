<?xml version="1.0"?>
<!--
  A second planar 3R arm, shorter and heavier at the shoulder than the
  paper's, for trying cooppin with other arms (scenarios/short_arms.toml).
  Links 1.6, 1.4, 0.4 m; masses 1.5, 1.0, 0.4 kg; izz = m l^2 / 12
  (0.32, 0.163333, 0.005333 kg m^2, thin rods) about each link's midpoint.
  Joint axes are z. The end-effector frame "ee" sits at the tip of link 3.
-->
<robot name="planar_3r_short">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.45 0.85 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.55 0.10 1"/></material>
  <material name="joint_dark"><color rgba="0.10 0.10 0.10 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00375" ixy="0" ixz="0" iyy="0.32" iyz="0" izz="0.32"/>
    </inertial>
    <visual>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <geometry><box size="1.6 0.08 0.05"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.08"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.7 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.163333" iyz="0" izz="0.163333"/>
    </inertial>
    <visual>
      <origin xyz="0.7 0 0" rpy="0 0 0"/>
      <geometry><box size="1.4 0.07 0.05"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.08"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.005333" iyz="0" izz="0.005333"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.06 0.05"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>
</robot>
