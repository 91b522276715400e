//! Flexible links from beam properties: a URDF link declared as an Euler-Bernoulli beam in the
//! RON is replaced, before the model is built, by `N` rigid segments joined by spring
//! fictitious joints (the paper's bulk model of §2, made from the beam).
//!
//! **Geometry.** The beam runs from the link's frame origin to the origin of its child joint
//! on the chain (or `length` along `axis`). Segment `s` (length `l = L/N`) has mass `rho_A l`,
//! its centre at the segment's middle and the rotational inertia of a thin rod,
//! `rho_A l^3 / 12` about the two axes across it (none about its own axis). A fictitious joint
//! sits at the root and at every segment boundary, about the bending axis (and, with `EI_2`,
//! about the second bending axis `axis x bending_axis` through a massless gimbal link; with
//! `GJ`, about the beam axis). The link's own URDF `<inertial>` is replaced by the beam's
//! (`mass` or `rho_A L`); its other children (frames, sensors) are moved to the segment where
//! they sit.
//!
//! **Stiffness rule** ([`BeamRule`]). A joint stands for the beam's compliance over the length
//! it represents: an inner node for a whole segment, `k = EI/l`; the clamped root only for the
//! half segment beyond it, `k = EI/(l/2) = 2EI/l` (Hencky's bar chain with the root's half
//! segment; default, error of the modes `O(1/N^2)`). The naive rule `k = EI/l` everywhere
//! ([`BeamRule::Uniform`]) makes the root twice too soft and converges only like `1/N`.
//! [`BeamRule::Chord`] is for a reduced model that a controller is designed on: inner `EI/l`,
//! the root `(2EI/l) / (1 - l/(3L))`, so that under a tip force every segment end lies on the
//! cantilever's deflection `w(x) = F x^2 (3L - x) / (6EI)` exactly, for any `N` (the chain's
//! segments are the beam's chords; with one segment the root spring is `3EI/L`, the tip
//! stiffness of a cantilever). Under a tip moment Hencky's root is the exact one, so the two
//! rules bracket the loads a link carries; both converge to the beam as `N` grows.
//!
//! **Damping** ([`BeamDamping`]): none, stiffness-proportional `K_d = beta K_s`, or `beta` chosen
//! so that the first clamped-free mode of the uniform beam, `omega_1 = 1.8751^2 sqrt(EI/(rho_A
//! L^4))`, has damping ratio `zeta` (`beta = 2 zeta / omega_1`).

#![allow(non_snake_case)]

#[cfg(feature = "load")]
use crate::{FictitiousJoint, ModelDescription, ModelError};
#[cfg(feature = "load")]
use nalgebra::Vector3;
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// How the spring constants are chosen from `EI` (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub enum BeamRule {
    /// Root `2EI/l`, inner `EI/l`: Hencky's bar chain with the root's half segment (default).
    #[default]
    Hencky,
    /// `EI/l` at every joint (the naive rule, for comparison).
    Uniform,
    /// Root `(2EI/l) / (1 - l/(3L))`, inner `EI/l`: the segment ends on the beam under a tip
    /// force (for design models; see the module documentation).
    Chord,
    /// Hencky's chain with an end correction for a link that carries a body at its tip (the next
    /// joint's motor and hub, a payload): a spring `2EI/l` at the free end too, for the half
    /// segment there, so that a tip moment bends the chain by `M L / EI` as the beam (Hencky's
    /// misses `M l / 2EI`: an error of order `1/N` in the modes where the tip body rotates). The
    /// body beyond the tip needs rotary inertia about each bending axis (a point mass alone would
    /// leave the tip spring without inertia: refused, use `Hencky`, which is second order then).
    HenckyTip,
}

/// Structural damping of the generated springs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub enum BeamDamping {
    /// No damping.
    #[default]
    None,
    /// `K_d = beta K_s` (s).
    StiffnessProportional(f64),
    /// `K_d = beta K_s` with `beta = 2 zeta / omega_1` of the uniform clamped-free beam.
    FirstModeRatio(f64),
}

/// A URDF link declared as a beam.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct BeamSpec {
    /// The URDF link.
    pub link: String,
    /// Number of rigid segments `N >= 1`.
    pub segments: usize,
    /// Bending stiffness `E I` about `bending_axis` (N m^2).
    pub EI: f64,
    /// Bending stiffness about the second axis `axis x bending_axis` (N m^2): two bending planes.
    #[cfg_attr(feature = "serde", serde(default))]
    pub EI_2: Option<f64>,
    /// Torsional stiffness `G J` (N m^2): a third spring about the beam axis.
    #[cfg_attr(feature = "serde", serde(default))]
    pub GJ: Option<f64>,
    /// Mass per length (kg/m); or give `mass`; neither: the URDF link's mass spread uniformly.
    #[cfg_attr(feature = "serde", serde(default))]
    pub rho_A: Option<f64>,
    /// Total mass (kg).
    #[cfg_attr(feature = "serde", serde(default))]
    pub mass: Option<f64>,
    /// Length (m); `None`: the distance from the link's origin to its child joint.
    #[cfg_attr(feature = "serde", serde(default))]
    pub length: Option<f64>,
    /// Beam axis in the link frame; `None`: towards the child joint.
    #[cfg_attr(feature = "serde", serde(default))]
    pub axis: Option<(f64, f64, f64)>,
    /// Bending axis (the axis of the first springs) in the link frame, orthogonal to the beam.
    #[cfg_attr(feature = "serde", serde(default = "z_axis"))]
    pub bending_axis: (f64, f64, f64),
    /// Structural damping.
    #[cfg_attr(feature = "serde", serde(default))]
    pub damping: BeamDamping,
    /// Stiffness rule.
    #[cfg_attr(feature = "serde", serde(default))]
    pub rule: BeamRule,
}

#[cfg(feature = "serde")]
fn z_axis() -> (f64, f64, f64) {
    (0.0, 0.0, 1.0)
}

/// What the loader made of a beam (for the model summary and studies).
#[derive(Clone, Debug, PartialEq)]
pub struct BeamInfo {
    /// The URDF link.
    pub link: String,
    /// Segments.
    pub segments: usize,
    /// Length (m).
    pub length: f64,
    /// Mass per length (kg/m).
    pub rho_A: f64,
    /// `EI` of the first bending plane.
    pub EI: f64,
    /// The rule.
    pub rule: BeamRule,
    /// Root and inner spring constants of the first plane (N m/rad).
    pub k_root: f64,
    /// Inner spring constant of the first plane (N m/rad).
    pub k_inner: f64,
    /// The generated fictitious joints, root first (per node: plane 1, plane 2, torsion).
    pub joints: Vec<String>,
}

/// The first three clamped-free roots `beta_n L` of `1 + cos x cosh x = 0`.
pub const CLAMPED_FREE_BETA_L: [f64; 3] = [1.875_104_068_711_961, 4.694_091_132_974_175, 7.854_757_438_237_613];

#[cfg(feature = "load")]
fn v3(t: (f64, f64, f64)) -> Vector3<f64> {
    Vector3::new(t.0, t.1, t.2)
}

#[cfg(feature = "load")]
fn pose(p: Vector3<f64>) -> urdf_rs::Pose {
    urdf_rs::Pose { xyz: urdf_rs::Vec3([p.x, p.y, p.z]), rpy: urdf_rs::Vec3([0.0; 3]) }
}

#[cfg(feature = "load")]
fn spring(name: String, parent: &str, child: &str, origin: Vector3<f64>, axis: Vector3<f64>) -> urdf_rs::Joint {
    urdf_rs::Joint {
        name,
        joint_type: urdf_rs::JointType::Continuous,
        origin: pose(origin),
        parent: urdf_rs::LinkName { link: parent.to_string() },
        child: urdf_rs::LinkName { link: child.to_string() },
        axis: urdf_rs::Axis { xyz: urdf_rs::Vec3([axis.x, axis.y, axis.z]) },
        limit: urdf_rs::JointLimit::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    }
}

#[cfg(feature = "load")]
fn link(name: String, mass: f64, com: Vector3<f64>, I: nalgebra::Matrix3<f64>) -> urdf_rs::Link {
    urdf_rs::Link {
        name,
        inertial: urdf_rs::Inertial {
            origin: pose(com),
            mass: urdf_rs::Mass { value: mass },
            inertia: urdf_rs::Inertia {
                ixx: I[(0, 0)],
                ixy: I[(0, 1)],
                ixz: I[(0, 2)],
                iyy: I[(1, 1)],
                iyz: I[(1, 2)],
                izz: I[(2, 2)],
            },
        },
        visual: Vec::new(),
        collision: Vec::new(),
    }
}

#[cfg(feature = "load")]
/// Replaces every beam link of `desc` in `robot` by its segments and springs; returns the
/// description with the generated fictitious joints (and massless links) added, and the records.
pub(crate) fn expand(
    desc: &ModelDescription,
    robot: &mut urdf_rs::Robot,
    ron: &str,
) -> Result<(ModelDescription, Vec<BeamInfo>), ModelError> {
    let mut desc = desc.clone();
    let mut infos = Vec::new();
    let beams = std::mem::take(&mut desc.beams);
    for b in &beams {
        let bad = |field: &str, reason: String| ModelError::BadBeam {
            file: ron.to_string(),
            link: b.link.clone(),
            field: field.to_string(),
            reason,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(field, format!("{v} must be finite and > 0"))) }
        };
        if b.segments == 0 {
            return Err(bad("segments", "N must be at least 1".into()));
        }
        positive("EI", b.EI)?;
        for (f, v) in [("EI_2", b.EI_2), ("GJ", b.GJ), ("rho_A", b.rho_A), ("mass", b.mass), ("length", b.length)] {
            if let Some(v) = v {
                positive(f, v)?;
            }
        }
        if b.rho_A.is_some() && b.mass.is_some() {
            return Err(bad("mass", "give rho_A or mass, not both".into()));
        }
        let Some(li) = robot.links.iter().position(|l| l.name == b.link) else {
            return Err(ModelError::UnknownLink { file: ron.to_string(), link: b.link.clone() });
        };
        if desc.end_point.link == b.link {
            return Err(bad(
                "link",
                "the end point is on the beam link itself; put it on the link beyond the beam (a `tip` link on a fixed joint)".into(),
            ));
        }
        let Some(parent) = robot.joints.iter().find(|j| j.child.link == b.link) else {
            return Err(bad("link", "the link has no parent joint: a beam hangs on a joint".into()));
        };
        if parent.joint_type == urdf_rs::JointType::Fixed {
            return Err(bad(
                "link",
                format!(
                    "its parent joint `{}` is fixed: declare the beam on the link of the moving joint it hangs on, or make the fixed joint part of that link",
                    parent.name
                ),
            ));
        }
        let children: Vec<usize> =
            robot.joints.iter().enumerate().filter(|(_, j)| j.parent.link == b.link).map(|(i, _)| i).collect();
        // The beam's end: the child joint on the way to the end point (or the only child).
        let on_path = |j: &urdf_rs::Joint| {
            let mut cur = desc.end_point.link.as_str();
            loop {
                if cur == j.child.link {
                    return true;
                }
                match robot.joints.iter().find(|k| k.child.link == cur) {
                    Some(k) => cur = k.parent.link.as_str(),
                    None => return false,
                }
            }
        };
        let end_child = children.iter().copied().find(|&i| on_path(&robot.joints[i]));
        let end_child = end_child.or(if children.len() == 1 { Some(children[0]) } else { None });
        let (axis, length) = match (b.axis, b.length, end_child) {
            (Some(a), Some(l), _) => (v3(a), l),
            (_, _, Some(c)) => {
                let o = Vector3::from(robot.joints[c].origin.xyz.0);
                let a = b.axis.map_or(o, v3);
                (a, b.length.unwrap_or(o.norm()))
            }
            _ => {
                return Err(bad(
                    "length",
                    "the link has no child joint on the chain: give `length` and `axis` (a beam needs an end)".into(),
                ));
            }
        };
        if !(axis.norm() > 1e-12 && length.is_finite() && length > 0.0) {
            return Err(bad("axis", "the beam has zero length (its child joint sits at the link origin)".into()));
        }
        let u = axis.normalize();
        if let Some(c) = end_child {
            let o = Vector3::from(robot.joints[c].origin.xyz.0);
            if (o - u * o.dot(&u)).norm() > 1e-9 * (1.0 + o.norm()) {
                return Err(bad(
                    "axis",
                    format!("the child joint's origin {:?} is not on the beam axis {:?}", o.as_slice(), u.as_slice()),
                ));
            }
        }
        let a1 = v3(b.bending_axis);
        if !(a1.norm() > 1e-12) || (a1.normalize().dot(&u)).abs() > 1e-9 {
            return Err(bad(
                "bending_axis",
                format!("{:?} must be non-zero and orthogonal to the beam axis {:?}", b.bending_axis, u.as_slice()),
            ));
        }
        let a1 = a1.normalize();
        let a2 = u.cross(&a1);
        let N = b.segments;
        let l = length / N as f64;
        let rho_A = match (b.rho_A, b.mass) {
            (Some(r), _) => r,
            (None, Some(m)) => m / length,
            (None, None) => {
                let m = robot.links[li].inertial.mass.value;
                if !(m.is_finite() && m > 0.0) {
                    return Err(bad("rho_A", format!("give rho_A or mass: the URDF link has mass {m}")));
                }
                m / length
            }
        };
        let ms = rho_A * l;
        // Thin rod about its centre: rho_A l^3 / 12 about the axes across it, none about its own.
        let I_across = ms * l * l / 12.0;
        let I = (nalgebra::Matrix3::identity() - u * u.transpose()) * I_across;
        let (k_root_f, k_inner_f) = match b.rule {
            BeamRule::Hencky | BeamRule::HenckyTip => (2.0, 1.0),
            BeamRule::Uniform => (1.0, 1.0),
            // l/(3L) = 1/(3N).
            BeamRule::Chord => (2.0 * (3 * b.segments) as f64 / (3 * b.segments - 1) as f64, 1.0),
        };
        let beta = match b.damping {
            BeamDamping::None => 0.0,
            BeamDamping::StiffnessProportional(beta) => {
                if !(beta.is_finite() && beta >= 0.0) {
                    return Err(bad("damping", format!("beta = {beta} must be finite and >= 0")));
                }
                beta
            }
            BeamDamping::FirstModeRatio(zeta) => {
                if !(zeta.is_finite() && zeta >= 0.0) {
                    return Err(bad("damping", format!("zeta = {zeta} must be finite and >= 0")));
                }
                let w1 = CLAMPED_FREE_BETA_L[0].powi(2) * (b.EI / (rho_A * length.powi(4))).sqrt();
                2.0 * zeta / w1
            }
        };
        // The hub: the beam link keeps its parent joint, loses its mass.
        robot.links[li].inertial = urdf_rs::Inertial::default();
        desc.massless_links.push(b.link.clone());
        // Per node: plane 1, then plane 2 and torsion through massless gimbal links.
        let mut planes: Vec<(&str, Vector3<f64>, f64)> = vec![("bend1", a1, b.EI)];
        if let Some(EI2) = b.EI_2 {
            planes.push(("bend2", a2, EI2));
        }
        if let Some(GJ) = b.GJ {
            planes.push(("twist", u, GJ));
        }
        let mut joints = Vec::new();
        let mut new_links = Vec::new();
        let mut new_joints = Vec::new();
        let mut prev = b.link.clone();
        for s in 0..N {
            let kf = if s == 0 { k_root_f } else { k_inner_f };
            let origin = if s == 0 { Vector3::zeros() } else { u * l };
            let seg = format!("{}_seg{s}", b.link);
            for (pi, (tag, ax, stiff)) in planes.iter().enumerate() {
                let last = pi + 1 == planes.len();
                let child = if last { seg.clone() } else { format!("{}_node{s}_{tag}", b.link) };
                let name = format!("{}_{tag}_{s}", b.link);
                new_joints.push(spring(
                    name.clone(),
                    &prev,
                    &child,
                    if pi == 0 { origin } else { Vector3::zeros() },
                    *ax,
                ));
                let k = kf * stiff / l;
                desc.fictitious.push(FictitiousJoint { joint: name.clone(), stiffness: k, damping: beta * k });
                joints.push(name);
                if !last {
                    new_links.push(link(child.clone(), 0.0, Vector3::zeros(), nalgebra::Matrix3::zeros()));
                    desc.massless_links.push(child.clone());
                }
                prev = child;
            }
            new_links.push(link(seg, ms, u * (l / 2.0), I));
        }
        // HenckyTip: a node at the free end, its springs `2 stiff / l`, carrying what sits at the tip.
        let tip_node = if b.rule == BeamRule::HenckyTip {
            let Some(c) = end_child else {
                return Err(bad("rule", "HenckyTip needs a child joint at the beam's tip (a body it carries)".into()));
            };
            let beyond = rotary_inertia_beyond(robot, c, &[a1, a2]);
            if let Some(i) = beyond.iter().position(|&j| !(j > 1e-12)) {
                return Err(bad(
                    "rule",
                    format!(
                        "HenckyTip: the body beyond the tip has no rotary inertia about bending axis {} ({:.3e} kg m^2), so the tip spring would carry no inertia; use Hencky (second order without a tip moment)",
                        i + 1,
                        beyond[i]
                    ),
                ));
            }
            let mut prev = format!("{}_seg{}", b.link, N - 1);
            for (pi, (tag, ax, stiff)) in planes.iter().enumerate() {
                let child = format!("{}_tip_{tag}", b.link);
                let name = format!("{}_{tag}_tip", b.link);
                new_joints.push(spring(
                    name.clone(),
                    &prev,
                    &child,
                    if pi == 0 { u * l } else { Vector3::zeros() },
                    *ax,
                ));
                let k = 2.0 * stiff / l;
                desc.fictitious.push(FictitiousJoint { joint: name.clone(), stiffness: k, damping: beta * k });
                joints.push(name);
                new_links.push(link(child.clone(), 0.0, Vector3::zeros(), nalgebra::Matrix3::zeros()));
                desc.massless_links.push(child.clone());
                prev = child;
            }
            Some(prev)
        } else {
            None
        };
        // Re-parent the link's children to the segment where they sit (with a tip node, what sits
        // at the tip goes on it).
        for &c in &children {
            let j = &mut robot.joints[c];
            let o = Vector3::from(j.origin.xyz.0);
            let along = o.dot(&u);
            if let Some(tip) = &tip_node
                && (along - length).abs() <= 1e-9 * (1.0 + length)
            {
                let local = o - u * length;
                j.origin.xyz = urdf_rs::Vec3([local.x, local.y, local.z]);
                j.parent.link = tip.clone();
                continue;
            }
            let s = ((along / l).floor().max(0.0) as usize).min(N - 1);
            let local = o - u * (s as f64 * l);
            j.origin.xyz = urdf_rs::Vec3([local.x, local.y, local.z]);
            j.parent.link = format!("{}_seg{s}", b.link);
        }
        if let (Some(c), Some(len)) = (end_child, b.length) {
            // A declared length moves the end joint to the beam's tip.
            let j = &mut robot.joints[c];
            if let Some(tip) = &tip_node {
                j.origin.xyz = urdf_rs::Vec3([0.0; 3]);
                j.parent.link = tip.clone();
            } else {
                let local = u * (len - (N - 1) as f64 * l);
                j.origin.xyz = urdf_rs::Vec3([local.x, local.y, local.z]);
                j.parent.link = format!("{}_seg{}", b.link, N - 1);
            }
        }
        robot.links.extend(new_links);
        robot.joints.extend(new_joints);
        infos.push(BeamInfo {
            link: b.link.clone(),
            segments: N,
            length,
            rho_A,
            EI: b.EI,
            rule: b.rule,
            k_root: k_root_f * b.EI / l,
            k_inner: k_inner_f * b.EI / l,
            joints,
        });
    }
    Ok((desc, infos))
}

#[cfg(feature = "load")]
/// The rotary inertia about each of `axes` (through the origin of joint `joint`, in the beam link's
/// axes at zero joint angles) of everything beyond that joint: each link's inertia about its centre
/// plus its mass times the squared distance of its centre from the axis.
fn rotary_inertia_beyond(robot: &urdf_rs::Robot, joint: usize, axes: &[Vector3<f64>]) -> Vec<f64> {
    use nalgebra::{Matrix3, Rotation3};
    let rot = |rpy: [f64; 3]| *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix();
    let mut out = vec![0.0; axes.len()];
    // (link, rotation and position of its frame in the joint's frame); the joint's own rotation
    // (its origin's rpy) turns the joint frame relative to the beam link.
    let j0 = &robot.joints[joint];
    let R0 = rot(j0.origin.rpy.0);
    let mut stack: Vec<(String, Matrix3<f64>, Vector3<f64>)> = vec![(j0.child.link.clone(), R0, Vector3::zeros())];
    while let Some((name, R, p)) = stack.pop() {
        if let Some(lk) = robot.links.iter().find(|l| l.name == name) {
            let m = lk.inertial.mass.value;
            let i = &lk.inertial.inertia;
            let Ic = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
            let Ri = R * rot(lk.inertial.origin.rpy.0);
            let c = p + R * Vector3::from(lk.inertial.origin.xyz.0);
            for (o, a) in out.iter_mut().zip(axes) {
                let a = a.normalize();
                let r_perp = c - a * c.dot(&a);
                *o += (Ri.transpose() * a).dot(&(Ic * (Ri.transpose() * a))) + m * r_perp.norm_squared();
            }
        }
        for j in robot.joints.iter().filter(|j| j.parent.link == name) {
            stack.push((j.child.link.clone(), R * rot(j.origin.rpy.0), p + R * Vector3::from(j.origin.xyz.0)));
        }
    }
    out
}

/// The first `count` roots `x = beta L` of the frequency equation of a uniform cantilever (clamped
/// at `x = 0`) carrying at its free end a body of mass `M = mass_ratio rho_A L` (its centre at the
/// tip) and rotary inertia `J = inertia_ratio rho_A L^3` about the bending axis. With
/// `y = A (cos bx - cosh bx) + B (sin bx - sinh bx)` (clamped: `y(0) = y'(0) = 0`), the tip
/// conditions `EI y''(L) = J omega^2 y'(L)` (the body's rotation) and `EI y'''(L) = -M omega^2
/// y(L)` (its translation), with `omega^2 = b^4 EI / rho_A`, give for `(A, B)`
/// `[[-(c + ch) + j x^3 (s + sh), -(s + sh) - j x^3 (c - ch)], [(s - sh) + mu x (c - ch), -(c + ch) + mu x (s - sh)]]`,
/// whose determinant vanishes. Its limits: the clamped-free roots (`mu = j = 0`: `2 (1 + c ch)`)
/// and the tip-mass equation `1 + c ch + mu x (c sh - s ch) = 0` (`j = 0`). Frequencies
/// `omega = x^2 sqrt(EI / (rho_A L^4))`. Found by a sign scan (step 1e-3) and bisection on `x` in
/// (0.01, 40); the determinant is scaled by `cosh^2 x` so that it stays finite.
pub fn clamped_tip_body_roots(mass_ratio: f64, inertia_ratio: f64, count: usize) -> Vec<f64> {
    let (mu, j) = (mass_ratio, inertia_ratio);
    let det = |x: f64| {
        let (s, c, sh, ch) = (x.sin(), x.cos(), x.sinh(), x.cosh());
        let x3 = x * x * x;
        let a11 = -(c + ch) + j * x3 * (s + sh);
        let a12 = -(s + sh) - j * x3 * (c - ch);
        let a21 = (s - sh) + mu * x * (c - ch);
        let a22 = -(c + ch) + mu * x * (s - sh);
        (a11 * a22 - a12 * a21) / (ch * ch)
    };
    let mut out = Vec::new();
    let (mut x, dx) = (0.01, 1e-3);
    let mut f = det(x);
    while out.len() < count && x < 40.0 {
        let x2 = x + dx;
        let f2 = det(x2);
        if f.signum() != f2.signum() {
            let (mut a, mut b) = (x, x2);
            let fa = f;
            for _ in 0..100 {
                let m = 0.5 * (a + b);
                if det(m).signum() == fa.signum() { a = m } else { b = m }
            }
            out.push(0.5 * (a + b));
        }
        x = x2;
        f = f2;
    }
    out
}

/// The first `count` roots `x = beta L` of the frequency equation of a uniform beam clamped to a
/// hub that turns freely (no torque) with inertia `J_h = jh_ratio rho_A L^3`, free at the tip:
/// `J_h theta_ddot = EI y''(0)` (the hub's angular momentum balance), `y(0) = 0`,
/// `y'(0) = theta`, `y''(L) = y'''(L) = 0`. With `y = A cos bx + B sin bx + C cosh bx + D sinh bx`
/// and `A = -C`, the determinant of the remaining conditions in `(B, C, D)`,
/// `[[-s, c + ch, sh], [-c, sh - s, ch], [r, 2, r]]`, `r = jh_ratio x^3`, vanishes. Its limits are
/// the pinned-free (`jh_ratio -> 0`: tan x = tanh x) and the clamped-free roots (`-> inf`).
/// The frequencies are `omega = x^2 sqrt(EI / (rho_A L^4))`. A closed-form reference, found by a
/// sign scan and bisection on `x` in (0.05, 40).
pub fn hub_beam_roots(jh_ratio: f64, count: usize) -> Vec<f64> {
    let det = |x: f64| {
        let (s, c, sh, ch) = (x.sin(), x.cos(), x.sinh(), x.cosh());
        let r = jh_ratio * x.powi(3);
        let M = nalgebra::Matrix3::new(-s, c + ch, sh, -c, sh - s, ch, r, 2.0, r);
        M.determinant() / ch.powi(2)
    };
    let mut roots = Vec::new();
    let mut x = 0.05;
    let h = 1e-3;
    while roots.len() < count && x < 40.0 {
        if det(x).signum() != det(x + h).signum() {
            let (mut lo, mut hi) = (x, x + h);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if det(lo).signum() == det(mid).signum() { lo = mid } else { hi = mid }
            }
            roots.push(0.5 * (lo + hi));
        }
        x += h;
    }
    roots
}
