#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! Kinematics and dynamics of a flexible serial manipulator, Bodur & Sezer (1993) §2.
//!
//! The joint-space model (2.1)+(2.2),
//! `A(x) x_ddot + B x_dot + C(x, x_dot) = [tau_q; -K_s delta - K_d delta_dot]`, `x = [q; delta]`,
//! the end-point map (2.3) `p = f(q, delta)`, its Jacobian `[J_q J_delta]` and velocity-product
//! term `J_dot x_dot` (2.4), and the cartesian model (2.5)-(2.6).
//!
//! Algorithms are functions `f(&Model, &mut Data<T>, ...)` (Pinocchio's Model/Data split): a
//! [`Data`] is sized once from the model and no algorithm allocates after [`Data::new`].
//! Results are written into `Data` fields and also returned by reference.
//!
//! | function | computes | as in Pinocchio |
//! |---|---|---|
//! | [`forward_kinematics`] | body placements | `forwardKinematics` |
//! | [`end_point`] | `p = f(q, delta)`, eq. (2.3) | `framesForwardKinematics` |
//! | [`frame_jacobian`] | geometric 6-row end-frame Jacobian | `computeFrameJacobian` |
//! | [`jacobian`] | task Jacobian `[J_q J_delta]`, eq. (2.4) | |
//! | [`jdot_v`] | `J_dot x_dot`, eq. (2.4) | `getFrameClassicalAcceleration` at `x_ddot = 0` |
//! | [`frame_jdot_v`] | `N_dot q_dot` of the end frame, Fu (5.7-33) | `getFrameClassicalAcceleration` (LOCAL_WORLD_ALIGNED) at `x_ddot = 0` |
//! | [`rnea`] | `A x_ddot + C`, eq. (2.1) | `rnea` |
//! | [`bias`] | `C` (Coriolis, centrifugal, gravity) | `nonLinearEffects` |
//! | [`inertia`] | `A` (CRBA, with reflected actuator inertias) | `crba` |
//! | [`coriolis_matrix`] | `C(x, x_dot)` with `A_dot - 2 C` skew | `computeCoriolisMatrix` |
//! | [`inverse_dynamics`] | left side of (2.1)+(2.2) | |
//! | [`forward_dynamics`] | `x_ddot` of (2.1)+(2.2) | `aba` |
//! | [`cartesian_model`] | `A_pp ... c_eps`, eqs. (2.5)-(2.6) | |
//! | [`linear::linearise`] | `A`, `B`, `C_p` of the state-space linearisation (dual numbers) | `computeABADerivatives` |
//!
//! The scalar is generic ([`Real`]): f64 by default, f32 for embedded targets, and other
//! `RealField` types (operation counting, dual numbers) run the same code.
//!
//! Frames: each body frame is its joint's URDF child frame; world quantities are in the base frame.

#![allow(non_snake_case)]

mod aba;
mod cartesian;
mod dynamics;
mod ik;
mod kinematics;
pub mod linear;
pub mod orientation;
pub mod reference;
mod small;
pub mod statics;

#[cfg(test)]
mod tests;

pub use aba::{ForwardAlgorithm, aba, forward_dynamics_with};
pub use cartesian::{CartesianError, CartesianModel, cartesian_model};
pub use dynamics::{
    bias, coriolis_matrix, forward_dynamics, forward_dynamics_ext, forward_dynamics_implicit, gravity, inertia,
    inverse_dynamics, kinetic_energy, potential_energy, rnea,
};
pub use ik::{IkError, IkOptions, IkWorkspace, TaskPoint, inverse_kinematics};
pub use kinematics::{end_point, forward_kinematics, frame_jacobian, frame_jdot_v, jacobian, jdot_v};

/// The model crate, re-exported so that one dependency line gives a user the model types
/// (`flexarm_dynamics::flexarm_model::ModelBuilder`) the algorithms take.
pub use flexarm_model;
/// nalgebra, re-exported: the vectors and matrices of every signature here, at the version used.
pub use nalgebra;

use flexarm_model::{JointKind, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use flexarm_numeric::{Real, lit};

/// The constants of one body in the scalar `T`, copied from the model once.
#[derive(Clone, Debug)]
pub(crate) struct BodyConst<T: Real> {
    pub(crate) revolute: bool,
    /// The axis is exactly +z: the joint rotation takes the cheap `Rz` path.
    pub(crate) axis_z: bool,
    /// A revolute +z joint whose origin rotation is itself about z (exact zeros off the xy
    /// block, a one at (2, 2)): its local rotation is the 2-D rotation by `yaw_o + q`, composed
    /// as `(cos, sin)` pairs.
    pub(crate) rot_z: bool,
    /// A revolute joint about exactly `+e_k`: its rotation mixes two columns (12
    /// multiplications instead of Rodrigues' formula and a 3x3 product).
    pub(crate) axis_k: Option<usize>,
    /// The joint's origin rotation is exactly the identity: with `axis_k`, the local rotation is
    /// `R_k(q)` itself and the world rotation mixes two columns of the parent's.
    pub(crate) origin_identity: bool,
    pub(crate) coord: usize,
    pub(crate) origin_rot: Matrix3<T>,
    pub(crate) origin_pos: Vector3<T>,
    pub(crate) axis: Vector3<T>,
    pub(crate) mass: T,
    /// First moment `m c` in the body frame.
    pub(crate) h: Vector3<T>,
    /// Rotational inertia about the body origin, body axes.
    pub(crate) I_o: Matrix3<T>,
    /// Rotational inertia about the COM, body axes.
    pub(crate) I_c: Matrix3<T>,
    pub(crate) com: Vector3<T>,
}

/// The number of bodies from which CRBA forms the entries above the diagonal as base-frame
/// products (the placements in base axes cost `O(n)` more; the `n (n-1) / 2` entries cost 6
/// multiplications each instead of 24, independent of each other). Below it, the entries are
/// carried frame by frame. Both forms are tested equal to 1e-14.
pub const CRBA_WORLD_FROM: usize = 9;

/// Workspace of every algorithm, sized once from a [`Model`]. Fields hold the last results.
#[derive(Clone, Debug)]
pub struct Data<T: Real = f64> {
    pub(crate) bodies: Vec<BodyConst<T>>,
    pub(crate) gravity: Vector3<T>,
    pub(crate) armature: Vec<T>,
    pub(crate) end_body: usize,
    pub(crate) end_offset: Vector3<T>,
    pub(crate) end_rot: Matrix3<T>,
    /// Every body is `rot_z` and the end frame's rotation is about z: the kinematics take the
    /// planar path (2-D rotations, as the paper counts them), chosen here once from the model.
    pub(crate) planar: bool,
    /// CRBA forms its off-diagonal entries as base-frame products (chosen here once: from
    /// [`CRBA_WORLD_FROM`] bodies on), with each joint's motion axis in base axes in `sw`.
    pub(crate) crba_world: bool,
    /// Rotation of each body frame in its parent frame.
    pub R_local: Vec<Matrix3<T>>,
    /// Position of each body origin in its parent frame.
    pub p_local: Vec<Vector3<T>>,
    /// Rotation of each body frame in the base frame.
    pub R_world: Vec<Matrix3<T>>,
    /// Position of each body origin in the base frame.
    pub p_world: Vec<Vector3<T>>,
    /// End-point position in the base frame (m).
    pub end_pos: Vector3<T>,
    /// End-frame rotation in the base frame.
    pub end_rot_world: Matrix3<T>,
    /// Task-space end point `p` (eq. 2.3).
    pub p: DVector<T>,
    /// End-point Jacobian `[J_q J_delta]` (task dim x (n+m)), columns in coordinate order.
    pub J: DMatrix<T>,
    /// Geometric Jacobian of the end frame (6 x (n+m)): rows 0..3 the end point's linear velocity,
    /// rows 3..6 the angular velocity, both in base axes (Pinocchio's `LOCAL_WORLD_ALIGNED`).
    pub J6: DMatrix<T>,
    /// `J_dot x_dot` (task dim).
    pub Jdv: DVector<T>,
    /// Inertia matrix `A` (CRBA).
    pub A: DMatrix<T>,
    /// Generalised forces of the last RNEA / bias / inverse-dynamics call.
    pub tau: DVector<T>,
    /// Bias vector `C` of the last [`bias`] or [`forward_dynamics`] call.
    pub C: DVector<T>,
    /// Coriolis matrix of the last [`coriolis_matrix`] call.
    pub C_mat: DMatrix<T>,
    /// Accelerations of the last [`forward_dynamics`] call.
    pub ddq: DVector<T>,
    /// Cartesian model of the last [`cartesian_model`] call.
    pub cart: CartesianModel<T>,
    // Recursion buffers.
    pub(crate) w: Vec<Vector3<T>>,
    pub(crate) wd: Vec<Vector3<T>>,
    pub(crate) a: Vec<Vector3<T>>,
    pub(crate) f: Vec<Vector3<T>>,
    pub(crate) n: Vec<Vector3<T>>,
    pub(crate) L: DMatrix<T>,
    pub(crate) rhs: DVector<T>,
    /// The diagonal added to `A` by [`forward_dynamics_implicit`].
    pub(crate) shift: DVector<T>,
    /// Each joint's motion axis in base axes at the base origin (`coriolis_matrix`, CRBA's
    /// base-frame form).
    pub(crate) sw: Vec<[Vector3<T>; 2]>,
    pub(crate) swd: Vec<[Vector3<T>; 2]>,
    pub(crate) vw: Vec<[Vector3<T>; 2]>,
    /// Articulated-body workspace (`aba`): articulated inertias, bias forces, velocities,
    /// velocity-product accelerations, `U = I^A S`, `D`, `u`, accelerations.
    pub(crate) ab: aba::AbaWork<T>,
}

impl<T: Real> Data<T> {
    /// Allocates every buffer for `model`; no algorithm allocates afterwards.
    pub fn new(model: &Model) -> Data<T> {
        let nb = model.bodies().len();
        let nv = model.nv();
        let d = model.task_space().dim();
        let m3 = |m: &Matrix3<f64>| m.map(lit::<T>);
        let v3 = |v: &Vector3<f64>| v.map(lit::<T>);
        let bodies: Vec<BodyConst<T>> = model
            .bodies()
            .iter()
            .map(|b| {
                let I_c = b.inertia_com;
                let com = b.com;
                let I_o = I_c + (Matrix3::identity() * com.dot(&com) - com * com.transpose()) * b.mass;
                let axis_z = b.axis == Vector3::z();
                BodyConst {
                    revolute: b.kind == JointKind::Revolute,
                    axis_z,
                    rot_z: b.kind == JointKind::Revolute && axis_z && about_z(&b.origin_rot),
                    axis_k: if b.kind == JointKind::Revolute {
                        (0..3).find(|&k| b.axis == Vector3::ith(k, 1.0))
                    } else {
                        None
                    },
                    origin_identity: b.origin_rot == Matrix3::identity(),
                    coord: b.coord.0,
                    origin_rot: m3(&b.origin_rot),
                    origin_pos: v3(&b.origin_pos),
                    axis: v3(&b.axis),
                    mass: lit(b.mass),
                    h: v3(&(com * b.mass)),
                    I_o: m3(&I_o),
                    I_c: m3(&I_c),
                    com: v3(&com),
                }
            })
            .collect();
        let ep = model.end_point();
        let planar = bodies.iter().all(|b: &BodyConst<T>| b.rot_z) && about_z(&ep.rot);
        let z3 = Vector3::zeros();
        let zm = Matrix3::zeros();
        Data {
            bodies,
            gravity: v3(&model.gravity()),
            armature: model.armature().iter().map(|&a| lit(a)).collect(),
            end_body: ep.body.0,
            end_offset: v3(&ep.offset),
            end_rot: m3(&ep.rot),
            planar,
            crba_world: nb >= CRBA_WORLD_FROM,
            R_local: vec![zm; nb],
            p_local: vec![z3; nb],
            R_world: vec![zm; nb],
            p_world: vec![z3; nb],
            end_pos: z3,
            end_rot_world: zm,
            p: DVector::zeros(d),
            J: DMatrix::zeros(d, nv),
            J6: DMatrix::zeros(6, nv),
            Jdv: DVector::zeros(d),
            A: DMatrix::zeros(nv, nv),
            tau: DVector::zeros(nv),
            C: DVector::zeros(nv),
            C_mat: DMatrix::zeros(nv, nv),
            ddq: DVector::zeros(nv),
            cart: CartesianModel::new(model.n(), model.m()),
            w: vec![z3; nb],
            wd: vec![z3; nb],
            a: vec![z3; nb],
            f: vec![z3; nb],
            n: vec![z3; nb],
            L: DMatrix::zeros(nv, nv),
            rhs: DVector::zeros(nv),
            shift: DVector::zeros(nv),
            sw: vec![[z3; 2]; nb],
            swd: vec![[z3; 2]; nb],
            vw: vec![[z3; 2]; nb],
            ab: aba::AbaWork::new(nb),
        }
    }

    /// Number of coordinates this workspace was sized for.
    pub fn nv(&self) -> usize {
        self.A.nrows()
    }
}

/// `R` is a rotation about z: exact zeros in the third row and column but a one at (2, 2).
fn about_z(R: &Matrix3<f64>) -> bool {
    R[(2, 2)] == 1.0 && R[(0, 2)] == 0.0 && R[(1, 2)] == 0.0 && R[(2, 0)] == 0.0 && R[(2, 1)] == 0.0
}

/// Asserts that `data` was made for `model` and that a state vector has the model's size.
#[track_caller]
#[inline]
pub(crate) fn check_sizes<T: Real>(model: &Model, data: &Data<T>, x: &DVector<T>) {
    assert_eq!(data.bodies.len(), model.bodies().len(), "Data was built for another model");
    assert_eq!(x.len(), model.nv(), "state vector has {} entries, the model has {} coordinates", x.len(), model.nv());
}

/// Rodrigues' formula: rotation by `angle` about the unit `axis`.
#[inline]
pub(crate) fn axis_angle<T: Real>(axis: &Vector3<T>, angle: T) -> Matrix3<T> {
    let (s, co) = angle.sin_cos();
    let k = T::one() - co;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    let (xs, ys, zs) = (x * s, y * s, z * s);
    let (xk, yk, zk) = (x * k, y * k, z * k);
    let (xyk, xzk, yzk) = (x * yk, x * zk, y * zk);
    #[rustfmt::skip]
    let r = Matrix3::new(
        x * xk + co, xyk - zs,    xzk + ys,
        xyk + zs,    y * yk + co, yzk - xs,
        xzk - ys,    yzk + xs,    z * zk + co,
    );
    r
}
