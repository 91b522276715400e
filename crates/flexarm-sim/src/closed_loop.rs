//! The closed loop of a run, in named phases: the checks before it starts ([`check_run`]), the
//! plants ([`Plants`]), the initial state ([`initial_state`]), the empty trace ([`start_trace`]),
//! and per sample the divergence check ([`diverged`]), the sensors ([`Sensing::read`]), the
//! controller's step, the torque limits ([`saturate`]), the record, the drive ([`drive`]) and the
//! plant's hold.

use crate::{Divergence, Initial, Reference, Scenario, SimError, Trace};
use crate::{actuator, contact, equilibrium, metrics, plant::Plant, reduced, sensors, substeps};
use flexarm_control::{Command, Controller, Desired, JointDesired, Measurement, Needs, StepReport};
use flexarm_model::Model;
use nalgebra::DVector;

/// The closed loop; the wall-clock time of the controller's steps (s) is added to
/// `controller_seconds` (kept out of the trace, which is deterministic data).
pub(crate) fn run_on(
    model: &Model,
    plant_base: Option<&Model>,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    controller_seconds: &mut f64,
) -> Result<Trace, SimError> {
    let mut st = Stepper::start(model, plant_base, scenario, controller)?;
    // The scenario's observer goes in front of the law, after the start (the static equilibrium is
    // the law's own, under ideal measurements); the trace names its estimate among the diagnostics.
    let mut observed;
    let controller: &mut dyn Controller = match crate::observer::for_scenario(model, scenario)? {
        Some(obs) => {
            observed = crate::observer::Observed::new(
                controller,
                obs,
                &scenario.torque_limits,
                scenario.force_sensor.is_some(),
            );
            let trace = st.trace_mut();
            trace.diag_names = flexarm_control::Law::diagnostic_names(&observed);
            trace.diag.reserve(scenario.samples() * trace.diag_names.len());
            &mut observed
        }
        None => controller,
    };
    let n_samples = scenario.samples();
    let mut tau = DVector::zeros(model.n());
    while st.k < n_samples {
        if !st.observe() {
            break;
        }
        let d = st.desired.view(st.reference.has_joint());
        let started = std::time::Instant::now();
        tau.copy_from(controller.step(st.k, &st.io.y, &d));
        *controller_seconds += started.elapsed().as_secs_f64();
        if !st.apply(&tau, controller.report(), controller.diagnostics()) {
            break;
        }
    }
    Ok(st.trace)
}

/// The scenario's plant with its sensors, actuator stage, torque limits and divergence checks, a
/// sample at a time: [`Stepper::observe`] measures sample `k`, [`Stepper::apply`] applies a
/// torque over the period and records the sample. `run_on` (behind [`run`](crate::run)) is this with the controller between;
/// a user's own loop (Python's `flexarm.Plant`) steps it with its own torques, and gets the same
/// run bitwise for the same torques.
pub struct Stepper {
    scenario: Scenario,
    subs: usize,
    n: usize,
    delta_map: reduced::DeltaMap,
    reference: Reference,
    plants: Plants,
    motors: Vec<actuator::DcMotor>,
    voltage: bool,
    io: Sensing,
    volts: DVector<f64>,
    desired: DesiredWindow,
    p_true: DVector<f64>,
    /// The torque acting: the last one applied (at the start the arm's weight, held at rest).
    tau: DVector<f64>,
    k: usize,
    trace: Trace,
}

impl Stepper {
    /// The loop of `scenario` on `plant_base` (or `model`), ready to measure sample 0: the checks of
    /// a run, the plants, the initial state (a static equilibrium is found under `controller`'s
    /// first torque, as in a run), `controller` reset, an empty trace.
    pub(crate) fn start(
        model: &Model,
        plant_base: Option<&Model>,
        scenario: &Scenario,
        controller: &mut dyn Controller,
    ) -> Result<Stepper, SimError> {
        let subs = substeps(scenario.T, scenario.h)?;
        let needs = check_run(scenario, controller)?;
        let (n, m_c, dim) = (model.n(), model.m(), model.task_space().dim());
        let delta_map = reduced::DeltaMap::for_scenario(model, plant_base, &scenario.sensors)?;
        let reference = reference_for(model, scenario, controller)?;
        let mut plants = Plants::new(model, plant_base, scenario)?;
        let motors: Vec<actuator::DcMotor> = match &scenario.actuator {
            actuator::Actuator::Ideal => Vec::new(),
            actuator::Actuator::DcMotors(m) => m.clone(),
        };
        let voltage = needs.command == Command::Voltage;
        let io = Sensing::new(scenario, n, m_c, dim);
        let mut desired = DesiredWindow::new(n, dim);
        initial_state(&plants.model, scenario, controller, &reference, &delta_map, &mut desired, &mut plants.plant)?;
        controller.reset();
        let trace = start_trace(&plants.model, scenario, controller, &reference, !motors.is_empty());
        let mut tau = DVector::zeros(n);
        // The torque acting as the first sample is read: the arm at rest under its weight.
        {
            let mut data = flexarm_dynamics::Data::new(&plants.model);
            tau.copy_from(&flexarm_dynamics::gravity(&plants.model, &mut data, &plants.plant.x).rows(0, n));
        }
        Ok(Stepper {
            scenario: scenario.clone(),
            subs,
            n,
            delta_map,
            reference,
            plants,
            motors,
            voltage,
            io,
            volts: DVector::zeros(n),
            desired,
            p_true: DVector::zeros(dim),
            tau,
            k: 0,
            trace,
        })
    }

    /// Measures sample `k` (the plant change, the reference window, the divergence check, the
    /// sensors); false when the state has diverged (recorded in the trace: the run ends).
    pub fn observe(&mut self) -> bool {
        let (k, n) = (self.k, self.n);
        let t = k as f64 * self.scenario.T;
        self.plants.switch_at(k);
        let plant = &mut self.plants.plant;
        self.desired.load(&self.reference, k);
        self.p_true.copy_from(plant.end_point());
        // Divergence check on the state the controller is about to see.
        let m = self.plants.model.m();
        if let Some(what) = diverged(plant, &self.p_true, n, m, &self.scenario.divergence) {
            self.trace.divergence = Some(Divergence { t, k, what });
            return false;
        }
        self.io.read(k, &self.scenario, plant, &self.delta_map, &self.p_true, &self.tau, n, &mut self.trace);
        true
    }

    /// Applies the command `tau` over the period from sample `k` (the torque limits, the drive, the
    /// plant's hold), records the sample with the controller's `report` and `diagnostics`, and
    /// moves to `k + 1`; false for a non-finite command (recorded as divergence: the run ends).
    pub fn apply(&mut self, tau: &DVector<f64>, report: StepReport, diagnostics: &[f64]) -> bool {
        let k = self.k;
        let t = k as f64 * self.scenario.T;
        self.tau.copy_from(tau);
        let trace = &mut self.trace;
        let finite = self.tau.iter().all(|v| v.is_finite());
        if finite && saturate(&mut self.tau, &self.scenario.torque_limits) {
            trace.saturated += 1;
        }
        let plant = &mut self.plants.plant;
        trace.t.push(t);
        trace.x.extend_from_slice(plant.x.as_slice());
        trace.v.extend_from_slice(plant.v.as_slice());
        trace.p.extend_from_slice(self.p_true.as_slice());
        trace.p_meas.extend_from_slice(self.io.y.p.as_slice());
        trace.pd.extend_from_slice(self.desired.now.as_slice());
        trace.tau.extend_from_slice(self.tau.as_slice());
        if !self.motors.is_empty() && finite {
            drive(&self.motors, self.voltage, k, &self.tau, &self.io.y.qdot, plant, &mut self.volts, trace);
        }
        if self.reference.has_joint() {
            trace.qd.extend_from_slice(self.desired.joint.now.as_slice());
        }
        trace.degraded.push(report.degraded);
        trace.estimator_reset.push(report.estimator_reset);
        trace.diag.extend_from_slice(diagnostics);
        if !finite {
            trace.divergence = Some(Divergence { t, k, what: "controller returned a non-finite torque".into() });
            return false;
        }
        if self.motors.is_empty() {
            plant.hold(&self.tau, self.scenario.h, self.subs);
        } else {
            plant.hold_voltage(&self.motors, &self.volts, self.scenario.h, self.subs);
        }
        self.k += 1;
        true
    }

    /// The sample the next [`Stepper::observe`] measures.
    pub fn k(&self) -> usize {
        self.k
    }
    /// The measurement of the last [`Stepper::observe`].
    pub fn measurement(&self) -> &Measurement<f64> {
        &self.io.y
    }
    /// The reference window of the last [`Stepper::observe`] (with the joint part when the run
    /// resolved one).
    pub fn desired(&self) -> Desired<'_, f64> {
        self.desired.view(self.reference.has_joint())
    }
    /// The plant: its state `x`, `v` (and the armature currents).
    pub fn plant(&self) -> &Plant {
        &self.plants.plant
    }
    /// The trace so far.
    pub fn trace(&self) -> &Trace {
        &self.trace
    }
    /// The trace so far, mutably: a user's own loop renames its `controller` and drops the
    /// diagnostics' names it does not record.
    pub fn trace_mut(&mut self) -> &mut Trace {
        &mut self.trace
    }
    /// The samples of the scenario's run.
    pub fn samples(&self) -> usize {
        self.scenario.samples()
    }
}

/// Before the loop: the controller's period is the scenario's, and a controller built elsewhere
/// (not from the scenario's spec) has what it reads, checked by its answers.
fn check_run(scenario: &Scenario, controller: &dyn Controller) -> Result<Needs, SimError> {
    let T = scenario.T;
    if (controller.period() - T).abs() > 1e-12 * T {
        return Err(SimError::PeriodMismatch {
            controller: controller.name().to_string(),
            controller_T: controller.period(),
            scenario_T: T,
        });
    }
    let needs = Needs {
        force_sensor: controller.needs_force_sensor(),
        environment: controller.needs_environment(),
        command: controller.command(),
        ..Needs::default()
    };
    scenario.check_needs(&needs, controller.name())?;
    Ok(needs)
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

/// The plant, and the plant that takes over its state at `change_k` (a plant change mid-run).
struct Plants {
    /// The model the plant integrates (the nominal or finer model, with the scenario's variation).
    model: Model,
    plant: Plant,
    after: Option<Plant>,
    change_k: usize,
}

impl Plants {
    fn new(model: &Model, plant_base: Option<&Model>, scenario: &Scenario) -> Result<Plants, SimError> {
        // The plant may differ from the nominal model (payload, inertia error); the reference is the nominal one's.
        let plant_model = scenario.plant.apply(plant_base.unwrap_or(model), "plant")?;
        // A plant change mid-run: the second plant is built here, and takes over the state at its sample.
        let (changed_model, change_k) = match &scenario.plant_change {
            Some(c) => (
                Some(c.plant.apply(plant_base.unwrap_or(model), "plant_change.plant")?),
                ((c.at / scenario.T).round().max(0.0) as usize).min(usize::MAX / 2),
            ),
            None => (None, usize::MAX),
        };
        let build = |m: &Model| {
            let mut p = Plant::new(m);
            p.environment = scenario.environment.clone();
            p.integrator = scenario.integrator;
            p
        };
        let plant = build(&plant_model);
        let after = changed_model.as_ref().map(build);
        Ok(Plants { model: plant_model, plant, after, change_k })
    }

    /// At the change's sample the state carries over; from then on the changed plant integrates.
    fn switch_at(&mut self, k: usize) {
        if k == self.change_k
            && let Some(p) = self.after.as_mut()
        {
            p.x.copy_from(&self.plant.x);
            p.v.copy_from(&self.plant.v);
            p.current.copy_from(&self.plant.current);
            std::mem::swap(&mut self.plant, p);
        }
    }
}

/// The reference window the controller reads at sample `k`: `p^d_(k-1)`, `p^d_k`, `p^d_(k+1)`
/// and the joint reference.
struct DesiredWindow {
    prev: DVector<f64>,
    now: DVector<f64>,
    next: DVector<f64>,
    joint: JointDesired<f64>,
}

impl DesiredWindow {
    fn new(n: usize, dim: usize) -> DesiredWindow {
        DesiredWindow {
            prev: DVector::zeros(dim),
            now: DVector::zeros(dim),
            next: DVector::zeros(dim),
            joint: JointDesired::zeros(n),
        }
    }
    fn load(&mut self, reference: &Reference, k: usize) {
        self.prev.copy_from_slice(reference.pd(k as isize - 1));
        self.now.copy_from_slice(reference.pd(k as isize));
        self.next.copy_from_slice(reference.pd(k as isize + 1));
        reference.joint_at(k, &mut self.joint);
    }
    fn view(&self, has_joint: bool) -> Desired<'_, f64> {
        Desired { next: &self.next, now: &self.now, prev: &self.prev, joint: has_joint.then_some(&self.joint) }
    }
}

/// The initial state: given, or the static equilibrium under the controller's first command.
fn initial_state(
    model: &Model,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    reference: &Reference,
    delta_map: &reduced::DeltaMap,
    desired: &mut DesiredWindow,
    plant: &mut Plant,
) -> Result<(), SimError> {
    match &scenario.initial {
        Initial::Given { x, v } => {
            plant.x.copy_from_slice(x);
            plant.v.copy_from_slice(v);
        }
        Initial::StaticEquilibrium => {
            desired.load(reference, 0);
            let d = desired.view(reference.has_joint());
            let x0 = equilibrium::static_equilibrium_mapped(model, scenario, controller, &d, delta_map)?;
            plant.x.copy_from(&x0);
            plant.v.fill(0.0);
        }
    }
    Ok(())
}

/// An empty trace with room for the whole run.
fn start_trace(
    model: &Model,
    scenario: &Scenario,
    controller: &dyn Controller,
    reference: &Reference,
    motors: bool,
) -> Trace {
    let (n, m, dim, nv) = (model.n(), model.m(), model.task_space().dim(), model.nv());
    let n_samples = scenario.samples();
    let mut trace = Trace {
        controller: controller.name().to_string(),
        plant: model.name().to_string(),
        n,
        m,
        dim,
        T: scenario.T,
        t: Vec::with_capacity(n_samples),
        x: Vec::with_capacity(n_samples * nv),
        v: Vec::with_capacity(n_samples * nv),
        p: Vec::with_capacity(n_samples * dim),
        p_meas: Vec::with_capacity(n_samples * dim),
        pd: Vec::with_capacity(n_samples * dim),
        tau: Vec::with_capacity(n_samples * n),
        wrench: Vec::with_capacity(if scenario.force_sensor.is_some() { n_samples * 6 } else { 0 }),
        contact_force: Vec::with_capacity(if scenario.environment.is_some() { n_samples * 3 } else { 0 }),
        volts: Vec::with_capacity(if motors { n_samples * n } else { 0 }),
        current: Vec::with_capacity(if motors { n_samples * n } else { 0 }),
        qd: Vec::with_capacity(if reference.has_joint() { n_samples * n } else { 0 }),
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
    trace
}

/// Why the state the controller is about to see counts as diverged, if it does.
fn diverged(
    plant: &Plant,
    p_true: &DVector<f64>,
    n: usize,
    m: usize,
    div: &crate::scenario::DivergenceBounds,
) -> Option<String> {
    if plant.x.iter().chain(plant.v.iter()).any(|v| !v.is_finite()) {
        Some("non-finite state".to_string())
    } else if let Some(j) = (0..m).find(|&j| plant.x[n + j].abs() > div.max_abs_delta) {
        Some(format!("delta_{} = {:.3} rad, beyond +-{} rad", j + 1, plant.x[n + j], div.max_abs_delta))
    } else if p_true.iter().any(|v| !v.is_finite() || v.abs() > div.max_abs_p) {
        Some(format!("an end-point coordinate beyond +-{} m", div.max_abs_p))
    } else {
        None
    }
}

/// What the controller measures, and the buffers of the sensors.
struct Sensing {
    /// The plant's q and each link's total bending, and their rates.
    x_meas: DVector<f64>,
    v_meas: DVector<f64>,
    rng: sensors::Rng,
    /// The delay lines of the channels slower than the loop or late.
    lines: sensors::SensorState,
    y: Measurement<f64>,
    /// The load beyond the wrist sensor: the plant's payload.
    sensor_load: contact::Load,
    w6: [f64; 6],
}

impl Sensing {
    fn new(scenario: &Scenario, n: usize, m_c: usize, dim: usize) -> Sensing {
        let sensor_load = scenario.plant.payload.as_ref().map_or_else(contact::Load::default, |p| contact::Load {
            mass: p.mass,
            com: nalgebra::Vector3::new(p.com.0, p.com.1, p.com.2),
            inertia: nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(p.inertia.0, p.inertia.1, p.inertia.2)),
        });
        let mut y = Measurement::zeros(n, m_c, dim);
        if scenario.force_sensor.is_some() {
            y.wrench = DVector::zeros(6);
        }
        Sensing {
            x_meas: DVector::zeros(n + m_c),
            v_meas: DVector::zeros(n + m_c),
            rng: sensors::Rng::new(scenario.sensors.seed),
            lines: sensors::SensorState::new(&scenario.sensors, n, m_c, dim),
            y,
            sensor_load,
            w6: [0.0; 6],
        }
    }

    /// The measurement of sample `k`: the joints, the bending the controller's model sees
    /// (`delta_map`), the end point, through the sensor models; the wrist wrench under the torque
    /// still applied (the last period's); the contact force is recorded.
    #[allow(clippy::too_many_arguments)]
    fn read(
        &mut self,
        k: usize,
        scenario: &Scenario,
        plant: &mut Plant,
        delta_map: &reduced::DeltaMap,
        p_true: &DVector<f64>,
        tau_applied: &DVector<f64>,
        n: usize,
        trace: &mut Trace,
    ) {
        self.x_meas.rows_mut(0, n).copy_from(&plant.x.rows(0, n));
        self.v_meas.rows_mut(0, n).copy_from(&plant.v.rows(0, n));
        delta_map.reduce(&plant.x.as_slice()[n..], &mut self.x_meas.as_mut_slice()[n..]);
        delta_map.reduce(&plant.v.as_slice()[n..], &mut self.v_meas.as_mut_slice()[n..]);
        let (x, v) = (&self.x_meas, &self.v_meas);
        sensors::measure(&scenario.sensors, &mut self.rng, &mut self.lines, k, n, x, v, p_true, &mut self.y);
        if let Some(fs) = &scenario.force_sensor {
            plant.wrench(tau_applied, &self.sensor_load, &mut self.w6);
            for (j, w) in self.w6.iter_mut().enumerate() {
                let std = if j < 3 { fs.force_noise_std } else { fs.moment_noise_std };
                if std > 0.0 {
                    *w += std * self.rng.normal();
                }
            }
            self.y.wrench.copy_from_slice(&self.w6);
            trace.wrench.extend_from_slice(&self.w6);
        }
        if scenario.environment.is_some() {
            let f = plant.contact_force();
            trace.contact_force.extend_from_slice(f.as_slice());
        }
    }
}

/// Clips each torque to its limit; true when one was cut.
pub(crate) fn saturate(tau: &mut DVector<f64>, limits: &[f64]) -> bool {
    let mut cut = false;
    for (tau, &limit) in tau.iter_mut().zip(limits) {
        if tau.abs() > limit {
            *tau = tau.signum() * limit;
            cut = true;
        }
    }
    cut
}

/// The dc-motor drive: a torque command becomes voltages at the measured rates (Fu §5.3.6); a
/// voltage command goes through the drive's curve and supply limit. Records the volts and
/// currents, and for a voltage servo the motors' joint torque as the period starts.
#[allow(clippy::too_many_arguments)]
fn drive(
    motors: &[actuator::DcMotor],
    voltage: bool,
    k: usize,
    tau: &DVector<f64>,
    qdot_meas: &DVector<f64>,
    plant: &mut Plant,
    volts: &mut DVector<f64>,
    trace: &mut Trace,
) {
    let n = motors.len();
    for (j, mo) in motors.iter().enumerate() {
        volts[j] = if voltage { mo.applied(tau[j]) } else { mo.voltage(tau[j], qdot_meas[j]) };
    }
    if k == 0 {
        // At rest in equilibrium: the armature carries the current of the first voltage.
        for (j, mo) in motors.iter().enumerate() {
            plant.current[j] = mo.static_current(volts[j], plant.v[j]);
        }
    }
    if voltage {
        let i = trace.tau.len() - n;
        for (j, mo) in motors.iter().enumerate() {
            let a = if mo.L_a > 0.0 { plant.current[j] } else { mo.static_current(volts[j], plant.v[j]) };
            trace.tau[i + j] = mo.joint_torque(a);
        }
    }
    trace.volts.extend_from_slice(volts.as_slice());
    trace.current.extend_from_slice(plant.current.as_slice());
}
