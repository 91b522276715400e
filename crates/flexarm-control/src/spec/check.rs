//! The checks the controllers' `validate` share: a refusal naming its field, a per-joint list, a
//! stable double pole, a finite positive number, the task Jacobian's rank at the start pose.

use crate::poles::Pole;
use crate::spec::ControlError;
use flexarm_model::Model;

/// A refusal of `field` (as written in a scenario, e.g. `controller.forgetting`).
pub(crate) fn bad(field: &str, reason: String) -> ControlError {
    ControlError::BadField { field: field.into(), reason }
}

/// `controller.<name>` must be finite and positive (`why`: the equation that needs it, or empty).
pub(crate) fn positive(name: &str, v: f64, why: &str) -> Result<(), ControlError> {
    if v > 0.0 && v.is_finite() {
        return Ok(());
    }
    Err(bad(&format!("controller.{name}"), format!("{v} must be positive{why}")))
}

/// An optional amplitude (`controller.<name>`) must be finite and `>= 0`.
pub(crate) fn amplitude(name: &str, a: Option<f64>) -> Result<(), ControlError> {
    match a {
        Some(a) if !(a.is_finite() && a >= 0.0) => {
            Err(bad(&format!("controller.{name}"), format!("{a} must be a finite amplitude >= 0")))
        }
        _ => Ok(()),
    }
}

/// A double pole at period `T` must be stable (inside the unit circle).
pub(crate) fn pole(field: &str, p: Pole, T: f64) -> Result<(), ControlError> {
    flexarm_timescale::check_pole("double", p.z(T)).map_err(|e| bad(field, format!("{p:?} at T = {T} s: {e}")))
}

/// Checks a per-joint list: `n` finite entries, each passing `ok` (described by `what`).
pub(crate) fn per_joint(
    field: &str,
    v: &[f64],
    n: usize,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(bad(field, format!("needs {n} entries (one per actual joint), has {}", v.len())));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !(x.is_finite() && ok(**x))) {
        return Err(bad(field, format!("entry {i} = {x} must be finite and {what}")));
    }
    Ok(())
}

/// Refuses a start pose (the IK seed) where the task Jacobian is rank-deficient: condition number
/// of `N N^T` above `max_condition`.
pub(crate) fn start_rank(model: &Model, seed: &[f64], max_condition: f64) -> Result<(), ControlError> {
    let (n, dim) = (model.n(), model.task_space().dim());
    let mut data = flexarm_dynamics::Data::<f64>::new(model);
    let mut x = nalgebra::DVector::zeros(model.nv());
    x.rows_mut(0, n).copy_from_slice(seed);
    let J = flexarm_dynamics::jacobian(model, &mut data, &x).view((0, 0), (dim, n)).clone_owned();
    let M = &J * J.transpose();
    let mut lu = flexarm_numeric::Lu::new(dim);
    let cond = if lu.factor(&M) { flexarm_numeric::one_norm(&M) * lu.inverse_one_norm() } else { f64::INFINITY };
    if !(cond <= max_condition) {
        return Err(bad(
            "ik_seed",
            format!(
                "the task Jacobian is rank-deficient at the start pose {seed:?} (condition number of N N^T {cond:.3e} > {max_condition:.1e})"
            ),
        ));
    }
    Ok(())
}

/// Puts a law in the chosen scalar behind the f64 interface. `$make` builds the law for the scalar `S`.
macro_rules! in_precision {
    ($precision:expr, $model:expr, |$S:ident| $make:expr) => {{
        use $crate::scalar::InScalar;
        let (n, m, dim) = ($model.n(), $model.m(), $model.task_space().dim());
        let boxed: Box<dyn $crate::Law<f64>> = match $precision {
            $crate::Precision::F64 => {
                type $S = f64;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
            $crate::Precision::F32 => {
                type $S = f32;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
            $crate::Precision::Counted => {
                type $S = flexarm_opcount::Counted;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
        };
        boxed
    }};
}
pub(crate) use in_precision;
