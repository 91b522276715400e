//! The cartesian end-point model, eqs. (2.5)-(2.6).
//!
//! With `dim p = n` and `J_q` invertible, the change of variables `[p; eps] = [f(q, delta); delta]`
//! turns (2.1) into (2.5) with
//! `[A_pp A_pe; A_ep A_ee] = A [J_q^-1, -J_q^-1 J_delta; 0, I]`,
//! `[B_pp B_pe] = B_qq [J_q^-1, -J_q^-1 J_delta]` and, folding the `J_dot` terms in,
//! `[c_p; c_eps] = C - [A_pp; A_ep] J_dot x_dot`.

use crate::dynamics::{crba_local, rnea_local};
use crate::{Data, Real, jdot_v, lit};
use flexarm_model::Model;
use flexarm_numeric::{Lu, one_norm};
use nalgebra::{DMatrix, DVector};

/// The coefficients of the cartesian model (2.5)-(2.6) at one state.
#[derive(Clone, Debug)]
pub struct CartesianModel<T: Real> {
    /// `A_pp` (n x n).
    pub A_pp: DMatrix<T>,
    /// `A_p_eps` (n x m).
    pub A_pe: DMatrix<T>,
    /// `A_eps_p` (m x n).
    pub A_ep: DMatrix<T>,
    /// `A_eps_eps` (m x m).
    pub A_ee: DMatrix<T>,
    /// `B_pp` (n x n).
    pub B_pp: DMatrix<T>,
    /// `B_p_eps` (n x m).
    pub B_pe: DMatrix<T>,
    /// `c_p` (n), including the `J_dot` terms.
    pub c_p: DVector<T>,
    /// `c_eps` (m), including the `J_dot` terms.
    pub c_e: DVector<T>,
    /// `J_q^-1` (n x n).
    pub J_q_inv: DMatrix<T>,
    /// `J_q^-1 J_delta` (n x m).
    pub Jinv_Jd: DMatrix<T>,
    /// 1-norm condition number of `J_q` at this state.
    pub cond: T,
    lu: Lu<T>,
}

impl<T: Real> CartesianModel<T> {
    /// Zero coefficients for `n` actual and `m` fictitious joints.
    pub fn new(n: usize, m: usize) -> CartesianModel<T> {
        CartesianModel {
            A_pp: DMatrix::zeros(n, n),
            A_pe: DMatrix::zeros(n, m),
            A_ep: DMatrix::zeros(m, n),
            A_ee: DMatrix::zeros(m, m),
            B_pp: DMatrix::zeros(n, n),
            B_pe: DMatrix::zeros(n, m),
            c_p: DVector::zeros(n),
            c_e: DVector::zeros(m),
            J_q_inv: DMatrix::zeros(n, n),
            Jinv_Jd: DMatrix::zeros(n, m),
            cond: T::zero(),
            lu: Lu::new(n),
        }
    }
}

/// Why the cartesian model cannot be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CartesianError {
    /// The task space has another dimension than the number of actual joints.
    #[error(
        "the cartesian model (2.5) needs dim p = n: task space {task:?} has dimension {dim}, the model has n = {n}"
    )]
    TaskDimension {
        /// Task space.
        task: flexarm_model::TaskSpace,
        /// Its dimension.
        dim: usize,
        /// Number of actual joints.
        n: usize,
    },
    /// `J_q` is singular or too ill-conditioned at this configuration.
    #[error(
        "J_q is singular or ill-conditioned at this configuration: condition number (1-norm) {cond:e} exceeds {max:e}"
    )]
    IllConditioned {
        /// Its 1-norm condition number (infinite when singular).
        cond: f64,
        /// The bound it exceeds.
        max: f64,
    },
}

/// Coefficients of the cartesian model (2.5)-(2.6) at `(x, v)`, into `data.cart`.
///
/// Fails when `dim p != n`, or when the 1-norm condition number of `J_q` exceeds `max_cond`
/// (e.g. `1e8`); the error reports the condition number. Does not allocate.
pub fn cartesian_model<'a, T: Real>(
    model: &Model,
    data: &'a mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    max_cond: f64,
) -> Result<&'a CartesianModel<T>, CartesianError> {
    let (n, m) = (model.n(), model.m());
    let dim = model.task_space().dim();
    if dim != n {
        return Err(CartesianError::TaskDimension { task: model.task_space(), dim, n });
    }
    crate::jacobian(model, data, x);
    jdot_v(model, data, x, v);
    crba_local(data);
    rnea_local(data, Some(v), None, true);
    data.C.copy_from(&data.tau);
    let Data { J, A, C, Jdv, cart, .. } = data;
    // LU with partial pivoting of J_q, then J_q^-1 column by column.
    let cm = &mut *cart;
    let norm_J = one_norm(&J.columns(0, n));
    if !cm.lu.factor(&J.columns(0, n)) {
        return Err(CartesianError::IllConditioned { cond: f64::INFINITY, max: max_cond });
    }
    cm.lu.inverse_to(&mut cm.J_q_inv);
    let cond = norm_J * one_norm(&cm.J_q_inv);
    cm.cond = cond;
    if !(cond <= lit::<T>(max_cond)) {
        let cond_f64 = nalgebra::try_convert::<T, f64>(cond).unwrap_or(f64::INFINITY);
        return Err(CartesianError::IllConditioned { cond: cond_f64, max: max_cond });
    }
    // J_q^-1 J_delta.
    cm.Jinv_Jd.gemm(T::one(), &cm.J_q_inv, &J.columns(n, m), T::zero());
    let A_qq = A.view((0, 0), (n, n));
    let A_qd = A.view((0, n), (n, m));
    let A_dq = A.view((n, 0), (m, n));
    let A_dd = A.view((n, n), (m, m));
    cm.A_pp.gemm(T::one(), &A_qq, &cm.J_q_inv, T::zero());
    cm.A_pe.copy_from(&A_qd);
    cm.A_pe.gemm(-T::one(), &A_qq, &cm.Jinv_Jd, T::one());
    cm.A_ep.gemm(T::one(), &A_dq, &cm.J_q_inv, T::zero());
    cm.A_ee.copy_from(&A_dd);
    cm.A_ee.gemm(-T::one(), &A_dq, &cm.Jinv_Jd, T::one());
    for i in 0..n {
        let b: T = lit(model.damping()[i]);
        for j in 0..n {
            cm.B_pp[(i, j)] = b * cm.J_q_inv[(i, j)];
        }
        for j in 0..m {
            cm.B_pe[(i, j)] = -b * cm.Jinv_Jd[(i, j)];
        }
    }
    cm.c_p.copy_from(&C.rows(0, n));
    cm.c_p.gemv(-T::one(), &cm.A_pp, Jdv, T::one());
    cm.c_e.copy_from(&C.rows(n, m));
    cm.c_e.gemv(-T::one(), &cm.A_ep, Jdv, T::one());
    Ok(&data.cart)
}
