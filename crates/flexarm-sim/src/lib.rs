#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! Sampled-data simulation of a flexible manipulator under a controller (Bodur & Sezer 1993, §5).
//!
//! The plant is the full model (2.1)+(2.2) integrated by classical RK4 at step `h`; the
//! controller runs every `T = k h` and its torque is held over the period (zero-order hold).
//! [`run`] returns a [`Trace`] as data; divergence (a non-finite state, or `|delta|`, `|p|`
//! beyond their bounds) stops the run and is reported in the trace, never as NaN-filled output.
//!
//! Scenarios are RON files ([`Scenario`]); the paper's cases are in `models/scenarios/`.

#![allow(non_snake_case)]

pub mod actuator;
pub mod case;
mod closed_loop;
pub use closed_loop::Stepper;
pub mod contact;
pub mod deploy;
pub mod edit;
mod equilibrium;
pub mod error;
pub mod metrics;
pub mod observer;
pub mod plant;
pub mod reduced;
pub mod reference;
pub mod scenario;
pub mod sensors;
pub mod step_check;
pub mod sweep;
pub mod trajectory;

pub use actuator::{Actuator, DcMotor, VoltageCurve};
pub use case::Case;
pub use deploy::Deployed;
pub use equilibrium::static_equilibrium;
pub use error::SimError;
pub use flexarm_control::{ControllerSpec, Precision};
pub use metrics::RunMetrics;
pub use plant::{Integrator, Plant};
pub use reference::Reference;
pub use scenario::{InertiaError, Initial, ModelVariation, Payload, PlantChange, Scenario, build_controller};
pub use sensors::{Channel, SensorConfig};
pub use trajectory::{Path, Profile, Trajectory};

use closed_loop::run_on;
use flexarm_control::Controller;
use flexarm_model::Model;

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
    /// The controller's name ([`Controller::name`]).
    pub controller: String,
    /// The plant model's name.
    pub plant: String,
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
    /// Torque over `[t_k, t_(k+1))` (n per row): the command after the torque limits; with ideal
    /// actuators the torque applied, with dc motors the torque asked of them (applied: `K_a i / n`);
    /// for a voltage-commanding servo, the motors' joint torque `K_a i / n` as the period starts.
    pub tau: Vec<f64>,
    /// With a wrist force sensor: its reading `[F; M]` in hand axes at `t_k` (6 per row), else empty.
    pub wrench: Vec<f64>,
    /// With an environment: the contact force on the end point at `t_k` (3 per row, base axes), else empty.
    pub contact_force: Vec<f64>,
    /// Dc motors only: the voltage held over `[t_k, t_(k+1))` (n per row), else empty.
    pub volts: Vec<f64>,
    /// Dc motors only: the armature currents at `t_k` (n per row), else empty.
    pub current: Vec<f64>,
    /// Joint reference `q^d_k` (n per row), empty when the run has none.
    pub qd: Vec<f64>,
    /// Samples at which a torque limit cut the command.
    pub saturated: usize,
    /// Controller reported a degraded step.
    pub degraded: Vec<bool>,
    /// Estimator covariance reset this step.
    pub estimator_reset: Vec<bool>,
    /// Names of the controller's diagnostics.
    pub diag_names: Vec<String>,
    /// Controller diagnostics (diag_names.len() per row).
    pub diag: Vec<f64>,
    /// Largest distance of the desired position (the first two task coordinates for planar tasks,
    /// three otherwise) from its start, over the whole reference (m).
    pub path_extent: f64,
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
    /// Records the joint reference `q^d_k` of `reference` (resolved for this run's scenario) for the
    /// joint-error metric of a run whose controller did not ask for it. False if it has none.
    pub fn attach_joint_reference(&mut self, reference: &Reference) -> bool {
        if !reference.has_joint() {
            return false;
        }
        self.qd = (0..self.len()).flat_map(|k| reference.q(k as isize).to_vec()).collect();
        true
    }
    /// Joint tracking error `q^d_k - q_k` of joint `i`, if the run has a joint reference.
    pub fn joint_error(&self, k: usize, i: usize) -> Option<f64> {
        if self.qd.is_empty() { None } else { Some(self.qd[k * self.n + i] - self.coord(k, i)) }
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

/// Runs a scenario's closed loop with `controller` on `model`. Setup errors are `Err` (among them
/// a controller designed for another sampling period); divergence is reported in the trace.
///
/// This is the entry for a controller built by hand (a law wrapped in
/// [`flexarm_control::Built`]); a scenario's own controller runs through [`Case`].
pub fn run(model: &Model, scenario: &Scenario, controller: &mut dyn Controller) -> Result<Trace, SimError> {
    scenario.validate(model)?;
    run_on(model, None, scenario, controller, &mut 0.0)
}

/// Runs the scenario's controller, built on `model`, on the finer `plant` (the same actuated
/// joints and end point, more fictitious joints): controllers on reduced models against plants
/// discretised finely. The controller measures each link's total bending ([`reduced::DeltaMap`]);
/// the reference is resolved on `model`; the scenario's `plant` variation applies to `plant`.
///
/// A convenience for a scenario built in memory: [`Case::new`] with the plant, then [`Case::run`].
pub fn run_reduced(model: &Model, plant: &Model, scenario: &Scenario) -> Result<Trace, SimError> {
    Case::new(scenario.clone(), model.clone(), Some(plant.clone()))?.run()
}

/// [`run_scenario`] on `plant` when given ([`run_reduced`]), else on `model`: what
/// [`Scenario::load_with_plant`] returns.
pub fn run_scenario_with(model: &Model, plant: Option<&Model>, scenario: &Scenario) -> Result<Trace, SimError> {
    match plant {
        Some(p) => run_reduced(model, p, scenario),
        None => {
            let mut sc = scenario.clone();
            sc.plant_model = None;
            run_scenario(model, &sc)
        }
    }
}

/// Builds the scenario's controller and runs it on `model` (the scenario is validated once): a
/// convenience for a scenario built in memory, [`Case::new`] then [`Case::run`].
pub fn run_scenario(model: &Model, scenario: &Scenario) -> Result<Trace, SimError> {
    if let Some(file) = &scenario.plant_model {
        return Err(SimError::BadField {
            field: "plant_model".into(),
            reason: format!(
                "the scenario runs on the plant `{file}`: load it with Scenario::load_with_plant and run with run_reduced (or run_scenario_with)"
            ),
        });
    }
    Case::new(scenario.clone(), model.clone(), None)?.run()
}
