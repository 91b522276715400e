//! The robot description of a flexible serial manipulator (Bodur & Sezer 1993, §2).
//!
//! A flexible link is approximated by rigid sublinks joined by spring **fictitious joints**
//! (Fig. 1); the model then has `n` actual joints `q` and `m` fictitious joints `delta`, with
//! generalised coordinates ordered as in eq. (2.1): `x = [q; delta]`.
//!
//! A [`Model`] is built once from a URDF (geometry, masses, inertias) and a RON
//! [`ModelDescription`] (which joints are fictitious, their `K_s` and `K_d` of eq. (2.2),
//! actuator reflected inertias and damping `B_qq`, the end point and its task space, gravity).
//! Nothing mutates a `Model` after it is built; algorithms live in `flexarm-dynamics`.
//!
//! Fixed joints are folded away at load time: their child links' inertias are merged into the
//! moving body they hang on, so each [`Body`] is one moving joint and the rigid body behind it.
//!
//! # Limitations
//! Read from URDF: `<joint type origin parent child axis dynamics/@damping>` and
//! `<link><inertial>` (origin, mass, inertia). Ignored: `<visual>`, `<collision>`, `<material>`,
//! `<limit>` (effort, velocity and position limits), `<calibration>`, `<mimic>`,
//! `<safety_controller>`, `<dynamics friction>`, `<transmission>` and `<gazebo>` elements.
//! Only serial chains of revolute, continuous, prismatic and fixed joints are supported.

#![allow(non_snake_case)]

mod description;
mod error;
pub mod generate;
pub mod sample;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::Path;

pub use description::{Actuator, EndPointSpec, FictitiousJoint, ModelDescription, TaskSpace};
pub use error::ModelError;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (URDF revolute or continuous).
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// Whether a coordinate is an actual joint `q` or a fictitious joint `delta`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoordKind {
    /// Actuated joint, one of `q`.
    Actual,
    /// Spring joint, one of `delta`.
    Fictitious,
}

/// Index of a body (moving joint) in chain order from the base, 0-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BodyIdx(pub usize);

/// Index of a generalised coordinate in the order of eq. (2.1): `q` (0..n) then `delta` (n..n+m).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CoordIdx(pub usize);

/// A moving joint and the rigid body it carries, in the frame conventions of URDF.
///
/// The body frame is the joint's child frame: `parent_T_body = origin * motion(axis, x)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// URDF joint name.
    pub joint: String,
    /// URDF child-link name (the first link of the body).
    pub link: String,
    /// Joint kind.
    pub kind: JointKind,
    /// Actual or fictitious.
    pub coord_kind: CoordKind,
    /// Coordinate index of this joint in eq. (2.1) order.
    pub coord: CoordIdx,
    /// Rotation of the joint origin in the parent body frame (fixed joints folded in).
    pub origin_rot: Matrix3<f64>,
    /// Translation of the joint origin in the parent body frame (m).
    pub origin_pos: Vector3<f64>,
    /// Unit joint axis in the body (child) frame.
    pub axis: Vector3<f64>,
    /// Mass (kg), of all links rigidly attached.
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in body-frame axes (kg m^2).
    pub inertia_com: Matrix3<f64>,
}

/// The partition of the coordinates into `q` and `delta` (eq. 2.1), kept as data.
///
/// The chain order (from the base) is not the coordinate order: in the paper's arm the chain
/// runs `q1 -> delta -> q2` while the coordinates are `[q1, q2, delta]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Coords {
    coord_of_body: Vec<CoordIdx>,
    body_of_coord: Vec<BodyIdx>,
    n: usize,
    m: usize,
}

impl Coords {
    /// Number of actual joints `n`.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of fictitious joints `m`.
    pub fn m(&self) -> usize {
        self.m
    }
    /// Total number of coordinates `n + m`.
    pub fn nv(&self) -> usize {
        self.n + self.m
    }
    /// Coordinate index of a body's joint.
    pub fn coord_of(&self, body: BodyIdx) -> CoordIdx {
        self.coord_of_body[body.0]
    }
    /// Body that a coordinate belongs to.
    pub fn body_of(&self, coord: CoordIdx) -> BodyIdx {
        self.body_of_coord[coord.0]
    }
    /// Kind of a coordinate.
    pub fn kind(&self, coord: CoordIdx) -> CoordKind {
        if coord.0 < self.n { CoordKind::Actual } else { CoordKind::Fictitious }
    }
}

/// The end point: a point fixed in a body, with the orientation of its frame.
#[derive(Clone, Debug, PartialEq)]
pub struct EndPoint {
    /// Body carrying the end point.
    pub body: BodyIdx,
    /// Position in the body frame (m).
    pub offset: Vector3<f64>,
    /// Orientation of the end frame in the body frame (used by orientation task spaces).
    pub rot: Matrix3<f64>,
}

/// An immutable flexible-manipulator model.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    name: String,
    bodies: Vec<Body>,
    coords: Coords,
    end_point: EndPoint,
    task_space: TaskSpace,
    gravity: Vector3<f64>,
    armature: Vec<f64>,
    damping: Vec<f64>,
    stiffness: Vec<f64>,
    spring_damping: Vec<f64>,
}

/// Where a description's text came from, for error messages.
#[derive(Clone, Copy, Debug)]
pub struct Sources<'a> {
    /// Name of the RON file (or `<string>`).
    pub ron: &'a str,
    /// Name of the URDF file (or `<string>`).
    pub urdf: &'a str,
}

impl Model {
    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Bodies in chain order from the base.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// The `q`/`delta` partition.
    pub fn coords(&self) -> &Coords {
        &self.coords
    }
    /// Number of actual joints `n`.
    pub fn n(&self) -> usize {
        self.coords.n
    }
    /// Number of fictitious joints `m`.
    pub fn m(&self) -> usize {
        self.coords.m
    }
    /// Number of coordinates `n + m`.
    pub fn nv(&self) -> usize {
        self.coords.nv()
    }
    /// The end point.
    pub fn end_point(&self) -> &EndPoint {
        &self.end_point
    }
    /// Task-space coordinates of the end point.
    pub fn task_space(&self) -> TaskSpace {
        self.task_space
    }
    /// Gravity in the base frame (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Reflected actuator inertia per coordinate (0 for fictitious joints), added to the diagonal of `A_qq`.
    pub fn armature(&self) -> &[f64] {
        &self.armature
    }
    /// Diagonal of `B_qq` (n): actuator viscous damping, eq. (2.1).
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }
    /// Diagonal of `K_s` (m), eq. (2.2).
    pub fn stiffness(&self) -> &[f64] {
        &self.stiffness
    }
    /// Diagonal of `K_d` (m), eq. (2.2).
    pub fn spring_damping(&self) -> &[f64] {
        &self.spring_damping
    }
    /// Index of the body whose joint is named `joint`.
    pub fn body_by_joint(&self, joint: &str) -> Option<BodyIdx> {
        self.bodies.iter().position(|b| b.joint == joint).map(BodyIdx)
    }
    /// Total mass of the moving bodies (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// A copy of this model with other spring constants `K_s` (one per fictitious joint).
    ///
    /// Parameter studies (e.g. the rigid limit of very stiff joints) use this; the original is untouched.
    pub fn with_stiffness(&self, stiffness: &[f64]) -> Result<Model, ModelError> {
        assert_eq!(stiffness.len(), self.m(), "one stiffness per fictitious joint");
        for (i, &k) in stiffness.iter().enumerate() {
            if !(k.is_finite() && k >= 0.0) {
                let body = self.coords.body_of(CoordIdx(self.n() + i));
                return Err(ModelError::NegativeStiffness { joint: self.bodies[body.0].joint.clone(), value: k });
            }
        }
        let mut out = self.clone();
        out.stiffness = stiffness.to_vec();
        Ok(out)
    }

    /// A copy with a rigid payload fixed to the end frame: `mass` (kg) with its centre of mass at
    /// `com` and rotational inertia `inertia` about it (both in end-frame coordinates), merged into
    /// the end point's body by the parallel-axis theorem. A model for "controller model != plant".
    pub fn with_payload(&self, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Result<Model, ModelError> {
        let link = format!("payload on {}", self.bodies[self.end_point.body.0].link);
        if !(mass.is_finite() && mass >= 0.0) || com.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonPositiveMass { link, mass });
        }
        check_inertia(&link, &inertia, mass == 0.0)?;
        let mut out = self.clone();
        let ep = &self.end_point;
        let body = &mut out.bodies[ep.body.0];
        let own = MassProps { mass: body.mass, com: body.com, inertia: body.inertia_com };
        let load = MassProps { mass, com: ep.offset + ep.rot * com, inertia: ep.rot * inertia * ep.rot.transpose() };
        let merged = own.merge(&load);
        body.mass = merged.mass;
        body.com = merged.com;
        body.inertia_com = merged.inertia;
        Ok(out)
    }

    /// A copy whose every body has its mass and rotational inertia scaled by `1 + u`, `u` drawn
    /// uniformly from `[-fraction, fraction]` per body by a generator seeded with `seed` (the same
    /// seed gives the same copy): a model error for robustness runs. `0 <= fraction < 1`.
    pub fn with_inertia_error(&self, fraction: f64, seed: u64) -> Result<Model, ModelError> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(ModelError::NegativeParameter {
                joint: "(all bodies)".into(),
                field: "inertia error fraction in [0, 1)",
                value: fraction,
            });
        }
        let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut uniform = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let r = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            ((r >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut out = self.clone();
        for body in &mut out.bodies {
            let scale = 1.0 + fraction * (2.0 * uniform() - 1.0);
            body.mass *= scale;
            body.inertia_com *= scale;
        }
        Ok(out)
    }

    /// Loads a model from a RON description file; its `urdf` path is relative to the RON file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let ron_text = read(path)?;
        let desc = parse_description(&ron_text, &path.display().to_string())?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&desc.urdf);
        let urdf_text = read(&urdf_path)?;
        Model::from_description(
            &desc,
            &urdf_text,
            Sources { ron: &path.display().to_string(), urdf: &urdf_path.display().to_string() },
        )
    }

    /// Builds a model from RON text and the URDF text it names (no IO).
    pub fn from_strs(ron_text: &str, urdf_text: &str, sources: Sources<'_>) -> Result<Model, ModelError> {
        let desc = parse_description(ron_text, sources.ron)?;
        Model::from_description(&desc, urdf_text, sources)
    }

    /// Builds a model from a parsed description and URDF text (no IO).
    pub fn from_description(
        desc: &ModelDescription,
        urdf_text: &str,
        sources: Sources<'_>,
    ) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(urdf_text)
            .map_err(|e| ModelError::Urdf { file: sources.urdf.to_string(), msg: e.to_string() })?;
        build(desc, &robot, sources)
    }
}

fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })
}

/// Parses a RON model description, reporting the line and column of a syntax error.
pub fn parse_description(text: &str, file: &str) -> Result<ModelDescription, ModelError> {
    ron::from_str(text).map_err(|e: ron::error::SpannedError| ModelError::Ron {
        file: file.to_string(),
        line: e.span.start.line,
        col: e.span.start.col,
        msg: e.code.to_string(),
    })
}

/// A rigid transform `(R, p)`: maps child coordinates `x` to `R x + p`.
#[derive(Clone, Copy, Debug)]
struct Iso {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Iso {
    fn identity() -> Iso {
        Iso { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    fn from_pose(pose: &urdf_rs::Pose) -> Iso {
        let [roll, pitch, yaw] = pose.rpy.0;
        Iso { r: *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(), p: Vector3::from(pose.xyz.0) }
    }
    fn then(&self, child: &Iso) -> Iso {
        Iso { r: self.r * child.r, p: self.p + self.r * child.p }
    }
}

/// Mass properties in some frame: mass, centre of mass, inertia about the COM.
#[derive(Clone, Copy, Debug)]
struct MassProps {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl MassProps {
    /// Mass properties of a URDF link expressed in a frame where the link frame is `t`.
    fn of_link(link: &urdf_rs::Link, t: &Iso) -> MassProps {
        let i = &link.inertial;
        let frame = t.then(&Iso::from_pose(&i.origin));
        let I = i.inertia.clone();
        #[rustfmt::skip]
        let I_local = Matrix3::new(
            I.ixx, I.ixy, I.ixz,
            I.ixy, I.iyy, I.iyz,
            I.ixz, I.iyz, I.izz,
        );
        MassProps { mass: i.mass.value, com: frame.p, inertia: frame.r * I_local * frame.r.transpose() }
    }
    /// Combined mass properties (parallel-axis theorem).
    fn merge(&self, other: &MassProps) -> MassProps {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return MassProps { mass, com: self.com, inertia: self.inertia + other.inertia };
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |mp: &MassProps| {
            let d = mp.com - com;
            mp.inertia + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mp.mass
        };
        MassProps { mass, com, inertia: shift(self) + shift(other) }
    }
}

/// Checks that an inertia tensor is physically consistent: symmetric with principal moments
/// `>= 0` satisfying the triangle inequalities `I_a + I_b >= I_c` (a slender rod's zero axial moment is valid).
///
/// With `degenerate_ok` (a link declared massless) only the non-negativity is checked: such a link
/// is an idealised carrier of rotational inertia about its joint axis.
pub fn check_inertia(link: &str, I: &Matrix3<f64>, degenerate_ok: bool) -> Result<(), ModelError> {
    let bad = |reason: String| Err(ModelError::InconsistentInertia { link: link.to_string(), reason });
    if I.iter().any(|v| !v.is_finite()) {
        return bad("non-finite entry".into());
    }
    let eig = I.symmetric_eigenvalues();
    let scale = eig.iter().fold(0.0_f64, |a, &b| a.max(b.abs()));
    // Round-off of the eigen-solver and of the URDF's printed digits: relative 1e-9 of the largest moment.
    let tol = 1e-9 * scale.max(f64::MIN_POSITIVE);
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if a < -tol || b < -tol || c < -tol {
        return bad(format!("negative principal moment (principal moments {a:.6e}, {b:.6e}, {c:.6e})"));
    }
    if degenerate_ok {
        return Ok(());
    }
    for (x, y, z) in [(a, b, c), (b, c, a), (c, a, b)] {
        if x + y < z - tol {
            return bad(format!("triangle inequality violated: {x:.6e} + {y:.6e} < {z:.6e}"));
        }
    }
    Ok(())
}

fn nonneg(joint: &str, field: &'static str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::NegativeParameter { joint: joint.to_string(), field, value })
    }
}

fn build(desc: &ModelDescription, robot: &urdf_rs::Robot, sources: Sources<'_>) -> Result<Model, ModelError> {
    use urdf_rs::JointType;
    let links: BTreeMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    for j in &robot.joints {
        match j.joint_type {
            JointType::Revolute | JointType::Continuous | JointType::Prismatic | JointType::Fixed => {}
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        }
        for l in [&j.parent.link, &j.child.link] {
            if !links.contains_key(l.as_str()) {
                return Err(ModelError::Urdf {
                    file: sources.urdf.to_string(),
                    msg: format!("joint `{}` refers to link `{l}`, which is not defined", j.name),
                });
            }
        }
    }
    // Topology: a serial chain.
    let mut parents: BTreeMap<&str, usize> = BTreeMap::new();
    let mut children: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
    for j in &robot.joints {
        *parents.entry(j.child.link.as_str()).or_default() += 1;
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    for (l, &c) in &parents {
        if c > 1 {
            return Err(ModelError::ClosedChain { link: l.to_string(), parents: c });
        }
    }
    for (l, js) in &children {
        if js.len() > 1 {
            return Err(ModelError::Branching { link: l.to_string(), children: js.len() });
        }
    }
    let roots: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).filter(|l| !parents.contains_key(l)).collect();
    if roots.is_empty() {
        let link = robot.links.first().map(|l| l.name.clone()).unwrap_or_default();
        return Err(ModelError::ClosedChain { link, parents: 1 });
    }
    if roots.len() > 1 {
        return Err(ModelError::MultipleRoots { count: roots.len(), names: roots.join(", ") });
    }
    // Walk the chain from the root.
    let mut chain: Vec<&urdf_rs::Joint> = Vec::new();
    let mut cur = roots[0];
    while let Some(js) = children.get(cur) {
        chain.push(js[0]);
        cur = js[0].child.link.as_str();
        if chain.len() > robot.joints.len() {
            return Err(ModelError::ClosedChain { link: cur.to_string(), parents: 1 });
        }
    }
    // Roles from the description.
    let urdf_joint = |name: &str| robot.joints.iter().find(|j| j.name == name);
    let mut fict: BTreeMap<&str, &FictitiousJoint> = BTreeMap::new();
    for f in &desc.fictitious {
        let Some(j) = urdf_joint(&f.joint) else {
            return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: f.joint.clone() });
        };
        if j.joint_type == JointType::Fixed {
            return Err(ModelError::BadJointRole {
                file: sources.ron.to_string(),
                joint: f.joint.clone(),
                reason: "a fictitious joint must be revolute, continuous or prismatic, not fixed".into(),
            });
        }
        if !(f.stiffness.is_finite() && f.stiffness >= 0.0) {
            return Err(ModelError::NegativeStiffness { joint: f.joint.clone(), value: f.stiffness });
        }
        nonneg(&f.joint, "damping", f.damping)?;
        if fict.insert(f.joint.as_str(), f).is_some() {
            return Err(ModelError::BadJointRole {
                file: sources.ron.to_string(),
                joint: f.joint.clone(),
                reason: "listed twice as fictitious".into(),
            });
        }
    }
    let mut acts: BTreeMap<&str, &Actuator> = BTreeMap::new();
    for a in &desc.actuators {
        let Some(j) = urdf_joint(&a.joint) else {
            return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: a.joint.clone() });
        };
        let reason = if j.joint_type == JointType::Fixed {
            Some("an actuator cannot drive a fixed joint")
        } else if fict.contains_key(a.joint.as_str()) {
            Some("a joint cannot be both fictitious and actuated")
        } else if acts.contains_key(a.joint.as_str()) {
            Some("listed twice as an actuator")
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(ModelError::BadJointRole {
                file: sources.ron.to_string(),
                joint: a.joint.clone(),
                reason: reason.into(),
            });
        }
        nonneg(&a.joint, "reflected_inertia", a.reflected_inertia)?;
        if let Some(d) = a.damping {
            nonneg(&a.joint, "damping", d)?;
        }
        acts.insert(a.joint.as_str(), a);
    }
    for l in desc.massless_links.iter().chain(&desc.unchecked_inertia_links) {
        if !links.contains_key(l.as_str()) {
            return Err(ModelError::UnknownLink { file: sources.ron.to_string(), link: l.clone() });
        }
    }
    if !links.contains_key(desc.end_point.link.as_str()) {
        return Err(ModelError::UnknownLink { file: sources.ron.to_string(), link: desc.end_point.link.clone() });
    }
    // Check every link's own inertia, and masses >= 0.
    for l in &robot.links {
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(ModelError::NonPositiveMass { link: l.name.clone(), mass: m });
        }
        let MassProps { inertia, .. } = MassProps::of_link(l, &Iso::identity());
        let exempt = desc.massless_links.contains(&l.name) || desc.unchecked_inertia_links.contains(&l.name);
        check_inertia(&l.name, &inertia, exempt)?;
    }

    // Fold fixed joints; create one body per moving joint.
    struct Pending {
        joint: String,
        link: String,
        kind: JointKind,
        fictitious: bool,
        origin: Iso,
        axis: Vector3<f64>,
        props: MassProps,
        damping_urdf: f64,
    }
    let mut bodies: Vec<Pending> = Vec::new();
    // Transform from the current body frame (or base) to the frame of the chain's current link.
    let mut t = Iso::identity();
    // Link name -> (body index, or None for base-fixed; transform body->link).
    let mut link_frame: BTreeMap<&str, (Option<usize>, Iso)> = BTreeMap::new();
    link_frame.insert(roots[0], (None, Iso::identity()));
    for j in &chain {
        let origin = Iso::from_pose(&j.origin);
        let child = links[j.child.link.as_str()];
        match j.joint_type {
            JointType::Fixed => {
                t = t.then(&origin);
                if let Some(b) = bodies.last_mut() {
                    b.props = b.props.merge(&MassProps::of_link(child, &t));
                }
                link_frame.insert(child.name.as_str(), (bodies.len().checked_sub(1), t));
            }
            _ => {
                let a = Vector3::from(j.axis.xyz.0);
                let norm = a.norm();
                if !(norm.is_finite() && norm > 1e-12) {
                    return Err(ModelError::BadAxis { joint: j.name.clone(), axis: j.axis.xyz.0 });
                }
                bodies.push(Pending {
                    joint: j.name.clone(),
                    link: child.name.clone(),
                    kind: if j.joint_type == JointType::Prismatic { JointKind::Prismatic } else { JointKind::Revolute },
                    fictitious: fict.contains_key(j.name.as_str()),
                    origin: t.then(&origin),
                    axis: a / norm,
                    props: MassProps::of_link(child, &Iso::identity()),
                    damping_urdf: j.dynamics.as_ref().map_or(0.0, |d| d.damping),
                });
                t = Iso::identity();
                link_frame.insert(child.name.as_str(), (Some(bodies.len() - 1), t));
            }
        }
    }
    if bodies.is_empty() {
        return Err(ModelError::NoJoints);
    }
    for f in fict.keys() {
        if !bodies.iter().any(|b| b.joint == *f) {
            return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: f.to_string() });
        }
    }
    for b in &bodies {
        let massless = desc.massless_links.contains(&b.link);
        if b.props.mass <= 0.0 && !massless {
            return Err(ModelError::NonPositiveMass { link: b.link.clone(), mass: b.props.mass });
        }
        check_inertia(&b.link, &b.props.inertia, massless || desc.unchecked_inertia_links.contains(&b.link))?;
    }
    // Coordinates: actual joints first (chain order), then fictitious (chain order), eq. (2.1).
    let n = bodies.iter().filter(|b| !b.fictitious).count();
    let m = bodies.len() - n;
    let mut coord_of_body = Vec::with_capacity(bodies.len());
    let mut body_of_coord = vec![BodyIdx(0); bodies.len()];
    let (mut iq, mut id) = (0, n);
    for (i, b) in bodies.iter().enumerate() {
        let c = if b.fictitious {
            id += 1;
            id - 1
        } else {
            iq += 1;
            iq - 1
        };
        coord_of_body.push(CoordIdx(c));
        body_of_coord[c] = BodyIdx(i);
    }
    let coords = Coords { coord_of_body, body_of_coord, n, m };
    let mut armature = vec![0.0; n + m];
    let mut damping = vec![0.0; n];
    let mut stiffness = vec![0.0; m];
    let mut spring_damping = vec![0.0; m];
    for (i, b) in bodies.iter().enumerate() {
        let c = coords.coord_of_body[i].0;
        if b.fictitious {
            let f = fict[b.joint.as_str()];
            stiffness[c - n] = f.stiffness;
            spring_damping[c - n] = f.damping;
        } else {
            nonneg(&b.joint, "URDF dynamics damping", b.damping_urdf)?;
            damping[c] = b.damping_urdf;
            if let Some(a) = acts.get(b.joint.as_str()) {
                armature[c] = a.reflected_inertia;
                if let Some(d) = a.damping {
                    damping[c] = d;
                }
            }
        }
    }
    // End point.
    let (body, frame) = match link_frame.get(desc.end_point.link.as_str()) {
        Some((Some(b), f)) => (*b, *f),
        _ => return Err(ModelError::BadEndPoint { link: desc.end_point.link.clone() }),
    };
    let (ox, oy, oz) = desc.end_point.offset;
    let end_point =
        EndPoint { body: BodyIdx(body), offset: frame.p + frame.r * Vector3::new(ox, oy, oz), rot: frame.r };
    let (gx, gy, gz) = desc.gravity;
    let gravity = Vector3::new(gx, gy, gz);
    if gravity.iter().any(|g| !g.is_finite()) {
        return Err(ModelError::NegativeParameter { joint: "<model>".into(), field: "gravity", value: f64::NAN });
    }
    let bodies = bodies
        .into_iter()
        .enumerate()
        .map(|(i, b)| Body {
            joint: b.joint,
            link: b.link,
            kind: b.kind,
            coord_kind: if b.fictitious { CoordKind::Fictitious } else { CoordKind::Actual },
            coord: coords.coord_of_body[i],
            origin_rot: b.origin.r,
            origin_pos: b.origin.p,
            axis: b.axis,
            mass: b.props.mass,
            com: b.props.com,
            inertia_com: b.props.inertia,
        })
        .collect();
    Ok(Model {
        name: desc.name.clone(),
        bodies,
        coords,
        end_point,
        task_space: desc.task_space,
        gravity,
        armature,
        damping,
        stiffness,
        spring_damping,
    })
}
