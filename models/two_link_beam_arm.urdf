<?xml version="1.0"?>
<!-- The paper's two-link arm (Bodur & Sezer §5.1: 0.5-m, 10-kg links) with uniform links, for the
     beam-link models: link 1 is declared a beam in the RON (its <inertial> is then replaced). -->
<robot name="two_link_beam_arm">
  <link name="base_link"/>
  <joint name="q1" type="continuous"><parent link="base_link"/><child link="link1"/><axis xyz="0 0 1"/></joint>
  <link name="link1"><inertial><origin xyz="0.25 0 0"/><mass value="10.0"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.2083333333333333" iyz="0" izz="0.2083333333333333"/></inertial></link>
  <joint name="q2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="link2"><inertial><origin xyz="0.25 0 0"/><mass value="10.0"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.2083333333333333" iyz="0" izz="0.2083333333333333"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
  <link name="tip"/>
</robot>
