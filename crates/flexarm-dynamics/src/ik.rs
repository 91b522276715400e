//! Inverse kinematics of the end-point map (2.3) with the fictitious joints held: Newton on `q`.

use crate::{Data, Real, end_point, jacobian};
use flexarm_model::Model;
use flexarm_numeric::{Lu, one_norm};
use nalgebra::DVector;

/// A task point carried by an error without allocating (task spaces have at most 6 coordinates),
/// so that a failed solve in a controller step allocates nothing.
#[derive(Clone, Copy, PartialEq)]
pub struct TaskPoint {
    values: [f64; 6],
    len: usize,
}

impl TaskPoint {
    /// The coordinates.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

impl core::fmt::Debug for TaskPoint {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self.as_slice(), f)
    }
}

/// Why inverse kinematics failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The task space has another dimension than `n`.
    #[error("inverse kinematics needs dim p = n: task dimension {dim}, n = {n}")]
    TaskDimension {
        /// Task dimension.
        dim: usize,
        /// Actual joints.
        n: usize,
    },
    /// Newton did not reach the target: it is out of reach (or the iteration left the branch).
    #[error("target {target:?} not reached (residual {residual:e} m after {iterations} iterations): out of reach?")]
    OutOfReach {
        /// Target end point.
        target: TaskPoint,
        /// Remaining residual norm.
        residual: f64,
        /// Iterations done.
        iterations: usize,
    },
    /// `J_q` became singular or too ill-conditioned.
    #[error("target {target:?}: J_q singular or ill-conditioned (condition number {cond:e}) during inverse kinematics")]
    Singular {
        /// Target end point.
        target: TaskPoint,
        /// 1-norm condition number reached.
        cond: f64,
    },
}

/// Options of [`inverse_kinematics`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Residual tolerance on `|f(q, delta) - p|` (task units).
    pub tol: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Largest acceptable 1-norm condition number of `J_q`.
    pub max_cond: f64,
    /// Largest Newton step norm per iteration (rad or m): keeps the iteration on the seed's branch.
    pub max_step: f64,
}

impl IkOptions {
    /// Tolerances for the paper-sized arms: 1e-12 m, 50 iterations, condition 1e8, steps of 0.5.
    pub fn standard() -> IkOptions {
        IkOptions { tol: 1e-12, max_iter: 50, max_cond: 1e8, max_step: 0.5 }
    }
}

/// Workspace of [`inverse_kinematics`], sized once.
#[derive(Clone, Debug)]
pub struct IkWorkspace<T: Real> {
    lu: Lu<T>,
    r: DVector<T>,
}

impl<T: Real> IkWorkspace<T> {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> IkWorkspace<T> {
        let n = model.n();
        IkWorkspace { lu: Lu::new(n), r: DVector::zeros(n) }
    }
}

/// Solves `f(q, delta) = target` for `q` with `delta` held at its value in `x`, by Newton's method
/// from the `q` in `x` (the seed chooses the branch, e.g. elbow `q2 > 0`). `x` holds the solution.
///
/// Allocation-free after [`IkWorkspace::new`]; returns the number of iterations.
pub fn inverse_kinematics<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    ws: &mut IkWorkspace<T>,
    target: &DVector<T>,
    x: &mut DVector<T>,
    opts: &IkOptions,
) -> Result<usize, IkError> {
    let n = model.n();
    let dim = model.task_space().dim();
    if dim != n {
        return Err(IkError::TaskDimension { dim, n });
    }
    let to_f64 = |v: T| flexarm_numeric::to_f64(v);
    let target_vec = || {
        let mut values = [0.0; 6];
        for (o, &v) in values.iter_mut().zip(target.iter()) {
            *o = to_f64(v);
        }
        TaskPoint { values, len: target.len().min(6) }
    };
    // The tolerance cannot be below what the scalar resolves: 64 ulps of the target's size (for
    // f64 about 1e-14, under the default 1e-12; for f32 about 1e-5).
    let eps = to_f64(T::default_epsilon());
    let tol = opts.tol.max(64.0 * eps * (1.0 + to_f64(target.amax())));
    let mut residual = f64::INFINITY;
    for it in 0..=opts.max_iter {
        end_point(model, data, x);
        ws.r.copy_from(target);
        ws.r -= &data.p;
        residual = to_f64(ws.r.norm());
        if residual <= tol {
            return Ok(it);
        }
        if it == opts.max_iter || !residual.is_finite() {
            break;
        }
        jacobian(model, data, x);
        let norm = one_norm(&data.J.columns(0, n));
        if !ws.lu.factor(&data.J.columns(0, n)) {
            return Err(IkError::Singular { target: target_vec(), cond: f64::INFINITY });
        }
        // Condition number from the inverse's 1-norm (n solves; n is small).
        let inv_norm = ws.lu.inverse_one_norm();
        let cond = to_f64(norm * inv_norm);
        if !(cond <= opts.max_cond) {
            return Err(IkError::Singular { target: target_vec(), cond });
        }
        ws.lu.solve_in_place(&mut ws.r);
        let step = to_f64(ws.r.norm());
        if step > opts.max_step {
            ws.r *= nalgebra::convert::<f64, T>(opts.max_step / step);
        }
        for i in 0..n {
            x[i] += ws.r[i];
        }
    }
    Err(IkError::OutOfReach { target: target_vec(), residual, iterations: opts.max_iter })
}
