//! Statics: the deflection of the links under gravity with the actual joints held.

use crate::{self as dy, Data};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector};

/// The static deflection under gravity with the actual joints held at `q`: `delta` with
/// `K_s delta + g_delta(q, delta) = 0` (eq. (2.2) at rest), by Newton's method on a
/// finite-difference Jacobian of the gravity forces.
pub struct StaticDeflection {
    /// The full coordinates `[q; delta]` at rest.
    pub x: DVector<f64>,
    /// Displacement of the end point from the rigid arm (`delta = 0`) at the same `q` (m).
    pub end_displacement: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Largest residual `|K_s delta + g_delta|` (N m or N) at the end.
    pub residual: f64,
}

/// See [`StaticDeflection`]: `delta` at rest under gravity with `q` held (`q` has `n` entries).
pub fn static_deflection(model: &Model, q: &[f64]) -> StaticDeflection {
    let (n, m) = (model.n(), model.m());
    let mut data = Data::<f64>::new(model);
    let mut x = DVector::zeros(n + m);
    x.rows_mut(0, n).copy_from_slice(q);
    let rigid_end = {
        dy::forward_kinematics(model, &mut data, &x);
        data.end_pos
    };
    let K = model.stiffness().to_vec();
    let residual_of = |x: &DVector<f64>, data: &mut Data<f64>| -> DVector<f64> {
        let g = dy::gravity(model, data, x);
        DVector::from_fn(m, |j, _| K[j] * x[n + j] + g[n + j])
    };
    let mut iterations = 0;
    let mut r = residual_of(&x, &mut data);
    while iterations < 50 && r.amax() > 1e-12 * (1.0 + K.iter().fold(0.0f64, |a, &k| a.max(k))) {
        let mut J = DMatrix::zeros(m, m);
        for c in 0..m {
            let h = 1e-7 * (1.0 + x[n + c].abs());
            let mut xp = x.clone();
            xp[n + c] += h;
            let rp = residual_of(&xp, &mut data);
            J.set_column(c, &((rp - &r) / h));
        }
        let Some(step) = J.lu().solve(&r) else { break };
        for j in 0..m {
            x[n + j] -= step[j];
        }
        r = residual_of(&x, &mut data);
        iterations += 1;
    }
    dy::forward_kinematics(model, &mut data, &x);
    StaticDeflection {
        end_displacement: (data.end_pos - rigid_end).norm(),
        x,
        iterations,
        residual: if m == 0 { 0.0 } else { r.amax() },
    }
}

/// The operating point of a model at rest at the pose `q`: `x = [q; delta]` with the deflections
/// in static equilibrium ([`static_deflection`]), zero rates, and the torque that holds the pose
/// against gravity, `tau_q = g_q(x)`.
pub fn rest_at(model: &Model, q: &[f64]) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let st = static_deflection(model, q);
    let mut data = Data::<f64>::new(model);
    let g = dy::gravity(model, &mut data, &st.x);
    let tau = DVector::from_fn(model.n(), |i, _| g[i]);
    (st.x, DVector::zeros(model.nv()), tau)
}
