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
use crate::small::{cross, mtv, mul_skew, mv, outer, rotate, skew, skew_mul};
use crate::{Data, Real, check_sizes, kinematics::local_placements};
use flexarm_model::Model;
use nalgebra::{DVector, Matrix3, Vector3, Vector6};

/// A symmetric spatial inertia `[[A, B], [B^T, C]]` (`A`, `C` symmetric) in the `[angular;
/// linear]` convention, held as its 3x3 blocks: the transforms below work block by block
/// (about a quarter of the multiplications of the 6x6 products `X^T I X`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Inertia6<T: Real> {
    A: Matrix3<T>,
    B: Matrix3<T>,
    C: Matrix3<T>,
}

impl<T: Real> Inertia6<T> {
    fn zeros() -> Inertia6<T> {
        Inertia6 { A: Matrix3::zeros(), B: Matrix3::zeros(), C: Matrix3::zeros() }
    }
    /// The rigid body's: `A = I_o`, `B = [h]x`, `C = m 1` (`h = m c`, all about the body origin).
    fn rigid(b: &crate::BodyConst<T>) -> Inertia6<T> {
        Inertia6 { A: b.I_o, B: skew(&b.h), C: Matrix3::from_diagonal_element(b.mass) }
    }
    /// `I m` for a motion vector `m = [w; v]`: `[A w + B v; B^T w + C v]`.
    fn mul(&self, w: &Vector3<T>, v: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
        (mv(&self.A, w) + mv(&self.B, v), mtv(&self.B, w) + mv(&self.C, v))
    }
    /// `X^T I X`: this inertia, in child axes, expressed in the parent (`R` the child's axes in
    /// the parent, `r` its origin). With `A' = R A R^T` (likewise `B'`, `C'`) and `B'' = B' + [r]x C'`:
    /// `[[A' - B'' [r]x - (B' [r]x)^T, B''], [B''^T, C']]`.
    fn in_parent(&self, R: &Matrix3<T>, r: &Vector3<T>) -> Inertia6<T> {
        let A1 = rotate(R, &self.A);
        let B1 = rotate(R, &self.B);
        let C1 = rotate(R, &self.C);
        let B2 = B1 + skew_mul(r, &C1);
        let t1 = mul_skew(&B2, r);
        let t2 = mul_skew(&B1, r);
        Inertia6 { A: A1 - t1 - t2.transpose(), B: B2, C: C1 }
    }
    fn add_assign(&mut self, o: &Inertia6<T>) {
        self.A += o.A;
        self.B += o.B;
        self.C += o.C;
    }
}

/// The articulated-body workspace, sized once.
#[derive(Clone, Debug)]
pub(crate) struct AbaWork<T: Real> {
    IA: Vec<Inertia6<T>>,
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
            IA: vec![Inertia6::zeros(); nb],
            pA: vec![Vector6::zeros(); nb],
            v: vec![Vector6::zeros(); nb],
            c: vec![Vector6::zeros(); nb],
            U: vec![Vector6::zeros(); nb],
            D: vec![T::zero(); nb],
            u: vec![T::zero(); nb],
        }
    }
}

#[inline(always)]
fn split<T: Real>(m: &Vector6<T>) -> (Vector3<T>, Vector3<T>) {
    (Vector3::new(m[0], m[1], m[2]), Vector3::new(m[3], m[4], m[5]))
}

#[inline(always)]
fn join<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector6<T> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// `X m` for the motion transform from the parent (`E = R^T`, child origin `r` in the parent).
#[inline(always)]
fn x_motion<T: Real>(R: &Matrix3<T>, r: &Vector3<T>, m: &Vector6<T>) -> Vector6<T> {
    let (w, v) = split(m);
    join(&mtv(R, &w), &mtv(R, &(v - cross(r, &w))))
}

/// `X^T f`: a force in the child frame expressed in the parent.
#[inline(always)]
fn x_force_t<T: Real>(R: &Matrix3<T>, r: &Vector3<T>, f: &Vector6<T>) -> Vector6<T> {
    let (n, f) = split(f);
    let n = mv(R, &n);
    let ff = mv(R, &f);
    join(&(n + cross(r, &ff)), &ff)
}

/// `[w; v] x_motion [w2; v2] = [w x w2; w x v2 + v x w2]`.
#[inline(always)]
fn cross_m<T: Real>(a: &Vector6<T>, b: &Vector6<T>) -> Vector6<T> {
    let ((w, v), (w2, v2)) = (split(a), split(b));
    join(&cross(&w, &w2), &(cross(&w, &v2) + cross(&v, &w2)))
}

/// `[w; v] x_force [n; f] = [w x n + v x f; w x f]`.
#[inline(always)]
fn cross_f<T: Real>(w: &Vector3<T>, v: &Vector3<T>, n: &Vector3<T>, f: &Vector3<T>) -> Vector6<T> {
    join(&(cross(w, n) + cross(v, f)), &cross(w, f))
}

/// `x_ddot` by the articulated-body algorithm, into `data.ddq`: the same dynamics as
/// [`crate::forward_dynamics`] in `O(n)` (Featherstone 2008, Table 7.1, with the inertias held
/// as 3x3 blocks). Allocation-free.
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
        let qd = v[b.coord];
        let vj =
            if b.revolute { join(&(b.axis * qd), &Vector3::zeros()) } else { join(&Vector3::zeros(), &(b.axis * qd)) };
        let vi = if i == 0 { vj } else { x_motion(&data.R_local[i], &data.p_local[i], &ab.v[i - 1]) + vj };
        ab.v[i] = vi;
        ab.c[i] = cross_m(&vi, &vj);
        let I = Inertia6::rigid(b);
        let (w, vl) = split(&vi);
        let (n, f) = I.mul(&w, &vl);
        ab.pA[i] = cross_f(&w, &vl, &n, &f);
        ab.IA[i] = I;
    }
    // Pass 2 (inward): articulated inertias and bias forces.
    for i in (0..nb).rev() {
        let b = &data.bodies[i];
        let I = ab.IA[i];
        // U = I S: S = [axis; 0] (revolute) or [0; axis] (prismatic).
        let (Ut, Ub) =
            if b.revolute { (mv(&I.A, &b.axis), mtv(&I.B, &b.axis)) } else { (mv(&I.B, &b.axis), mv(&I.C, &b.axis)) };
        let (pt, pb) = split(&ab.pA[i]);
        let (Su, Sp) = if b.revolute { (b.axis.dot(&Ut), b.axis.dot(&pt)) } else { (b.axis.dot(&Ub), b.axis.dot(&pb)) };
        let D = Su + data.armature[b.coord];
        let u = data.rhs[b.coord] - Sp;
        ab.U[i] = join(&Ut, &Ub);
        ab.D[i] = D;
        ab.u[i] = u;
        if i > 0 {
            // Ia = I - U U^T / D; pa = pA + Ia c + U u / D.
            let inv = T::one() / D;
            let (Wt, Wb) = (Ut * inv, Ub * inv);
            let Ia = Inertia6 { A: I.A - outer(&Ut, &Wt), B: I.B - outer(&Ut, &Wb), C: I.C - outer(&Ub, &Wb) };
            let (ct, cb) = split(&ab.c[i]);
            let (n, f) = Ia.mul(&ct, &cb);
            let s = u * inv;
            let pa = join(&(pt + n + Ut * s), &(pb + f + Ub * s));
            let (R, r) = (data.R_local[i], data.p_local[i]);
            ab.IA[i - 1].add_assign(&Ia.in_parent(&R, &r));
            let addp = x_force_t(&R, &r, &pa);
            ab.pA[i - 1] += addp;
        }
    }
    // Pass 3 (outward): accelerations.
    let g = data.gravity;
    let mut ap = Vector6::new(T::zero(), T::zero(), T::zero(), -g.x, -g.y, -g.z);
    for i in 0..nb {
        let b = &data.bodies[i];
        let a1 = x_motion(&data.R_local[i], &data.p_local[i], &ap) + ab.c[i];
        let qdd = (ab.u[i] - ab.U[i].dot(&a1)) / ab.D[i];
        data.ddq[b.coord] = qdd;
        let (at, alin) = split(&a1);
        ap = if b.revolute { join(&(at + b.axis * qdd), &alin) } else { join(&at, &(alin + b.axis * qdd)) };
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
    /// chains ABA took 1.12x the time of CRBA + Cholesky at n = 12 and 0.77x at n = 24 with the
    /// 6x6 transforms, 0.95x and 0.62x with the 3x3-block ones (`benches/scaling.rs`,
    /// docs/benchmarks.md); 16 is kept, so that no shipped model changed algorithm.
    pub const CROSSOVER: usize = 16;

    /// The algorithm this choice runs on `model`: `Auto` is ABA from [`ForwardAlgorithm::CROSSOVER`]
    /// coordinates on, CRBA + Cholesky below.
    pub fn resolve(self, model: &Model) -> ForwardAlgorithm {
        match self {
            ForwardAlgorithm::Auto if model.nv() >= ForwardAlgorithm::CROSSOVER => ForwardAlgorithm::Aba,
            ForwardAlgorithm::Auto => ForwardAlgorithm::Crba,
            other => other,
        }
    }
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
    let use_aba = algorithm.resolve(model) == ForwardAlgorithm::Aba;
    if use_aba { aba(model, data, x, v, tau_q) } else { crate::forward_dynamics(model, data, x, v, tau_q) }
}
