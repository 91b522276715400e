//! Scenarios in RON: model, trajectory, controller and its parameters, `T`, `h`, duration, noise, seeds, limits.

use crate::actuator::Actuator;
use crate::error::SimError;
use crate::sensors::SensorConfig;
use crate::trajectory::Trajectory;
use flexarm_control::{Controller, ControllerSpec};
use flexarm_model::Model;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The largest trace a scenario may ask for (bytes).
pub const MAX_TRACE_BYTES: f64 = 4e9;
/// The largest number of RK4 steps of a run.
pub const MAX_RK4_STEPS: f64 = 1e10;

/// Initial state of the plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Initial {
    /// At rest in static equilibrium under the controller's first torque (the default): the end
    /// point starts where the static deflection puts it.
    StaticEquilibrium,
    /// A given state `x = [q; delta]`, `v`.
    Given {
        /// Coordinates.
        x: Vec<f64>,
        /// Rates.
        v: Vec<f64>,
    },
}

/// Bounds that stop a run as diverged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceBounds {
    /// Largest `|delta_j|` (rad).
    pub max_abs_delta: f64,
    /// Largest `|p_i|` (task units).
    pub max_abs_p: f64,
}

/// A simulation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (used for output files).
    pub name: String,
    /// Model description (RON), relative to the scenario file.
    pub model: String,
    /// Desired end-point trajectory.
    pub trajectory: Trajectory,
    /// Controller.
    pub controller: ControllerSpec,
    /// Sampling period `T` (s).
    pub T: f64,
    /// RK4 step `h` (s); `T / h` must be whole.
    pub h: f64,
    /// Simulated time after the trajectory ends (s).
    pub hold_after: f64,
    /// Sensors.
    pub sensors: SensorConfig,
    /// Initial state.
    pub initial: Initial,
    /// Divergence bounds.
    pub divergence: DivergenceBounds,
    /// Initial guess of `q` for inverse kinematics (n entries): it chooses the arm's branch for the
    /// joint reference, the start and the controllers that solve IK. Empty: the controller
    /// variant's `ik_seed` (the older place), else all zeros.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ik_seed: Vec<f64>,
    /// Per-joint torque limits `|tau_i| <= limit_i` (N m), applied to the commanded torque before
    /// the plant (the trace records the applied torque). Empty: unlimited.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub torque_limits: Vec<f64>,
    /// The actuator stage: ideal torque sources (default) or dc motors (Fu §5.3).
    #[serde(default, skip_serializing_if = "Actuator::is_ideal")]
    pub actuator: Actuator,
    /// How the plant is integrated over each step `h`: `Rk4` (default) or `ImplicitSprings`
    /// (stiff beams; ideal actuators only).
    #[serde(default, skip_serializing_if = "crate::plant::Integrator::is_rk4")]
    pub integrator: crate::plant::Integrator,
    /// How the simulated plant differs from the scenario's model (payload, inertia error).
    #[serde(default, skip_serializing_if = "ModelVariation::is_none")]
    pub plant: ModelVariation,
    /// How the controller's design model differs from the scenario's model.
    #[serde(default, skip_serializing_if = "ModelVariation::is_none")]
    pub controller_model: ModelVariation,
    /// A plane the end point can touch (Fu §5.7.3); none: free space.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<crate::contact::Environment>,
    /// A wrist force/torque sensor between the last link and the load (the plant's payload).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_sensor: Option<crate::contact::ForceSensor>,
    /// A finer model description (RON, relative to the scenario file) for the plant: the
    /// controller is designed on `model` and runs on this one ([`crate::run_reduced`]; the same
    /// actuated joints and end point, each link's total bending measured). None: the plant is
    /// `model`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_model: Option<String>,
    /// A change of the plant during the run (a payload picked up mid-path); None: no change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_change: Option<PlantChange>,
    /// Run an RK4 step `h` above the plant's stable bound anyway (`step_check`: without it such a
    /// scenario is refused at load, naming `h` and the bound).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_unstable_step: bool,
    /// A state observer between the sensors and the controller ([`crate::observer`]): the
    /// controller reads its estimate instead of the raw measurement. None: the raw measurement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observer: Option<crate::observer::ObserverSpec>,
}

/// A rigid payload fixed to the end frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the end frame (m).
    #[serde(default)]
    pub com: (f64, f64, f64),
    /// Principal moments about the centre of mass, end-frame axes (kg m^2).
    #[serde(default)]
    pub inertia: (f64, f64, f64),
}

/// A seeded inertia error: every body's mass and inertia scaled by `1 + u`, `u` uniform in `[-fraction, fraction]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertiaError {
    /// Largest relative error, in `[0, 1)`.
    pub fraction: f64,
    /// Seed of the draw.
    pub seed: u64,
}

/// A variation of a model: a payload and/or an inertia error (applied in that order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelVariation {
    /// A payload on the end frame.
    #[serde(default)]
    pub payload: Option<Payload>,
    /// A seeded inertia error.
    #[serde(default)]
    pub inertia_error: Option<InertiaError>,
    /// A declared inertia error: body `i`'s mass and inertia scaled by `inertia_scales[i]` (one
    /// per body in chain order, > 0), e.g. `[1.1, 0.9, 1.1]` for Fu's "+-10 %". Applied last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_scales: Option<Vec<f64>>,
    /// Every fictitious joint's `K_s` multiplied by this factor (> 0; `K_d` unchanged): a stiffness
    /// error. Applied after the payload and inertia errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_scale: Option<f64>,
}

/// A change of the plant during the run: from `at` (s) on, the plant is the scenario's plant
/// model varied by `plant` (instead of the scenario's `plant` field), e.g. a payload picked up
/// mid-path. The state carries over; the controller is not told.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantChange {
    /// Time of the change (s), rounded to the sample.
    pub at: f64,
    /// The plant's variation from then on.
    pub plant: ModelVariation,
}

impl ModelVariation {
    /// No variation.
    pub fn is_none(&self) -> bool {
        self.payload.is_none()
            && self.inertia_error.is_none()
            && self.inertia_scales.is_none()
            && self.stiffness_scale.is_none()
    }

    /// The varied copy of `model`; `field` names the scenario field in errors.
    pub fn apply(&self, model: &Model, field: &str) -> Result<Model, SimError> {
        let mut out = model.clone();
        let wrap = |e: flexarm_model::ModelError| SimError::BadField { field: field.into(), reason: e.to_string() };
        if let Some(p) = &self.payload {
            let com = nalgebra::Vector3::new(p.com.0, p.com.1, p.com.2);
            let inertia =
                nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(p.inertia.0, p.inertia.1, p.inertia.2));
            out = out.with_payload(p.mass, com, inertia).map_err(wrap)?;
        }
        if let Some(e) = &self.inertia_error {
            out = out.with_inertia_error(e.fraction, e.seed).map_err(wrap)?;
        }
        if let Some(k) = &self.inertia_scales {
            out = out
                .with_inertia_scales(k)
                .map_err(|e| SimError::BadField { field: format!("{field}.inertia_scales"), reason: e.to_string() })?;
        }
        if let Some(f) = self.stiffness_scale {
            if !(f.is_finite() && f > 0.0) {
                return Err(SimError::BadField {
                    field: format!("{field}.stiffness_scale"),
                    reason: format!("{f} must be finite and > 0"),
                });
            }
            let k: Vec<f64> = out.stiffness().iter().map(|k| k * f).collect();
            out = out
                .with_stiffness(&k)
                .map_err(|e| SimError::BadField { field: format!("{field}.stiffness_scale"), reason: e.to_string() })?;
        }
        Ok(out)
    }
}

impl Scenario {
    /// The number of samples of a run: the path and the hold after it, at `T`.
    pub fn samples(&self) -> usize {
        ((self.trajectory.duration + self.hold_after) / self.T).round() as usize + 1
    }

    /// Parses a scenario from RON text.
    pub fn from_ron(text: &str, file: &str) -> Result<Scenario, SimError> {
        ron::from_str(text).map_err(|e: ron::error::SpannedError| SimError::Ron {
            file: file.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            msg: e.code.to_string(),
        })
    }

    /// RON text of this scenario (round-trips through [`Scenario::from_ron`]).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::new().struct_names(true))
            .expect("a scenario always serialises")
    }

    /// Reads a scenario file and the model it names (relative to the scenario file), checked
    /// and with its controller built once, as [`crate::Case::load`] does (this is that, the
    /// controller dropped; prefer the case, which keeps it).
    pub fn load(path: impl AsRef<Path>) -> Result<(Scenario, Model), SimError> {
        crate::Case::load(path).map(|c| {
            let (sc, model, _) = c.into_parts();
            (sc, model)
        })
    }

    /// [`Scenario::load`] of the scenario text `text` standing for the file `path` (the model
    /// path is relative to it; errors name it): for a scenario edited in memory, e.g. by the
    /// command line's `--set`. [`crate::Case::load_str`], the controller dropped.
    pub fn load_str(text: &str, path: impl AsRef<Path>) -> Result<(Scenario, Model), SimError> {
        crate::Case::load_str(text, path).map(|c| {
            let (sc, model, _) = c.into_parts();
            (sc, model)
        })
    }

    /// [`Scenario::load`], and the plant model its `plant_model` names (checked against the
    /// controller's model: the same actuated joints, deflections that map link by link):
    /// [`crate::Case::load`], the controller dropped.
    pub fn load_with_plant(path: impl AsRef<Path>) -> Result<(Scenario, Model, Option<Model>), SimError> {
        crate::Case::load(path).map(crate::Case::into_parts)
    }

    /// [`Scenario::load_with_plant`] of the scenario text `text` standing for the file `path`.
    pub fn load_with_plant_str(
        text: &str,
        path: impl AsRef<Path>,
    ) -> Result<(Scenario, Model, Option<Model>), SimError> {
        crate::Case::load_str(text, path).map(crate::Case::into_parts)
    }

    /// Checks the scenario against itself and the model.
    pub fn validate(&self, model: &Model) -> Result<(), SimError> {
        crate::substeps(self.T, self.h)?;
        let bad = |field: &str, reason: String| Err(SimError::BadField { field: field.into(), reason });
        if let Err(reason) = self.trajectory.validate() {
            return bad("trajectory", reason);
        }
        let dim = model.task_space().dim();
        if self.trajectory.is_joint_space() {
            if self.trajectory.dim() != model.n() {
                return bad(
                    "trajectory",
                    format!(
                        "a joint move has {} entries, the model has {} actual joints",
                        self.trajectory.dim(),
                        model.n()
                    ),
                );
            }
        } else if self.trajectory.dim() != dim {
            return bad(
                "trajectory",
                format!(
                    "has dimension {}, the model's task space {:?} has {dim}",
                    self.trajectory.dim(),
                    model.task_space()
                ),
            );
        }
        if !(self.hold_after >= 0.0 && self.hold_after.is_finite()) {
            return bad("hold_after", format!("{} must be finite and >= 0", self.hold_after));
        }
        if let Some((t, beta)) = self.pitch_singularity(model) {
            return bad(
                "trajectory",
                format!(
                    "the path's pitch beta reaches {:.4} deg at t = {t:.4} s: yaw-pitch-roll rates (Fu 5.7-7) are singular at +-90 deg (within 1 deg refused)",
                    beta.to_degrees()
                ),
            );
        }
        // Sizes derived from user numbers are bounded: the trace is held in memory and every
        // sample is integrated, so refuse what would not fit or not finish.
        let samples = (self.trajectory.duration + self.hold_after) / self.T;
        let row_bytes = 8.0 * (3 * model.nv() + 4 * dim + 3 * model.n() + 2) as f64;
        if !(samples * row_bytes <= MAX_TRACE_BYTES) {
            return bad(
                "trajectory.duration + hold_after",
                format!(
                    "{} s at T = {} s is {samples:.3e} samples: the trace would exceed {} GB",
                    self.trajectory.duration + self.hold_after,
                    self.T,
                    MAX_TRACE_BYTES / 1e9
                ),
            );
        }
        // Every sample, the first included, integrates T / h steps.
        let steps = (samples.round() + 1.0) * (self.T / self.h).round();
        if !(steps <= MAX_RK4_STEPS) {
            return bad("h", format!("{steps:.3e} RK4 steps in the run, more than the {MAX_RK4_STEPS:.0e} allowed"));
        }
        if let Initial::Given { x, v } = &self.initial {
            if x.len() != model.nv() || v.len() != model.nv() {
                return bad("initial", format!("x and v need {} entries", model.nv()));
            }
            if x.iter().chain(v.iter()).any(|e| !e.is_finite()) {
                return bad("initial", "x and v must be finite".into());
            }
        }
        let spec_seed = self.controller.ik_seed();
        if !self.ik_seed.is_empty() && !spec_seed.is_empty() && self.ik_seed != spec_seed {
            return bad(
                "ik_seed",
                format!(
                    "{:?} differs from controller.ik_seed {:?}: give it once, at the top level",
                    self.ik_seed, spec_seed
                ),
            );
        }
        let seed = self.seed(model);
        if seed.len() != model.n() {
            return bad("ik_seed", format!("needs {} entries (one per actual joint), got {}", model.n(), seed.len()));
        }
        if seed.iter().any(|v| !v.is_finite()) {
            return bad("ik_seed", format!("{seed:?} has a non-finite entry"));
        }
        if !self.torque_limits.is_empty() {
            if self.torque_limits.len() != model.n() {
                return bad(
                    "torque_limits",
                    format!("needs {} entries (one per actual joint), got {}", model.n(), self.torque_limits.len()),
                );
            }
            if let Some(i) = self.torque_limits.iter().position(|l| !(*l > 0.0)) {
                return bad("torque_limits", format!("entry {i} = {} must be positive", self.torque_limits[i]));
            }
        }
        if !(self.divergence.max_abs_delta > 0.0 && self.divergence.max_abs_p > 0.0) {
            return bad("divergence", "both bounds must be positive".into());
        }
        self.sensors.validate().or_else(|reason| bad("sensors", reason))?;
        self.actuator.validate(model.n()).or_else(|reason| bad("actuator", reason))?;
        if self.integrator == crate::plant::Integrator::ImplicitSprings && !self.actuator.is_ideal() {
            return bad(
                "integrator",
                "ImplicitSprings integrates the arm under held torques: with dc motors use Rk4 (the default)".into(),
            );
        }
        self.plant.apply(model, "plant")?;
        self.controller_model.apply(model, "controller_model")?;
        if let Some(c) = &self.plant_change {
            if !(c.at.is_finite() && c.at >= 0.0) {
                return bad("plant_change.at", format!("{} must be finite and >= 0 (s)", c.at));
            }
            c.plant.apply(model, "plant_change.plant")?;
        }
        if let Some(e) = &self.environment {
            e.validate().or_else(|reason| bad("environment", reason))?;
        }
        if let Some(f) = &self.force_sensor {
            f.validate().or_else(|reason| bad("force_sensor", reason))?;
        }
        if let Some(o) = &self.observer {
            o.validate(&self.sensors, self.T).or_else(|(field, reason)| bad(&field, reason))?;
            if !self.actuator.is_ideal() {
                return bad(
                    "observer",
                    "the observer predicts with the applied joint torque: with dc motors it is not known (use ideal actuators)".into(),
                );
            }
        }
        // What the law declares it reads and commands, before anything is built.
        self.check_needs(&self.controller.needs(), self.controller.kind())
    }

    /// Refuses a scenario that lacks what a controller (`who`) reads or commands: a wrist sensor,
    /// an environment, dc motors for voltages (and no torque limits on them). At load from the
    /// declared [`flexarm_control::Needs`]; at run from the answers of a controller built elsewhere.
    pub(crate) fn check_needs(&self, needs: &flexarm_control::Needs, who: &str) -> Result<(), SimError> {
        let bad = |field: &str, reason: String| Err(SimError::BadField { field: field.into(), reason });
        if needs.force_sensor && self.force_sensor.is_none() {
            return bad(
                "force_sensor",
                format!("{who} reads a wrist force/torque sensor: give `force_sensor: Some(ForceSensor())`"),
            );
        }
        if needs.environment && self.environment.is_none() {
            return bad(
                "environment",
                format!("{who} commands a contact force: give `environment: Some(Environment(...))`"),
            );
        }
        let voltage = needs.command == flexarm_control::Command::Voltage;
        if voltage && self.actuator.is_ideal() {
            return bad(
                "actuator",
                format!(
                    "{who} commands armature voltages: the scenario needs `actuator: DcMotors([...])`, one motor per joint"
                ),
            );
        }
        if voltage && !self.torque_limits.is_empty() {
            return bad(
                "torque_limits",
                format!(
                    "{who} commands voltages; its limit is each motor's V_max (torque limits apply to torque commands)"
                ),
            );
        }
        Ok(())
    }
}

impl Scenario {
    /// For a yaw-pitch-roll task, the first sample (of 1000 along the path, and its ends) where the
    /// pitch `beta` comes within 1 degree of +-90 deg, where `S(Phi)` of (5.7-7) is singular.
    fn pitch_singularity(&self, model: &Model) -> Option<(f64, f64)> {
        use flexarm_model::TaskSpace;
        if !matches!(model.task_space(), TaskSpace::PositionYawPitchRoll | TaskSpace::PositionYawPitch) {
            return None;
        }
        let limit = std::f64::consts::FRAC_PI_2 - 1f64.to_radians();
        let d = self.trajectory.duration;
        let mut data = flexarm_dynamics::Data::<f64>::new(model);
        let mut x = nalgebra::DVector::zeros(model.nv());
        let mut out = vec![0.0; self.trajectory.dim()];
        for i in 0..=1000 {
            let t = d * i as f64 / 1000.0;
            self.trajectory.at(t, &mut out);
            let beta = if self.trajectory.is_joint_space() {
                x.rows_mut(0, model.n()).copy_from_slice(&out);
                flexarm_dynamics::end_point(model, &mut data, &x)[4]
            } else {
                out[4]
            };
            if !(beta.abs() < limit) {
                return Some((t, beta));
            }
        }
        None
    }

    /// The IK seed in use: the scenario's, else the controller variant's, else zeros.
    pub fn seed(&self, model: &Model) -> Vec<f64> {
        if !self.ik_seed.is_empty() {
            self.ik_seed.clone()
        } else if !self.controller.ik_seed().is_empty() {
            self.controller.ik_seed().to_vec()
        } else {
            vec![0.0; model.n()]
        }
    }
}

/// Builds the scenario's controller for `model` (through the registry of `flexarm-control`), on
/// the controller's design model (`controller_model` applied to `model`).
pub fn build_controller(model: &Model, scenario: &Scenario) -> Result<Box<dyn Controller>, SimError> {
    scenario.validate(model)?;
    build_validated(model, scenario)
}

pub(crate) fn build_validated(model: &Model, scenario: &Scenario) -> Result<Box<dyn Controller>, SimError> {
    let design = scenario.controller_model.apply(model, "controller_model")?;
    Ok(scenario.controller.build(&design, scenario.T, &scenario.seed(model))?)
}
