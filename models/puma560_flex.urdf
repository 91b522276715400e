<?xml version="1.0"?>
<!-- PUMA 560 split into 12 joints: each link i of with the kinematic and dynamic parameters of Corke's mdl_puma560 (Robotics Toolbox),
     after Armstrong, Khatib & Burdick (1986), standard Denavit-Hartenberg convention:
       j  d        a       alpha   mass   r (COM in DH frame i)        I = diag(Ixx, Iyy, Izz)
       1  0        0       pi/2    0      (0, 0, 0)                    (0, 0.35, 0)
       2  0        0.4318  0       17.4   (-0.3638, 0.006, 0.2275)     (0.13, 0.524, 0.539)
       3  0.15005  0.0203  -pi/2   4.8    (-0.0203, -0.0141, 0.070)    (0.066, 0.086, 0.0125)
       4  0.4318   0       pi/2    0.82   (0, 0.019, 0)                (1.8e-3, 1.3e-3, 1.8e-3)
       5  0        0       -pi/2   0.34   (0, 0, 0)                    (0.3e-3, 0.4e-3, 0.3e-3)
       6  0        0       0       0.09   (0, 0, 0.032)                (0.15e-3, 0.15e-3, 0.04e-3)
     URDF link i has the frame F_(i-1) Rz(q_i); joint i+1 has origin Tz(d_i) Tx(a_i) Rx(alpha_i).
     Link 1 is massless with a single rotational inertia about its joint axis, as in Corke's model.
     Each link i is split at the midpoint of its DH translation Tz(d_i/2) Tx(a_i/2) by a fictitious
     revolute joint flex_i about the z axis of URDF link frame i (parallel to joint i); each sublink
     carries half the link's mass and half its inertia tensor, with the link's COM, so that at delta = 0
     the model equals puma560. -->
<robot name="puma560_flex">
  <link name="base_link"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1a"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1a">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.175" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="flex1" type="revolute">
    <parent link="link1a"/>
    <child link="link1b"/>
    <origin xyz="0.0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1b">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.175" iyz="0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1b"/>
    <child link="link2a"/>
    <origin xyz="0.0 0 0.0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2a">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/>
      <mass value="8.7"/>
      <inertia ixx="0.065" ixy="0" ixz="0" iyy="0.262" iyz="0" izz="0.2695"/>
    </inertial>
  </link>
  <joint name="flex2" type="revolute">
    <parent link="link2a"/>
    <child link="link2b"/>
    <origin xyz="0.2159 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2b">
    <inertial>
      <origin xyz="-0.1479 0.006 0.2275" rpy="0 0 0"/>
      <mass value="8.7"/>
      <inertia ixx="0.065" ixy="0" ixz="0" iyy="0.262" iyz="0" izz="0.2695"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link2b"/>
    <child link="link3a"/>
    <origin xyz="0.2159 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3a">
    <inertial>
      <origin xyz="0.0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.043" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="flex3" type="revolute">
    <parent link="link3a"/>
    <child link="link3b"/>
    <origin xyz="0.01015 0 0.075025" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3b">
    <inertial>
      <origin xyz="-0.01015 0.07 0.089125" rpy="-1.5707963267948966 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.043" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="link3b"/>
    <child link="link4a"/>
    <origin xyz="0.01015 0 0.075025" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link4a">
    <inertial>
      <origin xyz="0.0 0.0 0.4508" rpy="1.5707963267948966 0 0"/>
      <mass value="0.41"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.00065" iyz="0" izz="0.0009"/>
    </inertial>
  </link>
  <joint name="flex4" type="revolute">
    <parent link="link4a"/>
    <child link="link4b"/>
    <origin xyz="0.0 0 0.2159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link4b">
    <inertial>
      <origin xyz="0.0 0.0 0.2349" rpy="1.5707963267948966 0 0"/>
      <mass value="0.41"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.00065" iyz="0" izz="0.0009"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="link4b"/>
    <child link="link5a"/>
    <origin xyz="0.0 0 0.2159" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5a">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00015"/>
    </inertial>
  </link>
  <joint name="flex5" type="revolute">
    <parent link="link5a"/>
    <child link="link5b"/>
    <origin xyz="0.0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5b">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00015"/>
    </inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="link5b"/>
    <child link="link6a"/>
    <origin xyz="0.0 0 0.0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6a">
    <inertial>
      <origin xyz="0.0 0.0 0.032" rpy="0 0 0"/>
      <mass value="0.045"/>
      <inertia ixx="7.5e-05" ixy="0" ixz="0" iyy="7.5e-05" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="flex6" type="revolute">
    <parent link="link6a"/>
    <child link="link6b"/>
    <origin xyz="0.0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6b">
    <inertial>
      <origin xyz="0.0 0.0 0.032" rpy="0 0 0"/>
      <mass value="0.045"/>
      <inertia ixx="7.5e-05" ixy="0" ixz="0" iyy="7.5e-05" iyz="0" izz="2e-05"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link6b"/>
    <child link="tool"/>
    <origin xyz="0.0 0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
