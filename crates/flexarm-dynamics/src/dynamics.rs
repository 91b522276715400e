//! Joint-space dynamics (2.1)+(2.2): RNEA, CRBA, Coriolis matrix, forward and inverse dynamics.
//!
//! The recursions run in body frames (Luh, Walker & Paul's Newton-Euler; Featherstone's CRBA).
//! Gravity enters as a base acceleration `-g`.

use crate::kinematics::{local_placements, world_placements};
use crate::small::{cross, mtv, mv, rotate_sym};
use crate::{Data, Real, check_sizes};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Recursive Newton-Euler: `tau = A(x) a + C(x, v)` of eq. (2.1), into `data.tau`.
///
/// Includes the reflected actuator inertias (`armature * a`) and gravity; excludes the damping
/// `B x_dot` and the springs of (2.2), which [`inverse_dynamics`] adds.
pub fn rnea<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
) -> &'a DVector<T> {
    check_sizes(model, data, x);
    check_sizes(model, data, v);
    check_sizes(model, data, a);
    local_placements(data, x);
    rnea_local(data, Some(v), Some(a), true);
    &data.tau
}

/// Newton-Euler over the local placements already in `data`; `a = None` means zero acceleration.
pub(crate) fn rnea_local<T: Real>(
    data: &mut Data<T>,
    v: Option<&DVector<T>>,
    a: Option<&DVector<T>>,
    with_gravity: bool,
) {
    let nb = data.bodies.len();
    if v.is_none() && a.is_none() {
        // At rest (the gravity forces): no angular velocity or acceleration anywhere, so the
        // forward pass carries only the rotated gravity acceleration, `f = m a`, `n = h x a`.
        let mut a_p = if with_gravity { -data.gravity } else { Vector3::zeros() };
        for i in 0..nb {
            let b = &data.bodies[i];
            let ai = mtv(&data.R_local[i], &a_p);
            data.w[i] = Vector3::zeros();
            data.wd[i] = Vector3::zeros();
            data.a[i] = ai;
            data.f[i] = ai * b.mass;
            data.n[i] = cross(&b.h, &ai);
            a_p = ai;
        }
        for i in (0..nb).rev() {
            let b = &data.bodies[i];
            let z = b.axis;
            data.tau[b.coord] = if b.revolute { z.dot(&data.n[i]) } else { z.dot(&data.f[i]) };
            if i > 0 {
                let R = &data.R_local[i];
                let fp = mv(R, &data.f[i]);
                let np = mv(R, &data.n[i]) + cross(&data.p_local[i], &fp);
                data.f[i - 1] += fp;
                data.n[i - 1] += np;
            }
        }
        return;
    }
    let two = T::one() + T::one();
    let mut w_p = Vector3::zeros();
    let mut wd_p = Vector3::zeros();
    let mut a_p = if with_gravity { -data.gravity } else { Vector3::zeros() };
    for i in 0..nb {
        let b = &data.bodies[i];
        let R = &data.R_local[i];
        let p = data.p_local[i];
        let qd = v.map_or(T::zero(), |v| v[b.coord]);
        let qdd = a.map_or(T::zero(), |a| a[b.coord]);
        let mut ai = mtv(R, &(a_p + cross(&wd_p, &p) + cross(&w_p, &cross(&w_p, &p))));
        let mut wi = mtv(R, &w_p);
        let mut wdi = mtv(R, &wd_p);
        let z = b.axis;
        if b.revolute {
            wdi += cross(&wi, &z) * qd + z * qdd;
            wi += z * qd;
        } else {
            ai += cross(&wi, &z) * (two * qd) + z * qdd;
        }
        let h = b.h;
        let f = ai * b.mass + cross(&wdi, &h) + cross(&wi, &cross(&wi, &h));
        let Iw = mv(&b.I_o, &wi);
        let n = mv(&b.I_o, &wdi) + cross(&wi, &Iw) + cross(&h, &ai);
        data.w[i] = wi;
        data.wd[i] = wdi;
        data.a[i] = ai;
        data.f[i] = f;
        data.n[i] = n;
        w_p = wi;
        wd_p = wdi;
        a_p = ai;
    }
    for i in (0..nb).rev() {
        let b = &data.bodies[i];
        let z = b.axis;
        let tq = if b.revolute { z.dot(&data.n[i]) } else { z.dot(&data.f[i]) };
        let arm = data.armature[b.coord];
        data.tau[b.coord] = tq + a.map_or(T::zero(), |a| arm * a[b.coord]);
        if i > 0 {
            let R = &data.R_local[i];
            let fp = mv(R, &data.f[i]);
            let np = mv(R, &data.n[i]) + cross(&data.p_local[i], &fp);
            data.f[i - 1] += fp;
            data.n[i - 1] += np;
        }
    }
}

/// Bias vector `C(x, x_dot)` of eq. (2.1): Coriolis, centrifugal and gravitational forces, into `data.C`.
pub fn bias<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>, v: &DVector<T>) -> &'a DVector<T> {
    check_sizes(model, data, x);
    check_sizes(model, data, v);
    local_placements(data, x);
    rnea_local(data, Some(v), None, true);
    data.C.copy_from(&data.tau);
    &data.C
}

/// Gravity forces `g(x)` (the bias at zero velocity), into `data.tau`.
pub fn gravity<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>) -> &'a DVector<T> {
    check_sizes(model, data, x);
    local_placements(data, x);
    rnea_local(data, None, None, true);
    &data.tau
}

/// Inertia matrix `A(q, delta)` of eq. (2.1) by the composite-rigid-body algorithm, into `data.A`.
///
/// The reflected actuator inertias are added to the diagonal of `A_qq`.
///
/// ```
/// use flexarm_dynamics::{Data, inertia, rnea};
/// use nalgebra::DVector;
///
/// let model = flexarm_model::sample::bodur_sezer_2link();
/// let mut data = Data::<f64>::new(&model); // sized once; no algorithm allocates after this
/// let x = DVector::from_vec(vec![0.3, 1.0, 0.01]); // [q1, q2, delta1], eq. (2.1)'s order
/// let A = inertia(&model, &mut data, &x).clone();
/// assert!(A.clone().cholesky().is_some()); // symmetric positive definite
/// // A x_ddot = rnea(x, 0, x_ddot) - rnea(x, 0, 0): the two algorithms agree.
/// let (v, a) = (DVector::zeros(3), DVector::from_vec(vec![1.0, -2.0, 0.5]));
/// let with_a = rnea(&model, &mut data, &x, &v, &a).clone();
/// let without = rnea(&model, &mut data, &x, &v, &DVector::zeros(3)).clone();
/// assert!((&A * &a - (with_a - without)).amax() < 1e-12);
/// ```
pub fn inertia<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>) -> &'a DMatrix<T> {
    check_sizes(model, data, x);
    local_placements(data, x);
    crba_local(data);
    &data.A
}

pub(crate) fn crba_local<T: Real>(data: &mut Data<T>) {
    let nb = data.bodies.len();
    if data.crba_world {
        // Base-frame placements and each joint's motion axis in base axes, for the off-diagonal
        // products below.
        world_placements(data);
        for i in 0..nb {
            data.sw[i] = motion_axis_world(data, i);
        }
    }
    let half = T::one() / (T::one() + T::one());
    // The composite of the bodies beyond the current one, in the current body's frame, carried
    // in locals from one step of the backward pass to the next (the chain is serial: the parent
    // of body `j` is `j - 1`), so nothing is stored and reloaded between steps.
    let mut beyond: Option<(T, Vector3<T>, Matrix3<T>)> = None;
    for j in (0..nb).rev() {
        let bj = &data.bodies[j];
        let (m, h, I) = match beyond {
            None => (bj.mass, bj.h, bj.I_o),
            Some((mo, ho, Io)) => (bj.mass + mo, bj.h + ho, bj.I_o + Io),
        };
        let z = bj.axis;
        // The composite's force per unit rate of joint j, `I^c_j S_j`, in body j's frame:
        // `[n; f] = [I z; z x h]` (revolute) or `[h x z; m z]` (prismatic).
        let (mut f, mut n) = if bj.revolute {
            if bj.axis_z {
                (Vector3::new(-h.y, h.x, T::zero()), Vector3::new(I[(0, 2)], I[(1, 2)], I[(2, 2)]))
            } else {
                (cross(&z, &h), mv(&I, &z))
            }
        } else {
            (z * m, cross(&h, &z))
        };
        let cj = bj.coord;
        data.A[(cj, cj)] = project(bj, &f, &n) + data.armature[cj];
        if data.crba_world {
            // Column j above the diagonal as world-frame products: the force in base axes about
            // the base origin, `f0 = R_j f`, `n0 = R_j n + o_j x f0`, against each ancestor's
            // motion axis `[z_i; o_i x z_i]` (revolute) or `[0; z_i]` (prismatic), formed once:
            // 6 multiplications a pair instead of carrying (f, n) frame by frame (24), and no
            // chain of dependent products along the column.
            if j > 0 {
                let R = &data.R_world[j];
                let f0 = mv(R, &f);
                let n0 = mv(R, &n) + cross(&data.p_world[j], &f0);
                for i in 0..j {
                    let bi = &data.bodies[i];
                    let [za, zl] = &data.sw[i];
                    let val = if bi.revolute { za.dot(&n0) + zl.dot(&f0) } else { zl.dot(&f0) };
                    data.A[(bi.coord, cj)] = val;
                    data.A[(cj, bi.coord)] = val;
                }
            }
        } else {
            for i in (0..j).rev() {
                // Carried to the parent frame: `f' = R f`, `n' = R n + p x f'`.
                f = mv(&data.R_local[i + 1], &f);
                n = mv(&data.R_local[i + 1], &n) + cross(&data.p_local[i + 1], &f);
                let bi = &data.bodies[i];
                let val = project(bi, &f, &n);
                data.A[(bi.coord, cj)] = val;
                data.A[(cj, bi.coord)] = val;
            }
        }
        if j > 0 {
            // The composite in the parent's frame (parallel-axis theorem with first moments):
            // `I' = R I R^T + 2 (p.u) 1 - u p^T - p u^T` with `u = R h + m p / 2`, which is
            // `R I R^T + (2 p.Rh + m p.p) 1 - Rh p^T - p (Rh)^T - m p p^T`.
            let R = &data.R_local[j];
            let p = data.p_local[j];
            let hr = mv(R, &h);
            let Ir = rotate_sym(R, &I);
            let u = hr + p * (m * half);
            let (a, b, c) = (u.x * p.x, u.y * p.y, u.z * p.z);
            let (s01, s02, s12) = (u.x * p.y + p.x * u.y, u.x * p.z + p.x * u.z, u.y * p.z + p.y * u.z);
            let twice = |d: T| d + d;
            let (d0, d1, d2) = (Ir[(0, 0)] + twice(b + c), Ir[(1, 1)] + twice(a + c), Ir[(2, 2)] + twice(a + b));
            let (o01, o02, o12) = (Ir[(0, 1)] - s01, Ir[(0, 2)] - s02, Ir[(1, 2)] - s12);
            beyond = Some((m, hr + p * m, Matrix3::new(d0, o01, o02, o01, d1, o12, o02, o12, d2)));
        }
    }
}

/// Joint `j`'s motion axis in base axes at the base origin, `[z; o x z]` (revolute) or `[0; z]`
/// (prismatic), from the base-frame placements of the last `world_placements`.
#[inline(always)]
fn motion_axis_world<T: Real>(data: &Data<T>, j: usize) -> [Vector3<T>; 2] {
    let (b, R) = (&data.bodies[j], &data.R_world[j]);
    let z = mv(R, &b.axis);
    if b.revolute { [z, cross(&data.p_world[j], &z)] } else { [Vector3::zeros(), z] }
}

/// `S^T [n; f]` for one joint: `z . n` (revolute) or `z . f` (prismatic); `n_z` on a +z axis.
#[inline(always)]
fn project<T: Real>(b: &crate::BodyConst<T>, f: &Vector3<T>, n: &Vector3<T>) -> T {
    match (b.revolute, b.axis_z) {
        (true, true) => n.z,
        (true, false) => b.axis.dot(n),
        (false, _) => b.axis.dot(f),
    }
}

/// Left side of (2.1)+(2.2): `A a + B v + C + [0; K_s delta + K_d delta_dot]`, into `data.tau`.
///
/// For a motion of the free model its first `n` entries are the actuator torques `tau_q` and
/// the last `m` are zero; a non-zero `delta` entry is the external torque the motion would need.
pub fn inverse_dynamics<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
) -> &'a DVector<T> {
    rnea(model, data, x, v, a);
    add_damping_and_springs(model, data, x, v, T::one());
    &data.tau
}

/// `tau += sign * (B v + [0; K_s delta + K_d delta_dot])`.
pub(crate) fn add_damping_and_springs<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    sign: T,
) {
    let n = model.n();
    for i in 0..n {
        data.tau[i] += sign * crate::lit::<T>(model.damping()[i]) * v[i];
    }
    for k in 0..model.m() {
        let i = n + k;
        let ks: T = crate::lit(model.stiffness()[k]);
        let kd: T = crate::lit(model.spring_damping()[k]);
        data.tau[i] += sign * (ks * x[i] + kd * v[i]);
    }
}

/// Forward dynamics of (2.1)+(2.2): `x_ddot = A^-1 ([tau_q; -K_s delta - K_d delta_dot] - B x_dot - C)`, into `data.ddq`.
///
/// `tau_q` has `n` entries (the actual joints). Computed as CRBA + RNEA bias + an in-place Cholesky
/// solve; `data.A` and `data.C` hold the inertia matrix and bias afterwards.
pub fn forward_dynamics<'a, T: Real>(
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
    crba_local(data);
    rnea_local(data, Some(v), None, true);
    data.C.copy_from(&data.tau);
    // tau <- B v + C + [0; K_s delta + K_d delta_dot]; rhs = [tau_q; 0] - tau.
    add_damping_and_springs(model, data, x, v, T::one());
    let nv = model.nv();
    for i in 0..nv {
        let t = if i < model.n() { tau_q[i] } else { T::zero() };
        data.rhs[i] = t - data.tau[i];
    }
    cholesky_solve(&data.A, &mut data.L, &mut data.rhs);
    data.ddq.copy_from(&data.rhs);
    &data.ddq
}

/// [`forward_dynamics`] with an external generalised force `f_ext` on every coordinate (`n + m`
/// entries, e.g. `J^T f` of a contact at the end point): `x_ddot = A^-1 ([tau_q; -K_s delta -
/// K_d delta_dot] + f_ext - B x_dot - C)`, into `data.ddq`.
pub fn forward_dynamics_ext<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    tau_q: &DVector<T>,
    f_ext: &DVector<T>,
) -> &'a DVector<T> {
    check_sizes(model, data, f_ext);
    forward_dynamics(model, data, x, v, tau_q);
    // A is linear: add A^-1 f_ext with the factor just made (L holds the Cholesky factor of A).
    data.rhs.copy_from(f_ext);
    let n = data.rhs.len();
    for i in 0..n {
        let mut s = data.rhs[i];
        for k in 0..i {
            s -= data.L[(i, k)] * data.rhs[k];
        }
        data.rhs[i] = s / data.L[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = data.rhs[i];
        for k in i + 1..n {
            s -= data.L[(k, i)] * data.rhs[k];
        }
        data.rhs[i] = s / data.L[(i, i)];
    }
    for i in 0..n {
        data.ddq[i] += data.rhs[i];
    }
    &data.ddq
}

/// The acceleration `a` of one linearly implicit step of length `h`: the springs and dampers of
/// (2.1)+(2.2) (`B`, `K_s`, `K_d`, all diagonal and linear) taken by the trapezoidal rule about the
/// state `(x_lin, v_lin)`, the rest (inertia, Coriolis, gravity, `tau`) at `(x, v)`:
///
/// `(A(x) + h/2 D + h^2/4 K) a = tau - C(x, v) - K x_lin - D v_lin - h/2 K v_lin`,
///
/// with `D = diag(B, K_d)`, `K = diag(0, K_s)` and `tau` the generalised force on every coordinate
/// (`n + m`: the joint torques, zero on the deflections, plus any external force). Then
/// `v_lin + h a` and `x_lin + h v_lin + h^2/2 a` are the trapezoidal step from `(x_lin, v_lin)`;
/// the stiff springs of a finely discretised beam are then stable at any `h` (their energy is
/// kept, not damped, by the rule). With `h = 0` and `(x_lin, v_lin) = (x, v)` it is
/// [`forward_dynamics`]. Into `data.ddq`; `data.A` holds `A(x)` afterwards. Allocation-free.
pub fn forward_dynamics_implicit<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    (x_lin, v_lin): (&DVector<T>, &DVector<T>),
    tau: &DVector<T>,
    h: T,
) -> &'a DVector<T> {
    check_sizes(model, data, x);
    check_sizes(model, data, v);
    check_sizes(model, data, x_lin);
    check_sizes(model, data, v_lin);
    check_sizes(model, data, tau);
    local_placements(data, x);
    crba_local(data);
    rnea_local(data, Some(v), None, true);
    data.C.copy_from(&data.tau);
    add_damping_and_springs(model, data, x_lin, v_lin, T::one());
    let (n, nv) = (model.n(), model.nv());
    let half: T = crate::lit(0.5);
    let (hd, hk) = (half * h, half * half * h * h);
    for i in 0..nv {
        data.rhs[i] = tau[i] - data.tau[i];
        data.shift[i] = if i < n { hd * crate::lit::<T>(model.damping()[i]) } else { T::zero() };
    }
    for k in 0..model.m() {
        let i = n + k;
        let ks: T = crate::lit(model.stiffness()[k]);
        let kd: T = crate::lit(model.spring_damping()[k]);
        data.rhs[i] -= hd * ks * v_lin[i];
        data.shift[i] = hd * kd + hk * ks;
    }
    cholesky_solve_shifted(&data.A, Some(&data.shift), &mut data.L, &mut data.rhs);
    data.ddq.copy_from(&data.rhs);
    &data.ddq
}

/// Solves `A y = b` in place (`b <- y`) for symmetric positive definite `A`, using `L` as scratch.
///
/// A non-positive pivot (a singular `A`, or NaN input) propagates NaN into the result, which the
/// simulator reports as divergence; it never panics.
pub(crate) fn cholesky_solve<T: Real>(A: &DMatrix<T>, L: &mut DMatrix<T>, b: &mut DVector<T>) {
    cholesky_solve_shifted(A, None, L, b);
}

/// [`cholesky_solve`] of `(A + diag(shift)) y = b`; `A` is left as it is.
pub(crate) fn cholesky_solve_shifted<T: Real>(
    A: &DMatrix<T>,
    shift: Option<&DVector<T>>,
    L: &mut DMatrix<T>,
    b: &mut DVector<T>,
) {
    let n = A.nrows();
    for j in 0..n {
        let mut d = A[(j, j)];
        if let Some(s) = shift {
            d += s[j];
        }
        for k in 0..j {
            d -= L[(j, k)] * L[(j, k)];
        }
        let d = if d > T::zero() { d.sqrt() } else { T::zero() / T::zero() };
        L[(j, j)] = d;
        for i in j + 1..n {
            let mut s = A[(i, j)];
            for k in 0..j {
                s -= L[(i, k)] * L[(j, k)];
            }
            L[(i, j)] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= L[(i, k)] * b[k];
        }
        b[i] = s / L[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= L[(k, i)] * b[k];
        }
        b[i] = s / L[(i, i)];
    }
}

/// Kinetic energy `1/2 x_dot^T A x_dot` (J), including the actuator rotors.
pub fn kinetic_energy<T: Real>(model: &Model, data: &mut Data<T>, x: &DVector<T>, v: &DVector<T>) -> T {
    inertia(model, data, x);
    let Av = &data.A * v;
    Av.dot(v) * nalgebra::convert::<f64, T>(0.5)
}

/// Potential energy: gravity `-sum m_i g . c_i` plus springs `1/2 delta^T K_s delta` (J).
pub fn potential_energy<T: Real>(model: &Model, data: &mut Data<T>, x: &DVector<T>) -> T {
    crate::forward_kinematics(model, data, x);
    let mut u = T::zero();
    for (i, b) in data.bodies.iter().enumerate() {
        let c_w = data.p_world[i] + data.R_world[i] * b.com;
        u -= b.mass * data.gravity.dot(&c_w);
    }
    for k in 0..model.m() {
        let d = x[model.n() + k];
        u += crate::lit::<T>(0.5 * model.stiffness()[k]) * d * d;
    }
    u
}

/// Coriolis matrix `C(x, x_dot)` with `C(x, x_dot) x_dot` = the velocity part of the bias and
/// `A_dot - 2 C` skew-symmetric, into `data.C_mat`.
///
/// Uses the body-level factorisation `C = sum_i J_i^T (I_i J_dot_i + B_i J_i)`,
/// `B_i = 1/2 [ (V_i x*) I_i - I_i (V_i x) + (I_i V_i) xbar* ]` (Echeverria Garofalo et al. 2013),
/// with spatial quantities in the base frame at the base origin. `O((n+m)^3)`; not a hot-path kernel.
pub fn coriolis_matrix<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
) -> &'a DMatrix<T> {
    check_sizes(model, data, v);
    crate::forward_kinematics(model, data, x);
    let nb = data.bodies.len();
    let half: T = crate::lit(0.5);
    // Joint motion vectors S_j (angular, linear at base origin), body velocities V_j, S_dot_j = V_j x S_j.
    let mut V = [Vector3::zeros(), Vector3::zeros()];
    for j in 0..nb {
        let s = motion_axis_world(data, j);
        let qd = v[data.bodies[j].coord];
        V = [V[0] + s[0] * qd, V[1] + s[1] * qd];
        data.sw[j] = s;
        data.vw[j] = V;
        data.swd[j] = motion_cross(&V, &s);
    }
    data.C_mat.fill(T::zero());
    for i in 0..nb {
        let b = &data.bodies[i];
        let m = b.mass;
        let c_w = data.p_world[i] + data.R_world[i] * b.com;
        let Ibar = data.R_world[i] * b.I_c * data.R_world[i].transpose();
        let I_O = Ibar + (Matrix3::identity() * c_w.dot(&c_w) - c_w * c_w.transpose()) * m;
        let inertia = |u: &[Vector3<T>; 2]| -> [Vector3<T>; 2] {
            [I_O * u[0] + c_w.cross(&u[1]) * m, u[1] * m - c_w.cross(&u[0]) * m]
        };
        let Vi = data.vw[i];
        let IV = inertia(&Vi);
        for k in 0..=i {
            // y = I_i S_dot_k + B_i S_k
            let s = data.sw[k];
            let t1 = inertia(&data.swd[k]);
            let a1 = force_cross(&Vi, &inertia(&s));
            let a2 = inertia(&motion_cross(&Vi, &s));
            let a3 = force_cross(&s, &IV);
            let y = [t1[0] + (a1[0] - a2[0] + a3[0]) * half, t1[1] + (a1[1] - a2[1] + a3[1]) * half];
            let ck = data.bodies[k].coord;
            for l in 0..=i {
                let sl = data.sw[l];
                let cl = data.bodies[l].coord;
                data.C_mat[(cl, ck)] += sl[0].dot(&y[0]) + sl[1].dot(&y[1]);
            }
        }
    }
    &data.C_mat
}

/// Spatial motion cross product `V x S` (angular, linear).
#[inline]
fn motion_cross<T: Real>(V: &[Vector3<T>; 2], s: &[Vector3<T>; 2]) -> [Vector3<T>; 2] {
    [V[0].cross(&s[0]), V[0].cross(&s[1]) + V[1].cross(&s[0])]
}

/// Spatial force cross product `V x* F` (moment, force).
#[inline]
fn force_cross<T: Real>(V: &[Vector3<T>; 2], F: &[Vector3<T>; 2]) -> [Vector3<T>; 2] {
    [V[0].cross(&F[0]) + V[1].cross(&F[1]), V[0].cross(&F[1])]
}
