//! RK4's step against the plant: the largest `h` for which the classical Runge-Kutta step is
//! stable on every stable or neutral mode of the plant linearised at the start of the run
//! (`flexarm_dynamics::linear::linearise`, exact), and the load-time refusal of a scenario whose
//! `h` is above it (an unstable step would make the errors grow by orders of magnitude without
//! tripping a divergence bound; `cargo xtask reproduce` shows it on the eight-segment tube PUMA at
//! twice its step).
//!
//! RK4 on `x' = lambda x` multiplies by `R(h lambda) = 1 + z + z^2/2 + z^3/6 + z^4/24`; the step is
//! stable for the mode when `|R(h lambda)| <= 1`. Modes the plant itself grows on (`Re lambda > 0`:
//! the arm held up against gravity) are left out. The bound of each mode is found by bisection on
//! `h`; the scenario's is the smallest. `ImplicitSprings` integrates the springs implicitly and is
//! not checked (its explicit part, inertia and gravity, is slow); `allow_unstable_step: true` in
//! the scenario skips the check.

use crate::{Scenario, SimError};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use nalgebra::{Complex, DVector};

/// `|R(z)|` of the classical RK4 step.
fn rk4_gain(z: Complex<f64>) -> f64 {
    let one = Complex::new(1.0, 0.0);
    (one + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0).norm()
}

/// The largest RK4 step (s) stable on the modes of `model` linearised at `x` at rest (the
/// actuators holding it against gravity), and the fastest mode's `|lambda|` (rad/s). Infinite
/// for a model with no stable mode.
pub fn rk4_stable_step(model: &Model, x: &DVector<f64>) -> (f64, f64) {
    let nv = model.nv();
    let mut data = Data::<f64>::new(model);
    let tau = dy::gravity(model, &mut data, x).rows(0, model.n()).into_owned();
    let lin = dy::linear::linearise(model, x, &DVector::zeros(nv), &tau);
    let ev = lin.A.complex_eigenvalues();
    let (mut h_max, mut fastest) = (f64::INFINITY, 0.0f64);
    for l in ev.iter() {
        let r = l.norm();
        if r == 0.0 || !r.is_finite() || l.re > 1e-6 * r {
            continue;
        }
        // A neutral mode (an undamped spring) is taken on the imaginary axis.
        let l = Complex::new(l.re.min(0.0), l.im);
        fastest = fastest.max(r);
        let stable = |h: f64| rk4_gain(l * h) <= 1.0 + 1e-12;
        // |R| <= 1 holds from 0 up to the bound (RK4's region is connected to the origin along
        // any ray into the left half plane); bracket it in (0, 3/|lambda|] and bisect.
        let (mut lo, mut hi) = (0.0, 3.0 / r);
        if stable(hi) {
            h_max = h_max.min(hi);
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        h_max = h_max.min(lo);
    }
    (h_max, fastest)
}

/// The state the check linearises at: the `Given` start, or the IK seed with no deflection.
fn start_state(sc: &Scenario, model: &Model) -> DVector<f64> {
    match &sc.initial {
        crate::Initial::Given { x, .. } if x.len() == model.nv() => DVector::from_column_slice(x),
        _ => {
            let mut x = DVector::zeros(model.nv());
            let seed = sc.seed(model);
            for (i, v) in seed.iter().enumerate().take(model.n()) {
                x[i] = *v;
            }
            x
        }
    }
}

/// Refuses an RK4 step above the plant's stable bound, naming `h` and the largest stable value
/// (see the module docs); `plant` is the model the run integrates.
pub fn check(sc: &Scenario, plant: &Model) -> Result<(), SimError> {
    if sc.allow_unstable_step || sc.integrator != crate::Integrator::Rk4 {
        return Ok(());
    }
    let (h_max, fastest) = rk4_stable_step(plant, &start_state(sc, plant));
    if sc.h > h_max {
        return Err(SimError::BadField {
            field: "h".into(),
            reason: format!(
                "{} s is above RK4's stable step for this plant, {h_max:.3e} s (its fastest mode at the start, |lambda| = {fastest:.4e} rad/s): a smaller h (T / h whole), `integrator: ImplicitSprings`, or `allow_unstable_step: true` to run it anyway",
                sc.h
            ),
        });
    }
    Ok(())
}
