//! Sampled-data simulation of a flexible manipulator under a controller (Bodur & Sezer 1993, §5).
//!
//! The plant is the full model (2.1)+(2.2) integrated by classical RK4 at step `h`; the
//! controller runs every `T = k h` and its torque is held over the period (zero-order hold).
//! [`run`] returns a [`Trace`] as data; divergence (a non-finite state, or `|delta|`, `|p|`
//! beyond their bounds) stops the run and is reported in the trace, never as NaN-filled output.
//!
//! Scenarios are RON files ([`Scenario`]); the paper's cases are in `models/scenarios/`.

#![allow(non_snake_case)]

mod equilibrium;
pub mod plant;
pub mod scenario;
pub mod sensors;
pub mod trajectory;

pub use equilibrium::static_equilibrium;
pub use plant::Plant;
pub use scenario::{ControllerSpec, Initial, Precision, Scenario, SimError, build_controller};
pub use sensors::{Channel, SensorConfig};
pub use trajectory::{Path, Profile, Trajectory};

use flexarm_control::{Controller, Desired, Measurement};
use flexarm_model::Model;
use nalgebra::DVector;

/// Why and when a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Simulated time of detection (s).
    pub t: f64,
    /// Sample index.
    pub k: usize,
    /// What exceeded its bound.
    pub what: String,
}

/// The recorded run: one row per sample `t_k = k T`, in flat row-major buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Number of actual joints.
    pub n: usize,
    /// Number of fictitious joints.
    pub m: usize,
    /// Task dimension.
    pub dim: usize,
    /// Sampling period (s).
    pub T: f64,
    /// Times (s).
    pub t: Vec<f64>,
    /// True `[q; delta]` (n+m per row).
    pub x: Vec<f64>,
    /// True rates (n+m per row).
    pub v: Vec<f64>,
    /// True end point `p` (dim per row).
    pub p: Vec<f64>,
    /// Measured end point (dim per row).
    pub p_meas: Vec<f64>,
    /// Desired end point `p^d_k` (dim per row).
    pub pd: Vec<f64>,
    /// Torque applied over `[t_k, t_(k+1))` (n per row).
    pub tau: Vec<f64>,
    /// Controller reported a degraded step.
    pub degraded: Vec<bool>,
    /// Estimator covariance reset this step.
    pub estimator_reset: Vec<bool>,
    /// Names of the controller's diagnostics.
    pub diag_names: Vec<String>,
    /// Controller diagnostics (diag_names.len() per row).
    pub diag: Vec<f64>,
    /// Length of the trajectory (s): samples after it are the "after" window.
    pub trajectory_duration: f64,
    /// Set when the run stopped early.
    pub divergence: Option<Divergence>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Tracking error `e_k = p^d_k - p_k`, component `i`, at sample `k`.
    pub fn error(&self, k: usize, i: usize) -> f64 {
        self.pd[k * self.dim + i] - self.p[k * self.dim + i]
    }
    /// Deflection `delta_j` at sample `k`.
    pub fn delta(&self, k: usize, j: usize) -> f64 {
        self.x[k * (self.n + self.m) + self.n + j]
    }
    /// Joint coordinate `i` (eq. 2.1 order) at sample `k`.
    pub fn coord(&self, k: usize, i: usize) -> f64 {
        self.x[k * (self.n + self.m) + i]
    }
}

/// Samples per period: `T / h`, which must be a whole number.
pub fn substeps(T: f64, h: f64) -> Result<usize, SimError> {
    if !(T > 0.0 && h > 0.0 && T.is_finite() && h.is_finite()) {
        return Err(SimError::BadTiming { T, h, reason: "T and h must be positive".into() });
    }
    let r = T / h;
    let k = r.round();
    if k < 1.0 || (r - k).abs() > 1e-9 * r {
        return Err(SimError::BadTiming { T, h, reason: format!("T / h = {r} is not a whole number") });
    }
    Ok(k as usize)
}

/// Runs a scenario's closed loop with `controller` on `model`. Setup errors are `Err`;
/// divergence is reported in the trace.
pub fn run(model: &Model, scenario: &Scenario, controller: &mut dyn Controller) -> Result<Trace, SimError> {
    scenario.validate(model)?;
    let subs = substeps(scenario.T, scenario.h)?;
    let (n, m, nv, dim) = (model.n(), model.m(), model.nv(), model.task_space().dim());
    let T = scenario.T;
    let total = scenario.trajectory.duration + scenario.hold_after;
    let n_samples = (total / T).round() as usize + 1;
    let mut plant = Plant::new(model);
    let mut rng = sensors::Rng::new(scenario.sensors.seed);
    let mut y = Measurement::zeros(n, m, dim);
    let pd_at = |k: isize, out: &mut DVector<f64>| scenario.trajectory.at(k as f64 * T, out.as_mut_slice());
    let (mut pd_prev, mut pd_now, mut pd_next) = (DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim));
    // Initial state.
    match &scenario.initial {
        Initial::Given { x, v } => {
            plant.x.copy_from_slice(x);
            plant.v.copy_from_slice(v);
        }
        Initial::StaticEquilibrium => {
            pd_at(-1, &mut pd_prev);
            pd_at(0, &mut pd_now);
            pd_at(1, &mut pd_next);
            let x0 = static_equilibrium(model, scenario, controller, &pd_prev, &pd_now, &pd_next)?;
            plant.x.copy_from(&x0);
            plant.v.fill(0.0);
        }
    }
    controller.reset();
    let mut trace = Trace {
        n,
        m,
        dim,
        T,
        t: Vec::with_capacity(n_samples),
        x: Vec::with_capacity(n_samples * nv),
        v: Vec::with_capacity(n_samples * nv),
        p: Vec::with_capacity(n_samples * dim),
        p_meas: Vec::with_capacity(n_samples * dim),
        pd: Vec::with_capacity(n_samples * dim),
        tau: Vec::with_capacity(n_samples * n),
        degraded: Vec::with_capacity(n_samples),
        estimator_reset: Vec::with_capacity(n_samples),
        diag_names: controller.diagnostic_names(),
        diag: Vec::new(),
        trajectory_duration: scenario.trajectory.duration,
        divergence: None,
    };
    trace.diag.reserve(n_samples * trace.diag_names.len());
    let div = &scenario.divergence;
    let mut p_true = DVector::zeros(dim);
    let mut tau_buf = DVector::zeros(n);
    for k in 0..n_samples {
        let t = k as f64 * T;
        pd_at(k as isize - 1, &mut pd_prev);
        pd_at(k as isize, &mut pd_now);
        pd_at(k as isize + 1, &mut pd_next);
        p_true.copy_from(plant.end_point());
        // Divergence check on the state the controller is about to see.
        let bad = if plant.x.iter().chain(plant.v.iter()).any(|v| !v.is_finite()) {
            Some("non-finite state".to_string())
        } else if let Some(j) = (0..m).find(|&j| plant.x[n + j].abs() > div.max_abs_delta) {
            Some(format!("delta_{} = {:.3} rad, beyond +-{} rad", j + 1, plant.x[n + j], div.max_abs_delta))
        } else if p_true.iter().any(|v| !v.is_finite() || v.abs() > div.max_abs_p) {
            Some(format!("an end-point coordinate beyond +-{} m", div.max_abs_p))
        } else {
            None
        };
        if let Some(what) = bad {
            trace.divergence = Some(Divergence { t, k, what });
            break;
        }
        sensors::measure(&scenario.sensors, &mut rng, n, &plant.x, &p_true, &mut y);
        tau_buf.copy_from(controller.step(k, &y, &Desired { next: &pd_next, now: &pd_now, prev: &pd_prev }));
        let report = controller.report();
        trace.t.push(t);
        trace.x.extend_from_slice(plant.x.as_slice());
        trace.v.extend_from_slice(plant.v.as_slice());
        trace.p.extend_from_slice(p_true.as_slice());
        trace.p_meas.extend_from_slice(y.p.as_slice());
        trace.pd.extend_from_slice(pd_now.as_slice());
        trace.tau.extend_from_slice(tau_buf.as_slice());
        trace.degraded.push(report.degraded);
        trace.estimator_reset.push(report.estimator_reset);
        trace.diag.extend_from_slice(controller.diagnostics());
        if tau_buf.iter().any(|v| !v.is_finite()) {
            trace.divergence = Some(Divergence { t, k, what: "controller returned a non-finite torque".into() });
            break;
        }
        plant.hold(&tau_buf, scenario.h, subs);
    }
    Ok(trace)
}

/// Loads the scenario's model and controller and runs it.
pub fn run_scenario(model: &Model, scenario: &Scenario) -> Result<Trace, SimError> {
    let mut controller = build_controller(model, scenario)?;
    run(model, scenario, controller.as_mut())
}
