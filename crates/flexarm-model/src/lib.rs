#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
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

pub mod beam;
#[cfg(feature = "load")]
mod build;
pub mod builder;
mod description;
mod error;
#[cfg(feature = "load")]
pub mod extensions;
#[cfg(feature = "load")]
pub mod fixtures;
#[cfg(feature = "load")]
pub mod generate;
#[cfg(feature = "load")]
pub mod sample;

#[cfg(all(test, feature = "load"))]
mod tests;

#[cfg(feature = "load")]
use std::path::Path;

#[cfg(feature = "load")]
use build::build;
use builder::MassProps;
pub use builder::{ModelBuilder, check_inertia};
pub use description::{Actuator, EndPointSpec, FictitiousJoint, LockedJoint, ModelDescription, TaskSpace};
pub use error::ModelError;
use nalgebra::{Matrix3, Vector3};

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
    /// The numbering of eq. (2.1) for a chain whose bodies (from the base) are fictitious where
    /// `fictitious` says: actual joints first, then fictitious, each in chain order.
    pub(crate) fn of_chain(fictitious: &[bool]) -> Coords {
        let n = fictitious.iter().filter(|f| !**f).count();
        let m = fictitious.len() - n;
        let mut coord_of_body = Vec::with_capacity(fictitious.len());
        let mut body_of_coord = vec![BodyIdx(0); fictitious.len()];
        let (mut iq, mut id) = (0, n);
        for (i, &f) in fictitious.iter().enumerate() {
            let c = if f { &mut id } else { &mut iq };
            coord_of_body.push(CoordIdx(*c));
            body_of_coord[*c] = BodyIdx(i);
            *c += 1;
        }
        Coords { coord_of_body, body_of_coord, n, m }
    }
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
    folded: Vec<FoldedLink>,
    locked: Vec<Locked>,
    beams: Vec<beam::BeamInfo>,
    urdf_ignored: Vec<String>,
}

/// A joint the description locked: treated as fixed at `position`.
#[derive(Clone, Debug, PartialEq)]
pub struct Locked {
    /// The URDF joint.
    pub joint: String,
    /// Its position (rad or m).
    pub position: f64,
    /// On the chain to the end point (its coordinate removed) rather than on a side branch.
    pub on_chain: bool,
}

/// A URDF link that is not the first link of a body: its mass was merged into the body it hangs
/// on (a fixed joint on the chain, a fixed or locked side branch), or into the fixed base.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldedLink {
    /// The URDF link.
    pub link: String,
    /// The first link of the body it was folded into, or `None` for the fixed base.
    pub onto: Option<String>,
    /// Its mass (kg); 0 for a frame-only link.
    pub mass: f64,
    /// Whether it hangs on a side branch (off the path from the root to the end point).
    pub side_branch: bool,
    /// Whether a locked joint lies between it and the body.
    pub behind_lock: bool,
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
    /// The coordinates' names in `x = [q; delta]` order: each one's URDF joint name.
    pub fn coordinate_names(&self) -> Vec<String> {
        (0..self.nv()).map(|c| self.bodies[self.coords.body_of(CoordIdx(c)).0].joint.clone()).collect()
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
    /// The links folded into a body (or into the fixed base) at load time, in tree order.
    pub fn folded(&self) -> &[FoldedLink] {
        &self.folded
    }
    /// The joints the description locked (treated as fixed at `position`).
    pub fn locked(&self) -> &[Locked] {
        &self.locked
    }
    /// The links generated from beam properties, with their rule and springs.
    pub fn beams(&self) -> &[beam::BeamInfo] {
        &self.beams
    }
    /// What the URDF had that flexarm ignored (tool extensions: attributes and elements of
    /// undeclared namespace prefixes, `<gazebo>`, `<mujoco>`, `<transmission>`), with counts
    /// (`extensions::strip`).
    pub fn urdf_ignored(&self) -> &[String] {
        &self.urdf_ignored
    }

    /// A plain-text summary: the bodies in chain order with their joint, coordinate, kind,
    /// `K_s`/`K_d`, armature, damping and mass; then what was folded into each body (and the
    /// folded mass per body), what was locked, the end point, the task space and the total mass.
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(s, "model `{}`: n = {} actual, m = {} fictitious joints", self.name, self.n(), self.m());
        let _ = writeln!(
            s,
            "{:<3} {:<24} {:<20} {:>5} {:<10} {:>10} {:>8} {:>9} {:>8} {:>9} {:>10}",
            "#",
            "joint",
            "body (first link)",
            "coord",
            "kind",
            "K_s",
            "K_d",
            "armature",
            "damping",
            "mass kg",
            "folded kg"
        );
        for (i, b) in self.bodies.iter().enumerate() {
            let c = b.coord.0;
            let (kind, ks, kd, arm, damp) = match b.coord_kind {
                CoordKind::Actual => (
                    "actual",
                    "-".into(),
                    "-".into(),
                    format!("{:.4}", self.armature[c]),
                    format!("{:.4}", self.damping[c]),
                ),
                CoordKind::Fictitious => (
                    "fictitious",
                    format!("{:.4e}", self.stiffness[c - self.n()]),
                    format!("{:.4}", self.spring_damping[c - self.n()]),
                    "-".into(),
                    "-".into(),
                ),
            };
            let folded: f64 = 0.0
                + self
                    .folded
                    .iter()
                    .filter(|f| f.onto.as_deref() == Some(b.link.as_str()))
                    .map(|f| f.mass)
                    .sum::<f64>();
            let _ = writeln!(
                s,
                "{:<3} {:<24} {:<20} {:>5} {:<10} {:>10} {:>8} {:>9} {:>8} {:>9.4} {:>10.4}",
                i, b.joint, b.link, c, kind, ks, kd, arm, damp, b.mass, folded
            );
        }
        if !self.folded.is_empty() {
            let _ = writeln!(s, "folded links (mass merged into the body they hang on):");
            for f in &self.folded {
                let _ = writeln!(
                    s,
                    "  {:<24} -> {:<20} {:>9.4} kg{}{}",
                    f.link,
                    f.onto.as_deref().unwrap_or("(fixed base)"),
                    f.mass,
                    if f.side_branch { "  side branch" } else { "  on the chain" },
                    if f.behind_lock { ", behind a locked joint" } else { "" }
                );
            }
        }
        for l in &self.locked {
            let place = if l.on_chain { "on the chain: its coordinate removed" } else { "on a side branch" };
            let _ = writeln!(s, "locked joint `{}` at {} ({place})", l.joint, l.position);
        }
        let ep = &self.end_point;
        let _ = writeln!(
            s,
            "end point: body {} (`{}`), offset ({:.4}, {:.4}, {:.4}) m; task space {:?}; gravity ({}, {}, {}) m/s^2",
            ep.body.0,
            self.bodies[ep.body.0].link,
            ep.offset.x,
            ep.offset.y,
            ep.offset.z,
            self.task_space,
            self.gravity.x,
            self.gravity.y,
            self.gravity.z
        );
        if !self.urdf_ignored.is_empty() {
            let _ = writeln!(s, "ignored in the URDF (not used by flexarm): {}", self.urdf_ignored.join(", "));
        }
        for b in &self.beams {
            let _ = writeln!(
                s,
                "beam `{}`: {} segments of {:.4} m, rho_A {:.4} kg/m, EI {:.4e} N m^2, rule {:?} (root {:.4e}, inner {:.4e} N m/rad), joints {}..{}",
                b.link,
                b.segments,
                b.length / b.segments as f64,
                b.rho_A,
                b.EI,
                b.rule,
                b.k_root,
                b.k_inner,
                b.joints.first().map_or("", |s| s.as_str()),
                b.joints.last().map_or("", |s| s.as_str())
            );
        }
        let _ = writeln!(s, "total moving mass {:.4} kg", self.total_mass());
        s
    }

    /// A copy of this model with other spring constants `K_s` (one per fictitious joint).
    ///
    /// Parameter studies (e.g. the rigid limit of very stiff joints) use this; the original is untouched.
    pub fn with_stiffness(&self, stiffness: &[f64]) -> Result<Model, ModelError> {
        assert_eq!(stiffness.len(), self.m(), "one stiffness per fictitious joint");
        for (i, &k) in stiffness.iter().enumerate() {
            if !(k.is_finite() && k > 0.0) {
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
        let mut stream = flexarm_numeric::rng::XorShift64Star::new(seed);
        let mut uniform = || stream.uniform();
        let mut out = self.clone();
        for body in &mut out.bodies {
            let scale = 1.0 + fraction * (2.0 * uniform() - 1.0);
            body.mass *= scale;
            body.inertia_com *= scale;
        }
        Ok(out)
    }

    /// A copy whose body `i` has its mass and rotational inertia scaled by `scales[i]` (one per
    /// body in chain order, each finite and > 0): a declared inertia error, e.g. Fu's Table 5.2
    /// "+-10 % error in the inertia tensor" as `[1.1, 0.9, 1.1]`.
    pub fn with_inertia_scales(&self, scales: &[f64]) -> Result<Model, ModelError> {
        if scales.len() != self.bodies.len() {
            return Err(ModelError::NegativeParameter {
                joint: "(all bodies)".into(),
                field: "inertia scales: one per body",
                value: scales.len() as f64,
            });
        }
        let mut out = self.clone();
        for (body, &k) in out.bodies.iter_mut().zip(scales) {
            if !(k.is_finite() && k > 0.0) {
                return Err(ModelError::NegativeParameter {
                    joint: body.joint.clone(),
                    field: "inertia scale (> 0)",
                    value: k,
                });
            }
            body.mass *= k;
            body.inertia_com *= k;
        }
        Ok(out)
    }

    #[cfg(feature = "load")]
    /// Loads a model from a RON description file; its `urdf` path is relative to the RON file.
    ///
    /// ```
    /// use flexarm_model::{Model, ModelError};
    ///
    /// let model = Model::from_file("models/bodur_sezer_2link.ron")?;
    /// assert_eq!(model.name(), "bodur_sezer_2link");
    /// assert_eq!(model.damping(), &[2.12, 0.43]); // B_qq, from the URDF's <dynamics damping>
    /// // A missing file is an error naming it, not a panic.
    /// match Model::from_file("models/no_such_arm.ron") {
    ///     Err(ModelError::Io { path, .. }) => assert!(path.ends_with("no_such_arm.ron")),
    ///     other => panic!("{other:?}"),
    /// }
    /// # Ok::<(), ModelError>(())
    /// ```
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

    #[cfg(feature = "load")]
    /// Builds a model from RON text and the URDF text it names (no IO).
    pub fn from_strs(ron_text: &str, urdf_text: &str, sources: Sources<'_>) -> Result<Model, ModelError> {
        let desc = parse_description(ron_text, sources.ron)?;
        Model::from_description(&desc, urdf_text, sources)
    }

    #[cfg(feature = "load")]
    /// Builds a model from a parsed description and URDF text (no IO).
    pub fn from_description(
        desc: &ModelDescription,
        urdf_text: &str,
        sources: Sources<'_>,
    ) -> Result<Model, ModelError> {
        check_joint_types(urdf_text)?;
        let (text, ignored) = extensions::strip(urdf_text);
        let mut robot = urdf_rs::read_from_string(&text)
            .map_err(|e| ModelError::Urdf { file: sources.urdf.to_string(), msg: e.to_string() })?;
        let mut model = if desc.beams.is_empty() {
            build(desc, &robot, sources)?
        } else {
            let (expanded, beams) = beam::expand(desc, &mut robot, sources.ron)?;
            let mut model = build(&expanded, &robot, sources)?;
            model.beams = beams;
            model
        };
        model.urdf_ignored = ignored;
        Ok(model)
    }
}

#[cfg(feature = "load")]
/// Names the joint of an unknown URDF joint type before the URDF parser reports it without a name.
fn check_joint_types(urdf: &str) -> Result<(), ModelError> {
    const KNOWN: &[&str] = &["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];
    let attr = |tag: &str, key: &str| -> Option<String> {
        let i = tag.find(&format!("{key}=\""))? + key.len() + 2;
        let j = tag[i..].find('"')? + i;
        Some(tag[i..j].to_string())
    };
    let mut rest = urdf;
    while let Some(i) = rest.find("<joint") {
        let Some(end) = rest[i..].find('>') else { break };
        let tag = &rest[i..i + end];
        if let Some(kind) = attr(tag, "type")
            && !KNOWN.contains(&kind.as_str())
        {
            return Err(ModelError::UnsupportedJoint { joint: attr(tag, "name").unwrap_or_default(), kind });
        }
        rest = &rest[i + end..];
    }
    Ok(())
}

#[cfg(feature = "load")]
fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })
}

#[cfg(feature = "load")]
/// Parses a RON model description, reporting the line and column of a syntax error.
pub fn parse_description(text: &str, file: &str) -> Result<ModelDescription, ModelError> {
    ron::from_str(text).map_err(|e: ron::error::SpannedError| ModelError::Ron {
        file: file.to_string(),
        line: e.span.start.line,
        col: e.span.start.col,
        msg: e.code.to_string(),
    })
}
