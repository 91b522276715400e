//! The RON side of a model: what URDF cannot say.
//!
//! A description names its URDF and adds the fictitious joints (with `K_s`, `K_d`),
//! the actuators' reflected inertia and viscous damping, the end point and its task space,
//! and gravity. See `docs/models.md` for the format.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// A fictitious (spring) joint of eq. (2.2): `tau_delta = -K_s delta - K_d delta_dot`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct FictitiousJoint {
    /// URDF joint name (a revolute, continuous or prismatic joint).
    pub joint: String,
    /// Spring constant `K_s` (N m/rad, or N/m for a prismatic joint).
    pub stiffness: f64,
    /// Viscous damping `K_d` (N m s/rad, or N s/m).
    #[cfg_attr(feature = "serde", serde(default))]
    pub damping: f64,
}

/// An actuated joint's drive: reflected rotor inertia (added to the diagonal of `A_qq`) and viscous damping (`B_qq`).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Actuator {
    /// URDF joint name.
    pub joint: String,
    /// Reflected actuator inertia at the joint (kg m^2, or kg for a prismatic joint).
    #[cfg_attr(feature = "serde", serde(default))]
    pub reflected_inertia: f64,
    /// Viscous damping at the joint (N m s/rad); `None` takes URDF `<dynamics damping>` (0 if absent).
    #[cfg_attr(feature = "serde", serde(default))]
    pub damping: Option<f64>,
}

/// The task-space coordinates of the end point, `p = f(q, delta)` of eq. (2.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub enum TaskSpace {
    /// Planar `(x, y)` of the end point in the base frame (dimension 2).
    PlanarXY,
    /// Planar `(x, y, theta)`: position and the rotation angle of the end frame about base z (dimension 3).
    PlanarXYTheta,
    /// Position `(x, y, z)` in the base frame (dimension 3).
    Position,
    /// Position and yaw-pitch-roll `(x, y, z, alpha, beta, gamma)`, `R = Rz(gamma) Ry(beta) Rx(alpha)`, Fu et al. eq. (5.7-2) (dimension 6).
    PositionYawPitchRoll,
    /// Position and yaw-pitch `(x, y, z, alpha, beta)`: the first five of [`TaskSpace::PositionYawPitchRoll`]
    /// (dimension 5, for five-joint arms such as the paper's (n, m) = (5, 3) case).
    PositionYawPitch,
}

impl TaskSpace {
    /// Number of task coordinates.
    pub fn dim(self) -> usize {
        match self {
            TaskSpace::PlanarXY => 2,
            TaskSpace::PlanarXYTheta | TaskSpace::Position => 3,
            TaskSpace::PositionYawPitchRoll => 6,
            TaskSpace::PositionYawPitch => 5,
        }
    }

    /// The task coordinates' names, in order (`x`, `y`, `z`, `theta`, `alpha`, `beta`, `gamma`).
    pub fn labels(self) -> &'static [&'static str] {
        match self {
            TaskSpace::PlanarXY => &["x", "y"],
            TaskSpace::PlanarXYTheta => &["x", "y", "theta"],
            TaskSpace::Position => &["x", "y", "z"],
            TaskSpace::PositionYawPitchRoll => &["x", "y", "z", "alpha", "beta", "gamma"],
            TaskSpace::PositionYawPitch => &["x", "y", "z", "alpha", "beta"],
        }
    }
}

/// Where the end point sits: a point fixed in a link.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct EndPointSpec {
    /// URDF link that carries the end point.
    pub link: String,
    /// Offset of the end point in that link's frame (m).
    #[cfg_attr(feature = "serde", serde(default))]
    pub offset: (f64, f64, f64),
}

/// A model description as written in RON.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ModelDescription {
    /// Model name.
    pub name: String,
    /// Path of the URDF, relative to the RON file.
    pub urdf: String,
    /// The fictitious joints `delta` (the rest of the moving joints are the actual joints `q`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub fictitious: Vec<FictitiousJoint>,
    /// Drives of the actual joints; joints not listed have no reflected inertia and URDF damping.
    #[cfg_attr(feature = "serde", serde(default))]
    pub actuators: Vec<Actuator>,
    /// The end point.
    pub end_point: EndPointSpec,
    /// Its task-space coordinates.
    pub task_space: TaskSpace,
    /// Gravity in the base frame (m/s^2).
    pub gravity: (f64, f64, f64),
    /// Links allowed to have zero mass (an idealisation, e.g. PUMA 560 link 1 in Corke's parameters).
    #[cfg_attr(feature = "serde", serde(default))]
    pub massless_links: Vec<String>,
    /// Links whose published inertia tensor violates the triangle inequality and is kept as published
    /// (its principal moments must still be >= 0). Each entry is a deliberate, documented exception.
    #[cfg_attr(feature = "serde", serde(default))]
    pub unchecked_inertia_links: Vec<String>,
    /// Moving joints held fixed at a position (a gripper's fingers on a side branch, a frozen wrist
    /// joint on the chain): treated as fixed joints there, their subtrees folded.
    #[cfg_attr(feature = "serde", serde(default, skip_serializing_if = "Vec::is_empty"))]
    pub locked: Vec<LockedJoint>,
    /// Links declared as beams: each is replaced by rigid segments and spring fictitious joints
    /// generated from its beam properties (`crate::beam`).
    #[cfg_attr(feature = "serde", serde(default, skip_serializing_if = "Vec::is_empty"))]
    pub beams: Vec<crate::beam::BeamSpec>,
}

/// A joint held fixed at a position (rad or m).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LockedJoint {
    /// The URDF joint.
    pub joint: String,
    /// Its position.
    pub position: f64,
}
