//! Featherstone's articulated-body algorithm: forward dynamics in `O(n)`, for the fine
//! discretisations of beam links (50-200 coordinates) where CRBA + Cholesky (`O(n^3)`) loses.
//!
//! Spatial vectors are `[angular; linear]` at the body origin in body axes. The joint torques
//! are the same generalised forces as [`crate::forward_dynamics`]:
//! `[tau_q; -K_s delta - K_d delta_dot] - B x_dot`, the reflected actuator inertia added to the
//! joint's `D` (a rotor on the joint), gravity as the base's acceleration `[0; -g]`
//! (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, Table 7.1).

#![allow(non_snake_case)]

use crate::dynamics::add_damping_and_springs;
use crate::{Data, Real, check_sizes, kinematics::local_placements};
use flexarm_model::Model;
use nalgebra::{DVector, Matrix3, Matrix6, Vector3, Vector6};

/// The articulated-body workspace, sized once.
#[derive(Clone, Debug)]
pub(crate) struct AbaWork<T: Real> {
    IA: Vec<Matrix6<T>>,
    pA: Vec<Vector6<T>>,
    v: Vec<Vector6<T>>,
    c: Vec<Vector6<T>>,
    U: Vec<Vector6<T>>,
    D: Vec<T>,
    u: Vec<T>,
}

impl<T: Real> AbaWork<T> {
    pub(crate) fn new(nb: usize) -> AbaWork<T> {
        AbaWork {
            IA: vec![Matrix6::zeros(); nb],
            pA: vec![Vector6::zeros(); nb],
            v: vec![Vector6::zeros(); nb],
            c: vec![Vector6::zeros(); nb],
            U: vec![Vector6::zeros(); nb],
            D: vec![T::zero(); nb],
            u: vec![T::zero(); nb],
        }
    }
}

fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

/// The joint's motion subspace `S`: `[axis; 0]` (revolute) or `[0; axis]` (prismatic).
fn motion_subspace<T: Real>(b: &crate::BodyConst<T>) -> Vector6<T> {
    let (z, a) = (T::zero(), b.axis);
    if b.revolute { Vector6::new(a.x, a.y, a.z, z, z, z) } else { Vector6::new(z, z, z, a.x, a.y, a.z) }
}

/// `X m` for the motion transform from the parent (`E = R^T`, child origin `r` in the parent).
fn x_motion<T: Real>(E: &Matrix3<T>, r: &Vector3<T>, m: &Vector6<T>) -> Vector6<T> {
    let w = Vector3::new(m[0], m[1], m[2]);
    let v = Vector3::new(m[3], m[4], m[5]);
    let w2 = E * w;
    let v2 = E * (v - r.cross(&w));
    Vector6::new(w2.x, w2.y, w2.z, v2.x, v2.y, v2.z)
}

/// `X^T f`: a force in the child frame expressed in the parent.
fn x_force_t<T: Real>(R: &Matrix3<T>, r: &Vector3<T>, f: &Vector6<T>) -> Vector6<T> {
    let n = R * Vector3::new(f[0], f[1], f[2]);
    let ff = R * Vector3::new(f[3], f[4], f[5]);
    let n2 = n + r.cross(&ff);
    Vector6::new(n2.x, n2.y, n2.z, ff.x, ff.y, ff.z)
}

/// `[w; v] x_motion [w2; v2] = [w x w2; w x v2 + v x w2]`.
fn cross_m<T: Real>(a: &Vector6<T>, b: &Vector6<T>) -> Vector6<T> {
    let (w, v) = (Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]));
    let (w2, v2) = (Vector3::new(b[0], b[1], b[2]), Vector3::new(b[3], b[4], b[5]));
    let x = w.cross(&w2);
    let y = w.cross(&v2) + v.cross(&w2);
    Vector6::new(x.x, x.y, x.z, y.x, y.y, y.z)
}

/// `[w; v] x_force [n; f] = [w x n + v x f; w x f]`.
fn cross_f<T: Real>(a: &Vector6<T>, b: &Vector6<T>) -> Vector6<T> {
    let (w, v) = (Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]));
    let (n, f) = (Vector3::new(b[0], b[1], b[2]), Vector3::new(b[3], b[4], b[5]));
    let x = w.cross(&n) + v.cross(&f);
    let y = w.cross(&f);
    Vector6::new(x.x, x.y, x.z, y.x, y.y, y.z)
}

/// `X^T I X` of a symmetric spatial inertia `I` in the child frame, into parent axes.
fn x_inertia_t<T: Real>(R: &Matrix3<T>, r: &Vector3<T>, I: &Matrix6<T>) -> Matrix6<T> {
    // X = [[E, 0], [-E rx, E]], E = R^T; X^T = [[R, rx R], [0, R]] (rx^T = -rx).
    let E = R.transpose();
    let rx = skew(r);
    let mut X = Matrix6::zeros();
    X.fixed_view_mut::<3, 3>(0, 0).copy_from(&E);
    X.fixed_view_mut::<3, 3>(3, 3).copy_from(&E);
    X.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-(E * rx)));
    X.transpose() * I * X
}

/// `x_ddot` by the articulated-body algorithm, into `data.ddq`: the same dynamics as
/// [`crate::forward_dynamics`] in `O(n)`. Allocation-free.
pub fn aba<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    tau_q: &DVector<T>,
) -> &'a DVector<T> {
    check_sizes(model, data, x);
    check_sizes(model, data, v);
    assert_eq!(tau_q.len(), model.n(), "tau_q must have n = {} entries", model.n());
    local_placements(data, x);
    let nb = data.bodies.len();
    // The generalised force on each coordinate: [tau_q; 0] - (B v + [0; K_s delta + K_d delta_dot]).
    data.tau.fill(T::zero());
    add_damping_and_springs(model, data, x, v, T::one());
    for i in 0..model.nv() {
        let t = if i < model.n() { tau_q[i] } else { T::zero() };
        data.rhs[i] = t - data.tau[i];
    }
    let ab = &mut data.ab;
    // Pass 1 (outward): velocities, velocity-product accelerations, body inertias and bias forces.
    for i in 0..nb {
        let b = &data.bodies[i];
        let S = motion_subspace(b);
        let vj = S * v[b.coord];
        let vp = if i == 0 { Vector6::zeros() } else { ab.v[i - 1] };
        let vi = x_motion(&data.R_local[i].transpose(), &data.p_local[i], &vp) + vj;
        ab.v[i] = vi;
        ab.c[i] = cross_m(&vi, &vj);
        let hx = skew(&b.h);
        let mut I6 = Matrix6::zeros();
        I6.fixed_view_mut::<3, 3>(0, 0).copy_from(&b.I_o);
        I6.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        I6.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
        I6.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * b.mass));
        ab.pA[i] = cross_f(&vi, &(I6 * vi));
        ab.IA[i] = I6;
    }
    // Pass 2 (inward): articulated inertias and bias forces.
    for i in (0..nb).rev() {
        let b = &data.bodies[i];
        let S = motion_subspace(b);
        let U = ab.IA[i] * S;
        let D = S.dot(&U) + data.armature[b.coord];
        let u = data.rhs[b.coord] - S.dot(&ab.pA[i]);
        ab.U[i] = U;
        ab.D[i] = D;
        ab.u[i] = u;
        if i > 0 {
            let Ia = ab.IA[i] - U * U.transpose() / D;
            let pa = ab.pA[i] + Ia * ab.c[i] + U * (u / D);
            let (R, r) = (data.R_local[i], data.p_local[i]);
            let add = x_inertia_t(&R, &r, &Ia);
            ab.IA[i - 1] += add;
            let addp = x_force_t(&R, &r, &pa);
            ab.pA[i - 1] += addp;
        }
    }
    // Pass 3 (outward): accelerations.
    let g = data.gravity;
    let mut ap = Vector6::new(T::zero(), T::zero(), T::zero(), -g.x, -g.y, -g.z);
    for i in 0..nb {
        let b = &data.bodies[i];
        let S = motion_subspace(b);
        let a1 = x_motion(&data.R_local[i].transpose(), &data.p_local[i], &ap) + ab.c[i];
        let qdd = (ab.u[i] - ab.U[i].dot(&a1)) / ab.D[i];
        data.ddq[b.coord] = qdd;
        ap = a1 + S * qdd;
    }
    &data.ddq
}

/// Which forward-dynamics algorithm [`forward_dynamics_with`] runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ForwardAlgorithm {
    /// CRBA + RNEA bias + Cholesky below [`ForwardAlgorithm::CROSSOVER`] coordinates, ABA above.
    #[default]
    Auto,
    /// CRBA + Cholesky (`O(n^3)`; fills `data.A` and `data.C`).
    Crba,
    /// The articulated-body algorithm (`O(n)`).
    Aba,
}

impl ForwardAlgorithm {
    /// The coordinate count from which [`ForwardAlgorithm::Auto`] takes ABA: on generated
    /// chains ABA took 1.12x the time of CRBA + Cholesky at n = 12 and 0.77x at n = 24
    /// (`benches/scaling.rs`, docs/benchmarks.md).
    pub const CROSSOVER: usize = 16;
}

/// Forward dynamics by the chosen algorithm (the same equations as [`crate::forward_dynamics`]).
pub fn forward_dynamics_with<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    tau_q: &DVector<T>,
    algorithm: ForwardAlgorithm,
) -> &'a DVector<T> {
    let use_aba = match algorithm {
        ForwardAlgorithm::Auto => model.nv() >= ForwardAlgorithm::CROSSOVER,
        ForwardAlgorithm::Crba => false,
        ForwardAlgorithm::Aba => true,
    };
    if use_aba { aba(model, data, x, v, tau_q) } else { crate::forward_dynamics(model, data, x, v, tau_q) }
}
