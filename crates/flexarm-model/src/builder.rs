//! A model built in code, with no URDF or RON: each moving joint with the rigid body it carries,
//! in chain order from the base (Pinocchio's `addJoint` + `appendBodyToJoint` route).
//!
//! This is the route a user of `flexarm-model` without its `load` feature has, and the one a
//! program that generates arms takes. The model it gives is the same [`Model`] the loader gives:
//! the paper's arm built here equals the shipped URDF + RON one field for field (a test).
//!
//! ```
//! use flexarm_model::{JointKind, ModelBuilder, TaskSpace, builder::Inertial};
//! use nalgebra::{Matrix3, Vector3};
//!
//! // A planar arm: one motor, one spring joint halfway along its 1 m link (Fig. 1), gravity off.
//! let rod = |m: f64, l: f64| Inertial {
//!     mass: m,
//!     com: Vector3::new(l / 2.0, 0.0, 0.0),
//!     inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, m * l * l / 12.0, m * l * l / 12.0)),
//! };
//! let model = ModelBuilder::new("one_flexible_link")
//!     .actual("q1", JointKind::Revolute, Vector3::zeros(), Vector3::z(), rod(1.0, 0.5))
//!     .fictitious("delta1", Vector3::new(0.5, 0.0, 0.0), Vector3::z(), rod(1.0, 0.5), 300.0, 0.1)
//!     .end_point(Vector3::new(0.5, 0.0, 0.0))
//!     .task_space(TaskSpace::PlanarXY)
//!     .build()?;
//! assert_eq!((model.n(), model.m()), (1, 1));
//! assert_eq!(model.stiffness(), &[300.0]);
//! # Ok::<(), flexarm_model::ModelError>(())
//! ```

use crate::{Body, BodyIdx, CoordKind, Coords, EndPoint, JointKind, Model, ModelError, TaskSpace};
use nalgebra::{Matrix3, Vector3};

/// Where a builder's errors say they come from (in place of a file name).
const SOURCE: &str = "<ModelBuilder>";

/// The rigid body a joint carries, in the joint's child frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass (kg m^2).
    pub inertia_com: Matrix3<f64>,
}

/// What a joint is in eqs. (2.1)-(2.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// An actuated joint, one of `q`: its reflected rotor inertia (added to `A_qq`'s diagonal)
    /// and its viscous damping (`B_qq`).
    Actual {
        /// Reflected actuator inertia (kg m^2, or kg for a prismatic joint).
        armature: f64,
        /// Viscous damping (N m s/rad, or N s/m).
        damping: f64,
    },
    /// A spring joint, one of `delta`: `tau_delta = -K_s delta - K_d delta_dot`, eq. (2.2).
    Fictitious {
        /// `K_s` (N m/rad, or N/m).
        stiffness: f64,
        /// `K_d` (N m s/rad, or N s/m).
        damping: f64,
    },
}

/// One moving joint and the body it carries: `parent_T_body = origin * motion(axis, x)`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    /// The joint's name (unique in the model).
    pub name: String,
    /// The name of the body it carries (unique in the model).
    pub link: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Actual or fictitious, with its parameters.
    pub role: Role,
    /// Translation of the joint origin in the parent body's frame (m).
    pub origin_pos: Vector3<f64>,
    /// Rotation of the joint origin in the parent body's frame (a rotation matrix).
    pub origin_rot: Matrix3<f64>,
    /// The joint axis in the child frame (normalised by the builder).
    pub axis: Vector3<f64>,
    /// The body.
    pub inertial: Inertial,
}

/// Builds a [`Model`] joint by joint, from the base. See the [module documentation](self).
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    name: String,
    joints: Vec<JointSpec>,
    end_offset: Vector3<f64>,
    end_rot: Matrix3<f64>,
    task_space: TaskSpace,
    gravity: Vector3<f64>,
}

impl ModelBuilder {
    /// An empty chain named `name`: end point at the last body's origin, task space
    /// [`TaskSpace::Position`], no gravity.
    pub fn new(name: &str) -> ModelBuilder {
        ModelBuilder {
            name: name.to_string(),
            joints: Vec::new(),
            end_offset: Vector3::zeros(),
            end_rot: Matrix3::identity(),
            task_space: TaskSpace::Position,
            gravity: Vector3::zeros(),
        }
    }

    /// Appends a joint as given.
    pub fn joint(mut self, spec: JointSpec) -> ModelBuilder {
        self.joints.push(spec);
        self
    }

    /// Appends an actuated joint with no rotor inertia or damping, its origin unrotated in the
    /// parent frame; its body is named `<name>_link`.
    pub fn actual(
        self,
        name: &str,
        kind: JointKind,
        origin_pos: Vector3<f64>,
        axis: Vector3<f64>,
        inertial: Inertial,
    ) -> ModelBuilder {
        let role = Role::Actual { armature: 0.0, damping: 0.0 };
        self.joint(JointSpec {
            name: name.to_string(),
            link: format!("{name}_link"),
            kind,
            role,
            origin_pos,
            origin_rot: Matrix3::identity(),
            axis,
            inertial,
        })
    }

    /// Appends a revolute spring joint with `K_s = stiffness`, `K_d = damping` (eq. 2.2), its
    /// origin unrotated in the parent frame; its body is named `<name>_link`.
    pub fn fictitious(
        self,
        name: &str,
        origin_pos: Vector3<f64>,
        axis: Vector3<f64>,
        inertial: Inertial,
        stiffness: f64,
        damping: f64,
    ) -> ModelBuilder {
        self.joint(JointSpec {
            name: name.to_string(),
            link: format!("{name}_link"),
            kind: JointKind::Revolute,
            role: Role::Fictitious { stiffness, damping },
            origin_pos,
            origin_rot: Matrix3::identity(),
            axis,
            inertial,
        })
    }

    /// Sets the last actual joint's drive: reflected inertia and viscous damping. Does nothing
    /// when no actual joint has been appended yet.
    pub fn actuator(mut self, armature: f64, damping: f64) -> ModelBuilder {
        if let Some(j) = self.joints.iter_mut().rev().find(|j| matches!(j.role, Role::Actual { .. })) {
            j.role = Role::Actual { armature, damping };
        }
        self
    }

    /// The end point, fixed in the last body at `offset` (m), with the body's orientation.
    pub fn end_point(mut self, offset: Vector3<f64>) -> ModelBuilder {
        self.end_offset = offset;
        self
    }

    /// The orientation of the end frame in the last body's frame (orientation task spaces).
    pub fn end_rotation(mut self, rot: Matrix3<f64>) -> ModelBuilder {
        self.end_rot = rot;
        self
    }

    /// The end point's task-space coordinates, eq. (2.3).
    pub fn task_space(mut self, task_space: TaskSpace) -> ModelBuilder {
        self.task_space = task_space;
        self
    }

    /// Gravity in the base frame (m/s^2).
    pub fn gravity(mut self, gravity: Vector3<f64>) -> ModelBuilder {
        self.gravity = gravity;
        self
    }

    /// Checks every number and name, numbers the coordinates as eq. (2.1) does (actual joints
    /// first, then fictitious, each in chain order) and returns the model.
    ///
    /// # Errors
    /// [`ModelError::NoJoints`]; [`ModelError::DuplicateName`] for a repeated joint or body name;
    /// [`ModelError::BadNumber`] for a non-finite entry, a rotation that is not one, or a
    /// non-positive `K_s`; [`ModelError::BadAxis`]; [`ModelError::NonPositiveMass`];
    /// [`ModelError::InconsistentInertia`]; [`ModelError::NegativeParameter`] for a negative
    /// armature or damping.
    pub fn build(self) -> Result<Model, ModelError> {
        if self.joints.is_empty() {
            return Err(ModelError::NoJoints);
        }
        let bad = |element: String, field: &str, value: f64, reason: &'static str| ModelError::BadNumber {
            file: SOURCE.to_string(),
            element,
            field: field.to_string(),
            value,
            reason,
        };
        let finite = |element: &str, field: &str, values: &[f64]| match values.iter().find(|v| !v.is_finite()) {
            Some(v) => Err(bad(element.to_string(), field, *v, "must be finite")),
            None => Ok(()),
        };
        finite("model", "gravity", self.gravity.as_slice())?;
        finite("end_point", "offset", self.end_offset.as_slice())?;
        check_rotation(&self.end_rot).map_err(|v| bad("end_point".into(), "rotation", v, "is not a rotation"))?;
        let mut names = std::collections::BTreeSet::new();
        let mut links = std::collections::BTreeSet::new();
        for j in &self.joints {
            if !names.insert(j.name.as_str()) {
                return Err(ModelError::DuplicateName { file: SOURCE.into(), kind: "joint", name: j.name.clone() });
            }
            if !links.insert(j.link.as_str()) {
                return Err(ModelError::DuplicateName { file: SOURCE.into(), kind: "link", name: j.link.clone() });
            }
            let element = format!("joint `{}`", j.name);
            finite(&element, "origin_pos", j.origin_pos.as_slice())?;
            finite(&element, "axis", j.axis.as_slice())?;
            finite(&element, "com", j.inertial.com.as_slice())?;
            check_rotation(&j.origin_rot).map_err(|v| bad(element.clone(), "origin_rot", v, "is not a rotation"))?;
            let norm = j.axis.norm();
            if !(norm > 1e-12) {
                return Err(ModelError::BadAxis { joint: j.name.clone(), axis: [j.axis.x, j.axis.y, j.axis.z] });
            }
            let mass = j.inertial.mass;
            if !(mass > 0.0 && mass.is_finite()) {
                return Err(ModelError::NonPositiveMass { link: j.link.clone(), mass });
            }
            if mass > MAX_LINK_MASS {
                return Err(bad(element, "mass", mass, "is beyond 1e6 kg: not a robot link"));
            }
            check_inertia(&j.link, &j.inertial.inertia_com, false)?;
            match j.role {
                Role::Actual { armature, damping } => {
                    nonneg(&j.name, "armature", armature)?;
                    nonneg(&j.name, "damping", damping)?;
                }
                Role::Fictitious { stiffness, damping } => {
                    if !(stiffness > 0.0 && stiffness.is_finite()) {
                        return Err(bad(element, "stiffness", stiffness, "must be finite and > 0"));
                    }
                    nonneg(&j.name, "damping", damping)?;
                }
            }
        }
        let fictitious: Vec<bool> = self.joints.iter().map(|j| matches!(j.role, Role::Fictitious { .. })).collect();
        let coords = Coords::of_chain(&fictitious);
        let (n, m) = (coords.n(), coords.m());
        let (mut armature, mut damping) = (vec![0.0; n + m], vec![0.0; n]);
        let (mut stiffness, mut spring_damping) = (vec![0.0; m], vec![0.0; m]);
        let mut bodies = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.into_iter().enumerate() {
            let coord = coords.coord_of(BodyIdx(i));
            let coord_kind = match j.role {
                Role::Actual { armature: a, damping: d } => {
                    armature[coord.0] = a;
                    damping[coord.0] = d;
                    CoordKind::Actual
                }
                Role::Fictitious { stiffness: k, damping: d } => {
                    stiffness[coord.0 - n] = k;
                    spring_damping[coord.0 - n] = d;
                    CoordKind::Fictitious
                }
            };
            bodies.push(Body {
                axis: j.axis / j.axis.norm(),
                joint: j.name,
                link: j.link,
                kind: j.kind,
                coord_kind,
                coord,
                origin_rot: j.origin_rot,
                origin_pos: j.origin_pos,
                mass: j.inertial.mass,
                com: j.inertial.com,
                inertia_com: j.inertial.inertia_com,
            });
        }
        let end_point = EndPoint { body: BodyIdx(bodies.len() - 1), offset: self.end_offset, rot: self.end_rot };
        Ok(Model {
            name: self.name,
            bodies,
            coords,
            end_point,
            task_space: self.task_space,
            gravity: self.gravity,
            armature,
            damping,
            stiffness,
            spring_damping,
            folded: Vec::new(),
            locked: Vec::new(),
            beams: Vec::new(),
            urdf_ignored: Vec::new(),
        })
    }
}

/// `Ok` when `r` is a proper rotation to 1e-9 (`R^T R = I`, `det R = 1`); else the largest
/// deviation found (or a non-finite entry).
fn check_rotation(r: &Matrix3<f64>) -> Result<(), f64> {
    if let Some(v) = r.iter().find(|v| !v.is_finite()) {
        return Err(*v);
    }
    let orth = (r.transpose() * r - Matrix3::identity()).amax();
    let det = (r.determinant() - 1.0).abs();
    let dev = orth.max(det);
    if dev > 1e-9 { Err(dev) } else { Ok(()) }
}

pub(crate) fn nonneg(joint: &str, field: &'static str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::NegativeParameter { joint: joint.to_string(), field, value })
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
            return bad(format!(
                "triangle inequality violated: {x:.6e} + {y:.6e} < {z:.6e} (no rigid body has this tensor; a published one kept on purpose goes in the description's `unchecked_inertia_links`)"
            ));
        }
    }
    Ok(())
}

/// The largest mass accepted (kg): beyond it a value is a typo, not a robot link.
pub(crate) const MAX_LINK_MASS: f64 = 1e6;

/// Mass properties in some frame: mass, centre of mass, inertia about the COM.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MassProps {
    pub(crate) mass: f64,
    pub(crate) com: Vector3<f64>,
    pub(crate) inertia: Matrix3<f64>,
}

impl MassProps {
    /// Combined mass properties (parallel-axis theorem).
    pub(crate) fn merge(&self, other: &MassProps) -> MassProps {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A slender rod along x: COM at mid-length, `Iyy = Izz = m l^2 / 12`, `Ixx = 0` (the URDF's convention).
    fn rod(mass: f64, length: f64) -> Inertial {
        let i = mass * length * length / 12.0;
        Inertial {
            mass,
            com: Vector3::new(length / 2.0, 0.0, 0.0),
            inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, i, i)),
        }
    }

    fn spec(name: &str, link: &str, role: Role, x: f64, inertial: Inertial) -> JointSpec {
        JointSpec {
            name: name.into(),
            link: link.into(),
            kind: JointKind::Revolute,
            role,
            origin_pos: Vector3::new(x, 0.0, 0.0),
            origin_rot: Matrix3::identity(),
            axis: Vector3::z(),
            inertial,
        }
    }

    /// The paper's arm (§5.1) typed in from its numbers, as `models/bodur_sezer_2link.*` state them.
    fn paper_arm() -> ModelBuilder {
        ModelBuilder::new("bodur_sezer_2link")
            .joint(spec("q1", "link1a", Role::Actual { armature: 6.35, damping: 2.12 }, 0.0, rod(2.0, 0.25)))
            .joint(spec("delta1", "link1b", Role::Fictitious { stiffness: 400.0, damping: 0.0 }, 0.25, rod(8.0, 0.25)))
            .joint(spec("q2", "link2", Role::Actual { armature: 1.30, damping: 0.43 }, 0.25, rod(10.0, 0.5)))
            .end_point(Vector3::new(0.5, 0.0, 0.0))
            .task_space(TaskSpace::PlanarXY)
            .gravity(Vector3::new(0.0, -9.81, 0.0))
    }

    #[cfg(feature = "load")]
    #[test]
    fn paper_arm_built_in_code_equals_the_loaded_one() {
        let built = paper_arm().build().unwrap();
        let loaded = crate::sample::bodur_sezer_2link();
        assert_eq!(built.name(), loaded.name());
        assert_eq!(built.bodies(), loaded.bodies());
        assert_eq!(built.coords(), loaded.coords());
        assert_eq!(built.end_point(), loaded.end_point());
        assert_eq!(built.task_space(), loaded.task_space());
        assert_eq!(built.gravity(), loaded.gravity());
        assert_eq!(built.armature(), loaded.armature());
        assert_eq!(built.damping(), loaded.damping());
        assert_eq!(built.stiffness(), loaded.stiffness());
        assert_eq!(built.spring_damping(), loaded.spring_damping());
        // The loader folds the massless `tip` link into link2; the builder has nothing to fold.
        assert_eq!(loaded.folded().len(), 1);
        assert!(built.folded().is_empty());
    }

    #[test]
    fn coordinates_are_numbered_actual_first_in_chain_order() {
        let m = paper_arm().build().unwrap();
        assert_eq!(m.coordinate_names(), ["q1", "q2", "delta1"]);
        assert_eq!(m.armature().len(), m.nv());
        assert_eq!((m.stiffness(), m.damping()), (&[400.0][..], &[2.12, 0.43][..]));
    }

    #[test]
    fn refusals_name_what_is_wrong() {
        assert!(matches!(ModelBuilder::new("empty").build(), Err(ModelError::NoJoints)));
        let with = |f: &dyn Fn(&mut JointSpec)| {
            let mut j = spec("q1", "l1", Role::Actual { armature: 0.0, damping: 0.0 }, 0.0, rod(1.0, 1.0));
            f(&mut j);
            ModelBuilder::new("one").joint(j).build().unwrap_err()
        };
        let dup = ModelBuilder::new("dup")
            .actual("q1", JointKind::Revolute, Vector3::zeros(), Vector3::z(), rod(1.0, 1.0))
            .actual("q1", JointKind::Revolute, Vector3::zeros(), Vector3::z(), rod(1.0, 1.0))
            .build()
            .unwrap_err();
        assert!(matches!(&dup, ModelError::DuplicateName { kind: "joint", name, .. } if name == "q1"), "{dup}");
        let dup_link = ModelBuilder::new("dup")
            .joint(spec("a", "l", Role::Actual { armature: 0.0, damping: 0.0 }, 0.0, rod(1.0, 1.0)))
            .joint(spec("b", "l", Role::Actual { armature: 0.0, damping: 0.0 }, 0.0, rod(1.0, 1.0)))
            .build()
            .unwrap_err();
        assert!(matches!(&dup_link, ModelError::DuplicateName { kind: "link", .. }), "{dup_link}");
        let e = with(&|j| j.origin_pos.y = f64::NAN);
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "origin_pos"), "{e}");
        let e = with(&|j| j.origin_rot = Matrix3::identity() * 2.0);
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "origin_rot"), "{e}");
        let e = with(&|j| j.axis = Vector3::zeros());
        assert!(matches!(&e, ModelError::BadAxis { joint, .. } if joint == "q1"), "{e}");
        let e = with(&|j| j.inertial.mass = 0.0);
        assert!(matches!(&e, ModelError::NonPositiveMass { link, .. } if link == "l1"), "{e}");
        let e = with(&|j| j.inertial.mass = 1e7);
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "mass"), "{e}");
        let e = with(&|j| j.inertial.inertia_com = Matrix3::from_diagonal(&Vector3::new(1.0, 0.1, 0.1)));
        assert!(matches!(&e, ModelError::InconsistentInertia { link, .. } if link == "l1"), "{e}");
        let e = with(&|j| j.role = Role::Actual { armature: -1.0, damping: 0.0 });
        assert!(matches!(&e, ModelError::NegativeParameter { field: "armature", .. }), "{e}");
        let e = with(&|j| j.role = Role::Fictitious { stiffness: 0.0, damping: 0.0 });
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "stiffness"), "{e}");
        let e = with(&|j| j.role = Role::Fictitious { stiffness: 1.0, damping: -0.5 });
        assert!(matches!(&e, ModelError::NegativeParameter { field: "damping", .. }), "{e}");
        let e = paper_arm().gravity(Vector3::new(0.0, f64::INFINITY, 0.0)).build().unwrap_err();
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "gravity"), "{e}");
        let e = paper_arm().end_rotation(Matrix3::zeros()).build().unwrap_err();
        assert!(matches!(&e, ModelError::BadNumber { field, .. } if field == "rotation"), "{e}");
        // Every refusal says where it came from.
        assert!(with(&|j| j.axis.x = f64::NAN).to_string().contains("<ModelBuilder>"));
    }
}
