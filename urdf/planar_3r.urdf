<?xml version="1.0"?>
<!--
  The planar arm of Evain, Rognant, Alazard, Mignot (IFAC World Congress 2017), section 2:
  three revolute joints about z with relative angles, three links of 0.4 m (reach 1.2 m),
  controlled output = end-effector position (x, y) in the plane.

  Physical values (the paper gives none besides the lengths; spec/procedure.md section 0):
  - each link is a uniform rod of length l = 0.4 m and mass m = 1 kg, centre of mass at l/2;
  - I_zz = I_yy = m l^2 / 12 = 1 * 0.16 / 12 = 0.0133333 kg m^2 about the link centre;
    I_xx (about the rod's own axis) = m r^2 / 2 for a rod of radius r = 0.02 m: 2e-4 kg m^2;
  - the plane of motion is horizontal: the joint axes are parallel to gravity (-z), so gravity
    does no work and the generalised gravity torques are zero;
  - joint limits +-2 pi rad: wide enough never to interfere with the manoeuvres (revolute, not
    continuous, so that q is the plain angle); velocity limit 10 rad/s (used only by the
    rate-limited "qp" allocator), effort 100 N m (not enforced anywhere).
  - frame "ee" is the end effector, at the tip of link 3.
-->
<robot name="planar_3r">
  <material name="grey"><color rgba="0.6 0.6 0.65 1.0"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.8 1.0"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1.0"/></material>

  <link name="base_link">
    <visual>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- joint 1: at the base, about z -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" velocity="10.0" effort="100.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <!-- uniform rod 0.4 m, 1 kg: centre of mass at 0.2 m, I_zz = m l^2 / 12 -->
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.013333333333333334" iyz="0" izz="0.013333333333333334"/>
    </inertial>
    <visual>
      <!-- box 0.4 m long along x, centred on the link -->
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- joint 2: at the tip of link 1 (0.4 m), about z -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" velocity="10.0" effort="100.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.013333333333333334" iyz="0" izz="0.013333333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- joint 3: at the tip of link 2 (0.4 m), about z -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" velocity="10.0" effort="100.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.013333333333333334" iyz="0" izz="0.013333333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- end effector: massless frame at the tip of link 3 (0.4 m) -->
  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee">
    <visual>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
</robot>
