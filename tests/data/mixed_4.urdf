<?xml version="1.0"?>
<robot name="mixed_4">
  <link name="base"/>
  <joint name="j_rev" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.05 -0.02 0.1" rpy="0.1 -0.2 0.3"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" velocity="2" effort="10"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.1 0 0.02" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="j_cont" type="continuous">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0.01 0.0" rpy="1.5707963267948966 0 0.25"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.05 0.1 0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j_pris" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.0 0.25 0.05" rpy="0 0.4 0"/>
    <axis xyz="0 0.6 -0.8"/>
    <limit lower="-0.1" upper="0.2" velocity="0.5" effort="50"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="j_unal" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.1 0.15 -0.05" rpy="-0.3 0.2 0.9"/>
    <axis xyz="0.6 0.0 0.8"/>
    <limit lower="-2" upper="2" velocity="3" effort="5"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0.08 0 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="tool" type="fixed">
    <parent link="l4"/><child link="tip"/>
    <origin xyz="0.2 0.03 0.01" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
