<?xml version="1.0"?>
<!--
  The paper's planar 3R arm (Izadbakhsh, Nasiri, Menhaj 2023, Section 5).
  Links 2.05, 2.05, 0.5 m; masses 1, 1, 0.3 kg; izz 0.7, 0.5, 0.3 kg m^2
  about each link's centre of mass. The paper gives no centre-of-mass
  position: it is taken at each link's midpoint. Joint axes are z; the arm
  moves in the x-y plane of its base. ixx and iyy do not enter the planar
  dynamics; they are set to a thin rod's values so the inertia is physical.
  The end-effector frame "ee" sits at the tip of link 3, its x axis along it.
-->
<robot name="planar_3r">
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
      <origin xyz="1.025 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.7" iyz="0" izz="0.7"/>
    </inertial>
    <visual>
      <origin xyz="1.025 0 0" rpy="0 0 0"/>
      <geometry><box size="2.05 0.08 0.05"/></geometry>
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
    <origin xyz="2.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="1.025 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="1.025 0 0" rpy="0 0 0"/>
      <geometry><box size="2.05 0.07 0.05"/></geometry>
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
    <origin xyz="2.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.06 0.05"/></geometry>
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
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>
</robot>
