//! Generated serial chains with `n` actual and `m <= n` fictitious joints, for the operation-count
//! and timing tables (the paper's Table 2 cases (2,1), (3,3), (5,3), (6,6)).
//!
//! The cartesian model (2.5) needs `dim p = n`, so the task space follows `n`: planar `(x, y)` for
//! `n = 2` and `(x, y, theta)` for `n = 3` (all joints about z); spatial for `n = 5` (position +
//! yaw-pitch) and `n = 6` (position + yaw-pitch-roll), with joint axes cycling z, y, y, x, y, x as in
//! an anthropomorphic arm. `n = 1` and `n = 4` have no task space of their dimension and are refused.
//! Each link `i` is a uniform rod of length `0.5 - 0.05 i` m and mass `10 - 1.2 i` kg along its x axis
//! (radius 3 cm, so that a roll joint sees a non-zero inertia); the first `m` links are split at
//! mid-length by a fictitious joint about z (planar) or y (spatial), `K_s = 400 N m/rad`,
//! `K_d = 1 N m s/rad`. Actuators: reflected inertia 1 kg m^2 and damping 1 N m s.
//! The chain is written as URDF + RON text and loaded through the ordinary loader.

use crate::{Model, ModelError, Sources};
use std::fmt::Write;

/// URDF and RON text of the generated chain `(n, m)`.
pub fn chain_text(n: usize, m: usize) -> Result<(String, String), ModelError> {
    chain_text_with(n, m, None)
}

/// A spatial chain of any `n >= 1` with task space `Position` (for joint-space kernels such as
/// RNEA, where the task space does not matter; the cartesian model needs [`chain`]).
pub fn spatial_chain(n: usize, m: usize) -> Result<Model, ModelError> {
    let (urdf, ron) = chain_text_with(n, m, Some("Position"))?;
    Model::from_strs(&ron, &urdf, Sources { ron: "<generated chain>.ron", urdf: "<generated chain>.urdf" })
}

fn chain_text_with(n: usize, m: usize, task_override: Option<&str>) -> Result<(String, String), ModelError> {
    let task = match (n, task_override) {
        (1..=6, Some(t)) => t,
        (2, None) => "PlanarXY",
        (3, None) => "PlanarXYTheta",
        (5, None) => "PositionYawPitch",
        (6, None) => "PositionYawPitchRoll",
        _ => {
            return Err(ModelError::BadJointRole {
                file: "<generated>".into(),
                joint: format!("chain({n}, {m})"),
                reason: "generated chains exist for n = 2, 3, 5, 6 (a task space of dimension n)".into(),
            });
        }
    };
    if m > n {
        return Err(ModelError::BadJointRole {
            file: "<generated>".into(),
            joint: format!("chain({n}, {m})"),
            reason: "at most one fictitious joint per link (m <= n)".into(),
        });
    }
    let planar = n <= 3 && task_override.is_none();
    let axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"];
    let mut urdf = String::from("<?xml version=\"1.0\"?>\n<robot name=\"chain\">\n  <link name=\"base\"/>\n");
    let mut fict = String::new();
    let mut acts = String::new();
    let mut parent = "base".to_string();
    let mut offset = 0.0;
    let rod = |urdf: &mut String, name: &str, len: f64, mass: f64| {
        let r = 0.03;
        let ixx = 0.5 * mass * r * r;
        let iyy = mass * (3.0 * r * r + len * len) / 12.0;
        let _ = writeln!(
            urdf,
            "  <link name=\"{name}\"><inertial><origin xyz=\"{} 0 0\"/><mass value=\"{mass}\"/><inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy}\" iyz=\"0\" izz=\"{iyy}\"/></inertial></link>",
            len / 2.0
        );
    };
    for i in 0..n {
        let len = 0.5 - 0.05 * i as f64;
        let mass = 10.0 - 1.2 * i as f64;
        let axis = if planar { "0 0 1" } else { axes[i] };
        let j = format!("q{}", i + 1);
        let _ = writeln!(
            urdf,
            "  <joint name=\"{j}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"l{}a\"/><origin xyz=\"{offset} 0 0\"/><axis xyz=\"{axis}\"/></joint>",
            i + 1
        );
        let _ = write!(acts, "(joint: \"{j}\", reflected_inertia: 1.0, damping: Some(1.0)), ");
        if i < m {
            rod(&mut urdf, &format!("l{}a", i + 1), len / 2.0, mass / 2.0);
            let bend = if planar { "0 0 1" } else { "0 1 0" };
            let _ = writeln!(
                urdf,
                "  <joint name=\"d{}\" type=\"revolute\"><parent link=\"l{}a\"/><child link=\"l{}b\"/><origin xyz=\"{} 0 0\"/><axis xyz=\"{bend}\"/></joint>",
                i + 1,
                i + 1,
                i + 1,
                len / 2.0
            );
            rod(&mut urdf, &format!("l{}b", i + 1), len / 2.0, mass / 2.0);
            let _ = write!(fict, "(joint: \"d{}\", stiffness: 400.0, damping: 1.0), ", i + 1);
            parent = format!("l{}b", i + 1);
            offset = len / 2.0;
        } else {
            rod(&mut urdf, &format!("l{}a", i + 1), len, mass);
            parent = format!("l{}a", i + 1);
            offset = len;
        }
    }
    let _ = writeln!(
        urdf,
        "  <joint name=\"tip_joint\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"tip\"/><origin xyz=\"{offset} 0 0\"/></joint>\n  <link name=\"tip\"/>\n</robot>"
    );
    let gravity = if planar { "(0.0, -9.81, 0.0)" } else { "(0.0, 0.0, -9.81)" };
    let ron = format!(
        "ModelDescription(name: \"chain_{n}_{m}\", urdf: \"chain.urdf\", fictitious: [{fict}], actuators: [{acts}],\n    end_point: (link: \"tip\"), task_space: {task}, gravity: {gravity})\n"
    );
    Ok((urdf, ron))
}

/// The generated chain `(n, m)` as a [`Model`].
pub fn chain(n: usize, m: usize) -> Result<Model, ModelError> {
    let (urdf, ron) = chain_text(n, m)?;
    Model::from_strs(&ron, &urdf, Sources { ron: "<generated chain>.ron", urdf: "<generated chain>.urdf" })
}

/// A uniform beam on a hub: joint `q1` about z (its reflected inertia `hub_inertia`, kg m^2)
/// carrying the link `beam` of length `L` along x, declared as a beam of `N` segments with
/// bending stiffness `EI` (about z) and mass per length `rho_A` by `rule`, and a `tip` frame at
/// its end (the end point, task `PlanarXY`), gravity `(0, g_y, 0)` (0: none, the modal checks;
/// negative: the beam's own weight as a distributed load): the test article of the beam checks
/// and of `cargo xtask reproduce`'s convergence study.
#[allow(non_snake_case)]
pub fn beam_on_hub(
    N: usize,
    rule: crate::beam::BeamRule,
    EI: f64,
    rho_A: f64,
    L: f64,
    hub_inertia: f64,
    g_y: f64,
) -> Result<Model, ModelError> {
    let urdf = format!(
        r#"<robot name="beam_on_hub">
  <link name="base"/>
  <joint name="q1" type="continuous"><parent link="base"/><child link="beam"/><axis xyz="0 0 1"/></joint>
  <link name="beam"/>
  <joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="{L} 0 0"/></joint>
  <link name="tip"/>
</robot>"#
    );
    let ron = format!(
        r#"ModelDescription(name: "beam_on_hub", urdf: "beam_on_hub.urdf", end_point: (link: "tip"), task_space: PlanarXY,
            gravity: (0.0, {g_y}, 0.0), actuators: [(joint: "q1", reflected_inertia: {hub_inertia})],
            beams: [(link: "beam", segments: {N}, EI: {EI}, rho_A: Some({rho_A}), rule: {rule:?})])"#
    );
    Model::from_strs(&ron, &urdf, Sources { ron: "<beam on hub>.ron", urdf: "<beam on hub>.urdf" })
}

/// A uniform cantilever carrying a tip body: [`beam_on_hub`]'s beam (hub `q1`, reflected inertia
/// 1 kg m^2, to be locked for the clamped modes) with a body of mass `M` (kg, its centre at the
/// beam's end) and rotary inertia `J` (kg m^2, about every axis through its centre) on a fixed
/// joint at the tip, the end point there, no gravity: the test article of the tip-body rule
/// ([`crate::beam::BeamRule::HenckyTip`], [`crate::beam::clamped_tip_body_roots`]).
#[allow(non_snake_case)]
pub fn beam_with_tip_body(
    N: usize,
    rule: crate::beam::BeamRule,
    EI: f64,
    rho_A: f64,
    L: f64,
    M: f64,
    J: f64,
) -> Result<Model, ModelError> {
    let urdf = format!(
        r#"<robot name="beam_with_tip_body">
  <link name="base"/>
  <joint name="q1" type="continuous"><parent link="base"/><child link="beam"/><axis xyz="0 0 1"/></joint>
  <link name="beam"/>
  <joint name="tip_mount" type="fixed"><parent link="beam"/><child link="tip_body"/><origin xyz="{L} 0 0"/></joint>
  <link name="tip_body"><inertial><origin xyz="0 0 0"/><mass value="{M}"/><inertia ixx="{J}" ixy="0" ixz="0" iyy="{J}" iyz="0" izz="{J}"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="tip_body"/><child link="tip"/><origin xyz="0 0 0"/></joint>
  <link name="tip"/>
</robot>"#
    );
    let ron = format!(
        r#"ModelDescription(name: "beam_with_tip_body", urdf: "beam_with_tip_body.urdf", end_point: (link: "tip"), task_space: PlanarXY,
            gravity: (0.0, 0.0, 0.0), actuators: [(joint: "q1", reflected_inertia: 1.0)],
            beams: [(link: "beam", segments: {N}, EI: {EI}, rho_A: Some({rho_A}), rule: {rule:?})])"#
    );
    Model::from_strs(&ron, &urdf, Sources { ron: "<beam with tip body>.ron", urdf: "<beam with tip body>.urdf" })
}

/// URDF and RON text of a long rigid chain of `n` revolute joints for scaling studies: joint
/// axes cycling z, y, x, links uniform rods of length `1/n` m and mass `1/n` kg along x (radius
/// 1 cm), joint origins at the previous link's end, task `Position` at the last link's end, no
/// fictitious joints (the same chain loads in other libraries).
pub fn long_chain_text(n: usize) -> (String, String) {
    let mut urdf = String::from("<robot name=\"long_chain\">\n  <link name=\"l0\"/>\n");
    let (len, mass, r) = (1.0 / n as f64, 1.0 / n as f64, 0.01);
    let (ix, it) = (mass * r * r / 2.0, mass * (3.0 * r * r + len * len) / 12.0);
    for i in 1..=n {
        let axis = ["0 0 1", "0 1 0", "1 0 0"][(i - 1) % 3];
        let x0 = if i == 1 { 0.0 } else { len };
        let _ = write!(
            urdf,
            "  <joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"{x0} 0 0\"/><axis xyz=\"{axis}\"/><limit lower=\"-3\" upper=\"3\" effort=\"100\" velocity=\"10\"/></joint>\n  <link name=\"l{i}\"><inertial><origin xyz=\"{} 0 0\"/><mass value=\"{mass}\"/><inertia ixx=\"{ix}\" ixy=\"0\" ixz=\"0\" iyy=\"{it}\" iyz=\"0\" izz=\"{it}\"/></inertial></link>\n",
            i - 1,
            len / 2.0
        );
    }
    let _ = write!(
        urdf,
        "  <joint name=\"tip_joint\" type=\"fixed\"><parent link=\"l{n}\"/><child link=\"tip\"/><origin xyz=\"{len} 0 0\"/></joint>\n  <link name=\"tip\"/>\n</robot>\n"
    );
    let ron = "ModelDescription(name: \"long_chain\", urdf: \"long_chain.urdf\", end_point: (link: \"tip\"), task_space: Position, gravity: (0.0, 0.0, -9.81))".to_string();
    (urdf, ron)
}

/// The paper's two-link arm (§5.1: links of 0.5 m and 10 kg, reflected inertias 6.35 and
/// 1.30 kg m^2, gravity in the plane) with link 1 a uniform beam of `n1` segments and bending
/// stiffness `EI1` (Hencky's rule), and link 2 rigid or (`n2 = Some(N)`) a beam of stiffness
/// `EI2`: the plants of the reduced-model study. With `EI1 = 100 N m^2` the one-segment link has
/// the paper's `K_s = 400 N m/rad`, at the root (the rule's `2EI/L`) instead of mid-link.
#[allow(non_snake_case)]
pub fn two_link_beam_arm(n1: usize, EI1: f64, n2: Option<usize>, EI2: f64) -> Result<Model, ModelError> {
    two_link_beam_arm_damped(n1, EI1, n2, EI2, 0.0)
}

/// [`two_link_beam_arm`] with structural damping on each beam: `zeta` of critical on the first
/// clamped-free mode, stiffness-proportional (`BeamDamping::FirstModeRatio`, so that mode k has
/// `zeta omega_k / omega_1`); `zeta = 0` is [`two_link_beam_arm`] itself.
#[allow(non_snake_case)]
pub fn two_link_beam_arm_damped(
    n1: usize,
    EI1: f64,
    n2: Option<usize>,
    EI2: f64,
    zeta: f64,
) -> Result<Model, ModelError> {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.25 0 0"/><mass value="10.0"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.2083333333333333" iyz="0" izz="0.2083333333333333"/></inertial></link>"#
        )
    };
    let urdf = format!(
        r#"<robot name="two_link_beam_arm">
  <link name="base_link"/>
  <joint name="q1" type="continuous"><parent link="base_link"/><child link="link1"/><axis xyz="0 0 1"/></joint>
  {}
  <joint name="q2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/></joint>
  {}
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
  <link name="tip"/>
</robot>"#,
        link("link1"),
        link("link2")
    );
    let damping = if zeta == 0.0 { String::new() } else { format!(", damping: FirstModeRatio({zeta:?})") };
    let mut beams = format!(r#"(link: "link1", segments: {n1}, EI: {EI1}, rho_A: Some(20.0){damping})"#);
    if let Some(n2) = n2 {
        let _ = write!(beams, r#", (link: "link2", segments: {n2}, EI: {EI2}, rho_A: Some(20.0){damping})"#);
    }
    let ron = format!(
        r#"ModelDescription(name: "two_link_beam_arm", urdf: "two_link_beam_arm.urdf", end_point: (link: "tip"), task_space: PlanarXY,
            gravity: (0.0, -9.81, 0.0), actuators: [(joint: "q1", reflected_inertia: 6.35), (joint: "q2", reflected_inertia: 1.30)],
            beams: [{beams}])"#
    );
    Model::from_strs(&ron, &urdf, Sources { ron: "<two-link beam arm>.ron", urdf: "<two-link beam arm>.urdf" })
}
