//! A loaded case: a scenario read, checked and built once, then run.
//!
//! [`Case::load`] reads the scenario and the models it names and checks everything once: the
//! scenario against its model, the plant model against the design model, the controller's fields
//! and declared needs. It then builds the controller once. [`Case::run`] resets that controller
//! and runs the closed loop, on the scenario's own plant model when it names one. No other entry
//! point is needed; `run_scenario`, `run_scenario_with` and `run_reduced` remain for code that
//! builds scenarios in memory.

use crate::Scenario;
use crate::closed_loop::run_on;
use crate::{SimError, Trace, reduced, scenario};
use flexarm_control::Controller;
use flexarm_model::Model;
use std::path::Path;

/// A scenario with its design model, its own plant model (if it names one) and its controller, built
/// once and checked once.
pub struct Case {
    scenario: Scenario,
    model: Model,
    plant: Option<Model>,
    controller: Box<dyn Controller>,
}

impl std::fmt::Debug for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Case")
            .field("scenario", &self.scenario.name)
            .field("controller", &self.controller.name())
            .field("plant_model", &self.scenario.plant_model)
            .finish()
    }
}

impl Case {
    /// Reads the scenario file, the model (and plant model) it names, checks and builds it.
    ///
    /// ```
    /// use flexarm_sim::{Case, SimError};
    /// # let dir = std::env::temp_dir().join(format!("flexarm-case-doc-{}", std::process::id()));
    /// # std::fs::create_dir_all(&dir).unwrap();
    /// # let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    /// # std::fs::write(dir.join("bodur_sezer_2link.ron"), ron).unwrap();
    /// # std::fs::write(dir.join("bodur_sezer_2link.urdf"), urdf).unwrap();
    /// # std::fs::write(dir.join("hold.ron"), r#"Scenario(name: "hold", model: "bodur_sezer_2link.ron",
    /// #   trajectory: Trajectory(path: Line(from: [0.7, 0.2], to: [0.7, 0.25]), duration: 0.5, profile: Quintic),
    /// #   controller: Collocated(pole: Continuous(-20.0), static_compensation: false, ik_seed: [0.0, 1.0]),
    /// #   T: 0.005, h: 0.001, hold_after: 0.2,
    /// #   sensors: SensorConfig(q: Channel(noise_std: 0.0, quantum: 0.0), delta: Channel(noise_std: 0.0, quantum: 0.0),
    /// #     p: Channel(noise_std: 0.0, quantum: 0.0), seed: 1),
    /// #   initial: StaticEquilibrium, divergence: DivergenceBounds(max_abs_delta: 1.0, max_abs_p: 5.0))"#).unwrap();
    /// // `dir` holds hold.ron, a scenario whose `model:` is bodur_sezer_2link.ron beside it.
    /// let mut case = Case::load(dir.join("hold.ron"))?;
    /// let trace = case.run()?;
    /// assert_eq!(trace.len(), 141); // samples 0..=140 over 0.7 s at T = 5 ms
    /// assert!(trace.divergence.is_none());
    /// // A scenario that names a missing model says which file it looked for.
    /// let err = Case::load_str(r#"Scenario(name: "x", model: "nowhere.ron")"#, dir.join("x.ron")).unwrap_err();
    /// assert!(err.to_string().contains("x.ron"), "{err}");
    /// # std::fs::remove_dir_all(&dir).unwrap();
    /// # Ok::<(), SimError>(())
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Case, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        Case::load_str(&text, path)
    }

    /// [`Case::load`] of the scenario text `text` standing for the file `path` (the model paths
    /// are relative to it; errors name it): for a scenario edited in memory, e.g. by `--set`.
    pub fn load_str(text: &str, path: impl AsRef<Path>) -> Result<Case, SimError> {
        let path = path.as_ref();
        let scenario = Scenario::from_ron(text, &path.display().to_string())?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let model = Model::from_file(dir.join(&scenario.model))?;
        let plant = match &scenario.plant_model {
            None => None,
            Some(file) => Some(Model::from_file(dir.join(file))?),
        };
        Case::new(scenario, model, plant)
    }

    /// Checks `scenario` against `model` (and `plant`, the finer model the scenario runs on, if
    /// any) and builds its controller on the design model.
    pub fn new(scenario: Scenario, model: Model, plant: Option<Model>) -> Result<Case, SimError> {
        scenario.validate(&model)?;
        reduced::DeltaMap::for_scenario(&model, plant.as_ref(), &scenario.sensors)?;
        let controller = scenario::build_validated(&model, &scenario)?;
        let case = Case { scenario, model, plant, controller };
        crate::step_check::check(&case.scenario, &case.plant_model()?)?;
        Ok(case)
    }

    /// Runs the closed loop from the controller's state just after construction (it is reset
    /// first, so a case runs any number of times with the same result). Divergence is reported in
    /// the trace.
    pub fn run(&mut self) -> Result<Trace, SimError> {
        self.run_timed().map(|(trace, _)| trace)
    }

    /// [`Case::run`], and the wall-clock time spent in the controller's steps (s), summed over the
    /// run: the `us_per_step` of the comparison table ([`crate::RunMetrics::timed`]). The trace
    /// itself holds no timing (it is deterministic data).
    pub fn run_timed(&mut self) -> Result<(Trace, f64), SimError> {
        self.controller.reset();
        let mut seconds = 0.0;
        let trace = run_on(&self.model, self.plant.as_ref(), &self.scenario, self.controller.as_mut(), &mut seconds)?;
        Ok((trace, seconds))
    }

    /// Runs the case's scenario (its plant, sensors, actuator stage, torque limits and divergence
    /// checks; on its own plant model when it names one) with another controller: one built by
    /// hand or outside flexarm ([`flexarm_control::Built`]). It is reset first; its period must be
    /// the scenario's, and what it declares it reads is checked as for the case's own.
    pub fn run_with(&self, controller: &mut dyn Controller) -> Result<Trace, SimError> {
        controller.reset();
        run_on(&self.model, self.plant.as_ref(), &self.scenario, controller, &mut 0.0)
    }

    /// The case's loop a sample at a time, for a user's own controller loop: a static-equilibrium
    /// start is found under the case's controller's first torque, as in [`Case::run`], and the
    /// case's controller is reset. Stepped with the case's controller's torques it gives
    /// [`Case::run`]'s trace bitwise.
    pub fn stepper(&mut self) -> Result<crate::Stepper, SimError> {
        crate::Stepper::start(&self.model, self.plant.as_ref(), &self.scenario, self.controller.as_mut())
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The design model (the one the scenario names).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The plant model the scenario runs on, when it names one (`plant_model`).
    pub fn plant(&self) -> Option<&Model> {
        self.plant.as_ref()
    }

    /// The scenario, the design model and the plant model, the controller dropped.
    pub fn into_parts(self) -> (Scenario, Model, Option<Model>) {
        (self.scenario, self.model, self.plant)
    }

    /// The built controller.
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// The built controller, to step it outside a run (e.g. to read its linear form); [`Case::run`]
    /// resets it first.
    pub fn controller_mut(&mut self) -> &mut dyn Controller {
        self.controller.as_mut()
    }

    /// The desired path as the controller reads it (the same [`crate::Reference`] a run builds).
    pub fn reference(&self) -> Result<crate::Reference, SimError> {
        crate::closed_loop::reference_for(&self.model, &self.scenario, self.controller.as_ref())
    }

    /// The model the plant is built from: the scenario's plant model (or the design model) with
    /// the scenario's plant variation (payload, inertia error, stiffness) applied.
    pub fn plant_model(&self) -> Result<Model, SimError> {
        self.scenario.plant.apply(self.plant.as_ref().unwrap_or(&self.model), "plant")
    }
}
