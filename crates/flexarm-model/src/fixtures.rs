//! Arms and seeded states that the workspace's tests share: planar and spatial arms written as URDF +
//! RON, a ROS-style tree, the shipped models by name, and a seeded vector stream. They are small
//! public models (a user may load them too), not test code: the tests of every crate build on them.

use crate::{Model, Sources};
use nalgebra::{DMatrix, DVector};

/// A planar 2R arm of uniform slender rods (lengths `l`, masses `m`), joints about z, gravity -y,
/// no actuator inertia or damping, end point at the tip of link 2.
pub fn planar_2r(l1: f64, l2: f64, m1: f64, m2: f64) -> Model {
    let rod = |m: f64, l: f64| m * l * l / 12.0;
    let urdf = format!(
        r#"<robot name="p2r">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <link name="l1"><inertial><origin xyz="{h1} 0 0"/><mass value="{m1}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="{i1}" iyz="0" izz="{i1}"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="{l1} 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="l2"><inertial><origin xyz="{h2} 0 0"/><mass value="{m2}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="{i2}" iyz="0" izz="{i2}"/></inertial></link>
</robot>"#,
        h1 = l1 / 2.0,
        h2 = l2 / 2.0,
        i1 = rod(m1, l1),
        i2 = rod(m2, l2),
    );
    let ron = format!(
        r#"ModelDescription(name: "p2r", urdf: "p2r.urdf", end_point: (link: "l2", offset: ({l2}, 0.0, 0.0)),
            task_space: PlanarXY, gravity: (0.0, -9.81, 0.0))"#
    );
    Model::from_strs(&ron, &urdf, Sources { ron: "p2r.ron", urdf: "p2r.urdf" }).expect("valid test arm")
}

/// A column vector from a slice.
pub fn dv(v: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(v)
}

/// Max-abs difference, for readable assertions.
pub fn maxdiff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max()
}

/// The shipped models, by name.
pub fn shipped() -> Vec<(&'static str, Model)> {
    use crate::sample::*;
    vec![
        ("bodur_sezer_2link", bodur_sezer_2link()),
        ("planar_3r", planar_3r()),
        ("puma560", puma560()),
        ("puma560_flex", puma560_flex()),
        ("spatial_rpr", spatial_rpr()),
        ("chain_5_3", crate::generate::chain(5, 3).unwrap()),
    ]
}

/// A spatial arm revolute - prismatic - fictitious revolute - revolute with tilted axes, rotated
/// origins, off-axis centres of mass, full inertia tensors and a fixed joint in the middle: it
/// exercises every branch that the planar and DH-style shipped models do not.
pub fn spatial_rpr() -> Model {
    let urdf = r#"<robot name="rpr">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="0 0.2 1"/></joint>
  <link name="a"><inertial><origin xyz="0.05 0.02 0.1" rpy="0.3 0 0.1"/><mass value="2"/>
    <inertia ixx="0.03" ixy="0.002" ixz="-0.001" iyy="0.04" iyz="0.003" izz="0.02"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0 0.1 0.3" rpy="-0.4 0.1 0"/><axis xyz="1 0.3 0"/></joint>
  <link name="b"><inertial><origin xyz="0.2 -0.03 0.01"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.02" iyz="0" izz="0.025"/></inertial></link>
  <joint name="bend" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0" rpy="0 0.2 0"/><axis xyz="0 1 0.1"/></joint>
  <link name="c"><inertial><origin xyz="0.1 0.01 0"/><mass value="0.8"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial></link>
  <joint name="fix" type="fixed"><parent link="c"/><child link="c2"/><origin xyz="0.2 0 0" rpy="0 0 0.5"/></joint>
  <link name="c2"><inertial><origin xyz="0.05 0 0.02"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="c2"/><child link="d"/><origin xyz="0.1 0 0" rpy="0.5 0 0"/><axis xyz="1 0 0.5"/></joint>
  <link name="d"><inertial><origin xyz="0.1 0.05 0.0"/><mass value="0.6"/>
    <inertia ixx="0.003" ixy="0.0005" ixz="0" iyy="0.004" iyz="0" izz="0.005"/></inertial></link>
</robot>"#;
    let ron = r#"ModelDescription(name: "rpr", urdf: "rpr.urdf",
        fictitious: [(joint: "bend", stiffness: 300.0, damping: 0.5)],
        actuators: [(joint: "j1", reflected_inertia: 0.2, damping: Some(0.3)), (joint: "j2", reflected_inertia: 0.5, damping: Some(1.0)), (joint: "j3", reflected_inertia: 0.05)],
        end_point: (link: "d", offset: (0.2, 0.05, -0.03)), task_space: Position, gravity: (0.3, -1.0, -9.81))"#;
    Model::from_strs(ron, urdf, Sources { ron: "rpr.ron", urdf: "rpr.urdf" }).expect("valid test arm")
}

/// A deterministic pseudo-random state in [-range, range) (`flexarm_numeric::rng::SplitMix64`; seeded).
pub fn pseudo_random(seed: u64, len: usize, range: f64) -> DVector<f64> {
    let mut s = flexarm_numeric::rng::SplitMix64::new(seed);
    DVector::from_fn(len, |_, _| s.signed() * range)
}

/// A robot description written the way ROS packages publish them: a `world` link, a fixed `base`
/// frame off `base_link`, an arm of three revolute joints, a camera on a fixed joint off link 2,
/// `tool0` and `ee_link` frames on the last link, a two-finger prismatic gripper, meshes,
/// transmissions and gazebo tags.
pub fn ros_style_urdf() -> String {
    let inertial = |m: f64, x: f64| {
        format!(
            r#"<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#
        )
    };
    format!(
        r#"<?xml version="1.0"?>
<robot name="rosarm">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0.1"/></joint>
  <link name="base_link">{b}<visual><geometry><mesh filename="package://rosarm/meshes/base.dae"/></geometry></visual></link>
  <joint name="base_link-base_fixed_joint" type="fixed"><parent link="base_link"/><child link="base"/><origin rpy="0 0 3.14159"/></joint>
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="link1">{l1}</link>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="link2">{l2}</link>
  <joint name="camera_joint" type="fixed"><parent link="link2"/><child link="camera_link"/><origin xyz="0.1 0.05 0"/></joint>
  <link name="camera_link"><inertial><origin xyz="0 0 0.02"/><mass value="0.3"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="wrist" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.25 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="5" velocity="1"/></joint>
  <link name="link3">{l3}</link>
  <joint name="tool0_joint" type="fixed"><parent link="link3"/><child link="tool0"/><origin xyz="0.1 0 0"/></joint>
  <link name="tool0"/>
  <joint name="ee_joint" type="fixed"><parent link="link3"/><child link="ee_link"/><origin xyz="0.12 0 0"/></joint>
  <link name="ee_link"/>
  <joint name="finger_joint1" type="prismatic"><parent link="tool0"/><child link="finger1"/><origin xyz="0.02 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="finger1"><inertial><origin xyz="0.01 0 0"/><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="finger_joint2" type="prismatic"><parent link="tool0"/><child link="finger2"/><origin xyz="0.02 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/><mimic joint="finger_joint1"/></joint>
  <link name="finger2"><inertial><origin xyz="0.01 0 0"/><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <transmission name="tran1"><type>transmission_interface/SimpleTransmission</type><joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint></transmission>
  <gazebo reference="link1"><material>Gazebo/Orange</material></gazebo>
</robot>"#,
        b = inertial(4.0, 0.0),
        l1 = inertial(3.0, 0.15),
        l2 = inertial(2.0, 0.12),
        l3 = inertial(1.0, 0.05)
    )
}
