<?xml version="1.0"?>
<!--
  A planar 4R arm for the tests of redundant arms: four revolute joints about z, one more than
  the planar task has coordinates. Links 1.2, 1.2, 1.0, 0.5 m; masses 1, 1, 0.8, 0.3 kg; izz 0.5,
  0.5, 0.3, 0.1 kg m^2 about each centre of mass, at the link midpoints. "ee" is the tip of link 4.
-->
<robot name="planar_4r">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 0.06 0.04"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 0.06 0.04"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.06 0.04"/></geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="20"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.06 0.04"/></geometry>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link4"/>
    <child link="ee"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
