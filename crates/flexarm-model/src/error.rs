//! Typed errors of model loading: each names the file, line, joint or link where known.

use std::path::PathBuf;

/// Everything that can go wrong while building a [`crate::Model`].
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The RON description does not parse.
    #[error("{file}:{line}:{col}: malformed RON model description: {msg}")]
    Ron {
        /// File name (or `<string>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The parser's message.
        msg: String,
    },
    /// The URDF does not parse.
    #[error("{file}: malformed URDF: {msg}")]
    Urdf {
        /// File name (or `<string>`).
        file: String,
        /// The parser's message.
        msg: String,
    },
    /// The RON names a joint that the URDF lacks.
    #[error("{file}: joint `{joint}` named in the description is not in the URDF")]
    UnknownJoint {
        /// The RON file.
        file: String,
        /// The missing joint.
        joint: String,
    },
    /// The RON names a link that the URDF lacks.
    #[error("{file}: link `{link}` named in the description is not in the URDF")]
    UnknownLink {
        /// The RON file.
        file: String,
        /// The missing link.
        link: String,
    },
    /// The RON names a joint that is fixed, or a joint twice.
    #[error("{file}: joint `{joint}`: {reason}")]
    BadJointRole {
        /// The RON file.
        file: String,
        /// The joint.
        joint: String,
        /// Why the role does not fit.
        reason: String,
    },
    /// A side branch off the chain to the end point holds a moving joint that is not locked.
    #[error(
        "link `{link}` carries a side branch with the moving joint(s) {joints}, off the chain to the end point: flexarm simulates the chain only; lock them in the RON, e.g. `locked: [(joint: \"{first}\", position: 0.0)]`"
    )]
    MovingBranch {
        /// The chain link the branch hangs on.
        link: String,
        /// The branch's moving joints, comma-separated.
        joints: String,
        /// The first of them (for the example).
        first: String,
    },
    /// A beam declaration does not fit its link, or a beam property is out of range.
    #[error("{file}: beam `{link}`, field `{field}`: {reason}")]
    BadBeam {
        /// The RON file.
        file: String,
        /// The beam link.
        link: String,
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
    /// A `locked` entry does not fit its joint.
    #[error("{file}: locked joint `{joint}`: {reason}")]
    BadLock {
        /// The RON file.
        file: String,
        /// The joint.
        joint: String,
        /// Why.
        reason: String,
    },
    /// A `mimic` joint on the chain (unsupported; lock it or its leader).
    #[error(
        "joint `{joint}` on the chain mimics another joint: mimic joints are supported only on locked side branches"
    )]
    MimicOnChain {
        /// The joint.
        joint: String,
    },
    /// A joint off the chain mimics a moving joint on it: the end point sits below a leading
    /// joint (a gripper finger) whose followers cannot be held rigid.
    #[error(
        "joint `{joint}` off the chain mimics `{leader}`, a moving joint on the chain to the end point: the end point is below a side mechanism (a gripper finger?); put the end point on the arm's last link or lock `{leader}`"
    )]
    MimicOfChainJoint {
        /// The mimicking joint off the chain.
        joint: String,
        /// The chain joint it follows.
        leader: String,
    },
    /// A link has more than one child joint: only serial chains are supported.
    #[error("link `{link}` has {children} child joints: flexarm supports serial chains only (a branching tree)")]
    Branching {
        /// The branching link.
        link: String,
        /// Its number of child joints.
        children: usize,
    },
    /// A link is the child of more than one joint, or the chain has no root: a closed chain.
    #[error(
        "link `{link}` closes a loop (it is the child of {parents} joints, or the chain has no root): closed chains are not supported"
    )]
    ClosedChain {
        /// The link.
        link: String,
        /// How many joints name it as child.
        parents: usize,
    },
    /// More than one root link, i.e. a disconnected description.
    #[error("the URDF has {count} root links ({names}): expected one serial chain")]
    MultipleRoots {
        /// How many.
        count: usize,
        /// Their names.
        names: String,
    },
    /// A joint type flexarm does not model.
    #[error("joint `{joint}` has type {kind}: only revolute, continuous, prismatic and fixed joints are supported")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint axis of zero length or not finite.
    #[error("joint `{joint}` has a degenerate axis {axis:?}")]
    BadAxis {
        /// The joint.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// A moving body with mass <= 0 (not declared massless).
    #[error(
        "link `{link}` has mass {mass} kg: masses must be positive (declare it in `massless_links` for an idealised massless link)"
    )]
    NonPositiveMass {
        /// The link.
        link: String,
        /// The mass.
        mass: f64,
    },
    /// An inertia tensor that no rigid body has.
    #[error("link `{link}`: inertia tensor is not physically consistent: {reason}")]
    InconsistentInertia {
        /// The link.
        link: String,
        /// Which condition fails.
        reason: String,
    },
    /// A negative (or non-finite) spring stiffness.
    #[error(
        "fictitious joint `{joint}`: stiffness {value} N m/rad must be finite and > 0 (a zero spring is a free joint)"
    )]
    NegativeStiffness {
        /// The joint.
        joint: String,
        /// The value.
        value: f64,
    },
    /// A negative damping, reflected inertia or other physical parameter.
    #[error("joint `{joint}`: {field} = {value} must be finite and >= 0")]
    NegativeParameter {
        /// The joint.
        joint: String,
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The end point is not on a moving body of the chain.
    #[error("end-point link `{link}` is not on the chain below its last moving joint")]
    BadEndPoint {
        /// The link.
        link: String,
    },
    /// A number in a file that is not finite or outside its physical range.
    #[error("{file}: {element}: {field} = {value} {reason}")]
    BadNumber {
        /// The file.
        file: String,
        /// The element (joint, link, or `model`).
        element: String,
        /// The field.
        field: String,
        /// The value as read.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
    /// Two URDF elements of the same kind share a name.
    #[error("{file}: two {kind}s are named `{name}`: names must be unique")]
    DuplicateName {
        /// The file.
        file: String,
        /// `joint` or `link`.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// The chain has no moving joint.
    #[error("the chain has no moving joint")]
    NoJoints,
}
