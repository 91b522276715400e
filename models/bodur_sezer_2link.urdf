<?xml version="1.0"?>
<!-- Bodur & Sezer (1993) §5.1: planar two-link arm, flexible first link as two rigid sublinks
     joined by a fictitious joint. Each (sub)link is a uniform slender rod along its x axis:
     COM at mid-length, Iyy = Izz = m l^2 / 12, Ixx = 0. The arm moves in the x-y plane (joints about z). -->
<robot name="bodur_sezer_2link">
  <link name="base_link"/>
  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="link1a"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="2.12"/>
  </joint>
  <link name="link1a">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.010416666666666666" iyz="0" izz="0.010416666666666666"/>
    </inertial>
  </link>
  <joint name="delta1" type="revolute">
    <parent link="link1a"/>
    <child link="link1b"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1b">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.041666666666666664" iyz="0" izz="0.041666666666666664"/>
    </inertial>
  </link>
  <joint name="q2" type="revolute">
    <parent link="link1b"/>
    <child link="link2"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.43"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.20833333333333334" iyz="0" izz="0.20833333333333334"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
