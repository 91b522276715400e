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
pub mod contact;
pub mod edit;
mod equilibrium;
pub mod error;
pub mod metrics;
pub mod plant;
pub mod reduced;
pub mod reference;
pub mod scenario;
pub mod sensors;
pub mod sweep;
pub mod trajectory;

pub use actuator::{Actuator, DcMotor, VoltageCurve};
pub use case::Case;
pub use equilibrium::static_equilibrium;
pub use error::SimError;
pub use flexarm_control::{ControllerSpec, Precision};
pub use metrics::RunMetrics;
pub use plant::{Integrator, Plant};
pub use reference::Reference;
pub use scenario::{InertiaError, Initial, ModelVariation, Payload, PlantChange, Scenario, build_controller};
pub use sensors::{Channel, SensorConfig};
pub use trajectory::{Path, Profile, Trajectory};

use flexarm_control::{Controller, Desired, JointDesired, Measurement};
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
pub fn run(model: &Model, scenario: &Scenario, controller: &mut dyn Controller) -> Result<Trace, SimError> {
    scenario.validate(model)?;
    run_validated(model, scenario, controller)
}

fn run_validated(model: &Model, scenario: &Scenario, controller: &mut dyn Controller) -> Result<Trace, SimError> {
    run_on(model, None, scenario, controller, &mut 0.0)
}

/// Runs the scenario's controller, built on `model`, on the finer `plant` (the same actuated
/// joints and end point, more fictitious joints): controllers on reduced models against plants
/// discretised finely. The controller measures each link's total bending ([`reduced::DeltaMap`]);
/// the reference is resolved on `model`; the scenario's `plant` variation applies to `plant`.
pub fn run_reduced(model: &Model, plant: &Model, scenario: &Scenario) -> Result<Trace, SimError> {
    scenario.validate(model)?;
    let mut controller = scenario::build_validated(model, scenario)?;
    run_on(model, Some(plant), scenario, controller.as_mut(), &mut 0.0)
}

/// The desired path of `scenario` as `controller` reads it: with the joint reference resolved at
/// load when the law reads it (or the path is a joint move), the task path alone otherwise.
pub(crate) fn reference_for(
    model: &Model,
    scenario: &Scenario,
    controller: &dyn Controller,
) -> Result<Reference, SimError> {
    let n_samples = scenario.samples();
    if controller.wants_joint_reference() || scenario.trajectory.is_joint_space() {
        Reference::resolve(model, &scenario.trajectory, scenario.T, n_samples, &scenario.seed(model))
    } else {
        Ok(Reference::task_only(model, &scenario.trajectory, scenario.T, n_samples))
    }
}

/// The closed loop; the wall-clock time of the controller's steps (s) is added to
/// `controller_seconds` (kept out of the trace, which is deterministic data).
fn run_on(
    model: &Model,
    plant_base: Option<&Model>,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    controller_seconds: &mut f64,
) -> Result<Trace, SimError> {
    let subs = substeps(scenario.T, scenario.h)?;
    let T = scenario.T;
    if (controller.period() - T).abs() > 1e-12 * T {
        return Err(SimError::PeriodMismatch {
            controller: controller.name().to_string(),
            controller_T: controller.period(),
            scenario_T: T,
        });
    }
    let (n, m_c, dim) = (model.n(), model.m(), model.task_space().dim());
    let delta_map = match plant_base {
        Some(p) => reduced::DeltaMap::link_sums(model, p)?,
        None => reduced::DeltaMap::identity(m_c),
    };
    let n_samples = scenario.samples();
    let reference = reference_for(model, scenario, controller)?;
    // The plant may differ from the nominal model (payload, inertia error); the reference is the nominal one's.
    let plant_model = scenario.plant.apply(plant_base.unwrap_or(model), "plant")?;
    // A plant change mid-run: the second plant is built here, and takes over the state at its sample.
    let (changed_model, change_k) = match &scenario.plant_change {
        Some(c) => (
            Some(c.plant.apply(plant_base.unwrap_or(model), "plant_change.plant")?),
            ((c.at / T).round().max(0.0) as usize).min(usize::MAX / 2),
        ),
        None => (None, usize::MAX),
    };
    let model = &plant_model;
    let (m, nv) = (model.m(), model.nv());
    // What the controller measures: the plant's q and each link's total bending.
    let mut x_meas = DVector::zeros(n + m_c);
    let mut v_meas = DVector::zeros(n + m_c);
    let mut plant = Plant::new(model);
    plant.environment = scenario.environment.clone();
    plant.integrator = scenario.integrator;
    let mut after = changed_model.as_ref().map(|cm| {
        let mut p = Plant::new(cm);
        p.environment = scenario.environment.clone();
        p.integrator = scenario.integrator;
        p
    });
    // The load beyond the wrist sensor: the plant's payload.
    let sensor_load = scenario.plant.payload.as_ref().map_or_else(contact::Load::default, |p| contact::Load {
        mass: p.mass,
        com: nalgebra::Vector3::new(p.com.0, p.com.1, p.com.2),
        inertia: nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(p.inertia.0, p.inertia.1, p.inertia.2)),
    });
    let mut w6 = [0.0; 6];
    let motors: &[actuator::DcMotor] = match &scenario.actuator {
        actuator::Actuator::Ideal => &[],
        actuator::Actuator::DcMotors(m) => m,
    };
    // A controller built elsewhere (not from the scenario's spec) is checked by its answers.
    let needs = flexarm_control::Needs {
        force_sensor: controller.needs_force_sensor(),
        environment: controller.needs_environment(),
        command: controller.command(),
        ..flexarm_control::Needs::default()
    };
    scenario.check_needs(&needs, controller.name())?;
    let voltage = needs.command == flexarm_control::Command::Voltage;
    let mut volts = DVector::zeros(n);
    let mut rng = sensors::Rng::new(scenario.sensors.seed);
    let mut y = Measurement::zeros(n, m_c, dim);
    if scenario.force_sensor.is_some() {
        y.wrench = DVector::zeros(6);
    }
    let (mut pd_prev, mut pd_now, mut pd_next) = (DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim));
    let mut joint = JointDesired::zeros(n);
    let has_joint = reference.has_joint();
    let load =
        |k: usize, pp: &mut DVector<f64>, p0: &mut DVector<f64>, pn: &mut DVector<f64>, j: &mut JointDesired<f64>| {
            pp.copy_from_slice(reference.pd(k as isize - 1));
            p0.copy_from_slice(reference.pd(k as isize));
            pn.copy_from_slice(reference.pd(k as isize + 1));
            reference.joint_at(k, j);
        };
    // Initial state.
    match &scenario.initial {
        Initial::Given { x, v } => {
            plant.x.copy_from_slice(x);
            plant.v.copy_from_slice(v);
        }
        Initial::StaticEquilibrium => {
            load(0, &mut pd_prev, &mut pd_now, &mut pd_next, &mut joint);
            let d = Desired { next: &pd_next, now: &pd_now, prev: &pd_prev, joint: has_joint.then_some(&joint) };
            let x0 = equilibrium::static_equilibrium_mapped(model, scenario, controller, &d, &delta_map)?;
            plant.x.copy_from(&x0);
            plant.v.fill(0.0);
        }
    }
    controller.reset();
    let mut trace = Trace {
        controller: controller.name().to_string(),
        plant: model.name().to_string(),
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
        wrench: Vec::with_capacity(if scenario.force_sensor.is_some() { n_samples * 6 } else { 0 }),
        contact_force: Vec::with_capacity(if scenario.environment.is_some() { n_samples * 3 } else { 0 }),
        volts: Vec::with_capacity(if motors.is_empty() { 0 } else { n_samples * n }),
        current: Vec::with_capacity(if motors.is_empty() { 0 } else { n_samples * n }),
        qd: Vec::with_capacity(if has_joint { n_samples * n } else { 0 }),
        saturated: 0,
        degraded: Vec::with_capacity(n_samples),
        estimator_reset: Vec::with_capacity(n_samples),
        diag_names: controller.diagnostic_names(),
        diag: Vec::new(),
        path_extent: reference.extent(metrics::task_position_dims(model.task_space())),
        trajectory_duration: scenario.trajectory.duration,
        divergence: None,
    };
    trace.diag.reserve(n_samples * trace.diag_names.len());
    let div = &scenario.divergence;
    let mut p_true = DVector::zeros(dim);
    let mut tau_buf = DVector::zeros(n);
    // The torque acting as the first sample is read: the arm at rest under its weight.
    {
        let mut data = flexarm_dynamics::Data::new(model);
        tau_buf.copy_from(&flexarm_dynamics::gravity(model, &mut data, &plant.x).rows(0, n));
    }
    for k in 0..n_samples {
        let t = k as f64 * T;
        if k == change_k
            && let Some(p) = after.as_mut()
        {
            // The state carries over; from now on the changed plant integrates.
            p.x.copy_from(&plant.x);
            p.v.copy_from(&plant.v);
            p.current.copy_from(&plant.current);
            std::mem::swap(&mut plant, p);
        }
        load(k, &mut pd_prev, &mut pd_now, &mut pd_next, &mut joint);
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
        x_meas.rows_mut(0, n).copy_from(&plant.x.rows(0, n));
        v_meas.rows_mut(0, n).copy_from(&plant.v.rows(0, n));
        delta_map.reduce(&plant.x.as_slice()[n..], &mut x_meas.as_mut_slice()[n..]);
        delta_map.reduce(&plant.v.as_slice()[n..], &mut v_meas.as_mut_slice()[n..]);
        sensors::measure(&scenario.sensors, &mut rng, n, &x_meas, &v_meas, &p_true, &mut y);
        if let Some(fs) = &scenario.force_sensor {
            // Under the torque still applied (the last period's).
            plant.wrench(&tau_buf, &sensor_load, &mut w6);
            for (j, w) in w6.iter_mut().enumerate() {
                let std = if j < 3 { fs.force_noise_std } else { fs.moment_noise_std };
                if std > 0.0 {
                    *w += std * rng.normal();
                }
            }
            y.wrench.copy_from_slice(&w6);
            trace.wrench.extend_from_slice(&w6);
        }
        if scenario.environment.is_some() {
            let f = plant.contact_force();
            trace.contact_force.extend_from_slice(f.as_slice());
        }
        let d = Desired { next: &pd_next, now: &pd_now, prev: &pd_prev, joint: has_joint.then_some(&joint) };
        let started = std::time::Instant::now();
        tau_buf.copy_from(controller.step(k, &y, &d));
        *controller_seconds += started.elapsed().as_secs_f64();
        let report = controller.report();
        let finite = tau_buf.iter().all(|v| v.is_finite());
        if finite && !scenario.torque_limits.is_empty() {
            let mut cut = false;
            for (tau, &limit) in tau_buf.iter_mut().zip(&scenario.torque_limits) {
                if tau.abs() > limit {
                    *tau = tau.signum() * limit;
                    cut = true;
                }
            }
            trace.saturated += usize::from(cut);
        }
        trace.t.push(t);
        trace.x.extend_from_slice(plant.x.as_slice());
        trace.v.extend_from_slice(plant.v.as_slice());
        trace.p.extend_from_slice(p_true.as_slice());
        trace.p_meas.extend_from_slice(y.p.as_slice());
        trace.pd.extend_from_slice(pd_now.as_slice());
        trace.tau.extend_from_slice(tau_buf.as_slice());
        if !motors.is_empty() && finite {
            // The drive converts a torque command to voltages at the measured rates (Fu §5.3.6);
            // a voltage command goes through the drive's curve and supply limit.
            for (j, mo) in motors.iter().enumerate() {
                volts[j] = if voltage { mo.applied(tau_buf[j]) } else { mo.voltage(tau_buf[j], y.qdot[j]) };
            }
            if k == 0 {
                // At rest in equilibrium: the armature carries the current of the first voltage.
                for (j, mo) in motors.iter().enumerate() {
                    plant.current[j] = mo.static_current(volts[j], plant.v[j]);
                }
            }
            if voltage {
                // The trace's torque of a voltage servo: the motors' joint torque as the period starts.
                let i = trace.tau.len() - n;
                for (j, mo) in motors.iter().enumerate() {
                    let a = if mo.L_a > 0.0 { plant.current[j] } else { mo.static_current(volts[j], plant.v[j]) };
                    trace.tau[i + j] = mo.joint_torque(a);
                }
            }
            trace.volts.extend_from_slice(volts.as_slice());
            trace.current.extend_from_slice(plant.current.as_slice());
        }
        if has_joint {
            trace.qd.extend_from_slice(joint.now.as_slice());
        }
        trace.degraded.push(report.degraded);
        trace.estimator_reset.push(report.estimator_reset);
        trace.diag.extend_from_slice(controller.diagnostics());
        if !finite {
            trace.divergence = Some(Divergence { t, k, what: "controller returned a non-finite torque".into() });
            break;
        }
        if motors.is_empty() {
            plant.hold(&tau_buf, scenario.h, subs);
        } else {
            plant.hold_voltage(motors, &volts, scenario.h, subs);
        }
    }
    Ok(trace)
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

/// Builds the scenario's controller and runs it on `model` (the scenario is validated once).
pub fn run_scenario(model: &Model, scenario: &Scenario) -> Result<Trace, SimError> {
    if let Some(file) = &scenario.plant_model {
        return Err(SimError::BadField {
            field: "plant_model".into(),
            reason: format!(
                "the scenario runs on the plant `{file}`: load it with Scenario::load_with_plant and run with run_reduced (or run_scenario_with)"
            ),
        });
    }
    scenario.validate(model)?;
    let mut controller = scenario::build_validated(model, scenario)?;
    run_validated(model, scenario, controller.as_mut())
}
