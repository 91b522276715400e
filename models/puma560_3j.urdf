<?xml version="1.0"?>
<!-- PUMA 560 with the kinematic and dynamic parameters of Corke's mdl_puma560 (Robotics Toolbox),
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
     puma560_3j: joints 4-6 fixed at zero (the wrist frozen), as in Fu et al.'s three-joint PUMA
     cases; links 4-6 and the tool fold into link 3. Otherwise identical to puma560.urdf. -->
<robot name="puma560_3j">
  <link name="base_link"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.35" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.0125"/>
    </inertial>
  </link>
  <joint name="j4" type="fixed">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 0.0 0.4508" rpy="1.5707963267948966 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0013" iyz="0" izz="0.0018"/>
    </inertial>
  </link>
  <joint name="j5" type="fixed">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="j6" type="fixed">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.00015" iyz="0" izz="4e-05"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link6"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
