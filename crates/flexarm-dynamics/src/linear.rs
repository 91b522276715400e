//! Linearisation of the arm (2.1)+(2.2) about any state and input, exactly, by forward-mode dual
//! numbers through [`forward_dynamics`] and [`end_point`] (no step size).
//!
//! State `s = [x; x_dot] = [q; delta; q_dot; delta_dot]` (`2 (n + m)`), input the joint torques
//! `tau_q` (`n`): `s_dot = f(s, tau_q) ~ f(s0, tau0) + A (s - s0) + B (tau_q - tau0)`, and the end
//! point `p = f(q, delta)` of (2.3), `p ~ p0 + C_p (s - s0)`. Gravity's geometric stiffness, the
//! velocity-product terms and the springs' and dampers' forces are all in `A`.

use crate::{Data, end_point, forward_dynamics};
use flexarm_model::Model;
use flexarm_opcount::Dual;
use nalgebra::{DMatrix, DVector};

/// The continuous linear model `s_dot = A s + B tau_q`, `p = C_p s` about one point (deviations).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearisation {
    /// `d f / d s` (`2nv x 2nv`, `nv = n + m`).
    pub A: DMatrix<f64>,
    /// `d f / d tau_q` (`2nv x n`).
    pub B: DMatrix<f64>,
    /// `d p / d s` (task dimension x `2nv`): the end point's rows; zero on the rates.
    pub C_p: DMatrix<f64>,
}

/// `A`, `B` and `C_p` at `x = [q; delta]`, `v = x_dot`, `tau_q` (see the module docs): one dual
/// forward-dynamics pass per state and input direction (`2nv + n`), one dual end-point pass per
/// coordinate. Panics on vectors of the wrong length.
pub fn linearise(model: &Model, x: &DVector<f64>, v: &DVector<f64>, tau_q: &DVector<f64>) -> Linearisation {
    let (n, nv) = (model.n(), model.nv());
    assert!(x.len() == nv && v.len() == nv && tau_q.len() == n, "x and v need n + m entries, tau_q n");
    let mut data = Data::<Dual>::new(model);
    let ns = 2 * nv;
    let mut A = DMatrix::zeros(ns, ns);
    let mut B = DMatrix::zeros(ns, n);
    let seed = |dir: usize, at: usize, val: f64| if dir == at { Dual::variable(val) } else { Dual::constant(val) };
    for dir in 0..ns + n {
        let xd = DVector::from_fn(nv, |i, _| seed(dir, i, x[i]));
        let vd = DVector::from_fn(nv, |i, _| seed(dir, nv + i, v[i]));
        let td = DVector::from_fn(n, |i, _| seed(dir, ns + i, tau_q[i]));
        let a = forward_dynamics(model, &mut data, &xd, &vd, &td);
        let mut col = if dir < ns { A.column_mut(dir) } else { B.column_mut(dir - ns) };
        for i in 0..nv {
            col[i] = vd[i].du;
            col[nv + i] = a[i].du;
        }
    }
    let dims = model.task_space().dim();
    let mut C_p = DMatrix::zeros(dims, ns);
    for dir in 0..nv {
        let xd = DVector::from_fn(nv, |i, _| seed(dir, i, x[i]));
        let p = end_point(model, &mut data, &xd);
        for r in 0..dims {
            C_p[(r, dir)] = p[r].du;
        }
    }
    Linearisation { A, B, C_p }
}

/// The exact zero-order-hold discretisation over `T`: `s_(k+1) = Phi s_k + Gamma u_k` with
/// `Phi = e^(A T)`, `Gamma = int_0^T e^(A t) dt B`, both from one exponential of the augmented
/// matrix `[[A, B], [0, 0]] T`.
pub fn zero_order_hold(A: &DMatrix<f64>, B: &DMatrix<f64>, T: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (ns, nu) = (A.nrows(), B.ncols());
    let mut Aug = DMatrix::<f64>::zeros(ns + nu, ns + nu);
    Aug.view_mut((0, 0), (ns, ns)).copy_from(A);
    Aug.view_mut((0, ns), (ns, nu)).copy_from(B);
    let E = (Aug * T).exp();
    (E.view((0, 0), (ns, ns)).into_owned(), E.view((0, ns), (ns, nu)).into_owned())
}
