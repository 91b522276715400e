//! Scenarios in RON: model, trajectory, controller and its parameters, `T`, `h`, duration, noise, seed.

use crate::sensors::SensorConfig;
use crate::trajectory::Trajectory;
use flexarm_control::Controller;
use flexarm_control::adaptive::{Adaptive, AdaptiveConfig, Excitation, Pairing};
use flexarm_control::collocated::{Collocated, CollocatedConfig, JointLaw};
use flexarm_control::composite::{Composite, CompositeConfig, ParameterSource};
use flexarm_control::poles::Pole;
use flexarm_dynamics::IkOptions;
use flexarm_estimation::{ResetRule, RlsConfig, RlsForm};
use flexarm_model::{Model, ModelError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The controller of a scenario and its parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControllerSpec {
    /// Collocated rigid-model control (5.3)-(5.4), optionally with static compensation.
    Collocated {
        /// Double pole of (5.5).
        pole: Pole,
        /// Static compensation of the deflection (Fig. 5).
        static_compensation: bool,
        /// Initial IK guess of `q` (chooses the branch).
        ik_seed: Vec<f64>,
    },
    /// Fu et al.'s computed torque (5.3-65) on the rigid model, a baseline (see `JointLaw`).
    ComputedTorque {
        /// Continuous double pole `s` (1/s): `K_p = s^2`, `K_v = -2s`.
        s: f64,
        /// Fu's simplified form: diagonal inertia and gravity only.
        simplified: bool,
        /// Initial IK guess of `q` (chooses the branch).
        ik_seed: Vec<f64>,
    },
    /// Non-collocated composite control (3.10) + (3.15) with calculated parameters.
    Composite {
        /// Slow double pole of (3.13).
        slow: Pole,
        /// Fast double pole of (3.9).
        fast: Pole,
        /// Where the parameters are computed.
        parameters: ParameterSource,
        /// Initial IK guess of `q` (chooses the branch).
        ik_seed: Vec<f64>,
    },
    /// Adaptive self-tuning control (4.7) + (4.8) with RLS (4.5)-(4.6).
    Adaptive {
        /// Slow double pole.
        slow: Pole,
        /// Fast double pole.
        fast: Pole,
        /// Forgetting factor gamma.
        forgetting: f64,
        /// Initial covariance P_0 = p0 I.
        p0: f64,
        /// Reset P to P_0 when a diagonal element exceeds this.
        reset_above: f64,
        /// Regression pairing.
        pairing: Pairing,
        /// Persistent-excitation amplitude (N m); None for none.
        excitation: Option<f64>,
        /// Scalar of the controller's arithmetic.
        precision: Precision,
        /// Initial IK guess of `q` (chooses the branch of the start).
        ik_seed: Vec<f64>,
    },
}

/// Arithmetic of a controller that supports several scalars.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Precision {
    /// Double precision.
    F64,
    /// Single precision, as on an embedded target.
    F32,
}

impl ControllerSpec {
    /// The IK seed that chooses the arm's branch.
    pub fn ik_seed(&self) -> &[f64] {
        match self {
            ControllerSpec::Collocated { ik_seed, .. }
            | ControllerSpec::ComputedTorque { ik_seed, .. }
            | ControllerSpec::Composite { ik_seed, .. }
            | ControllerSpec::Adaptive { ik_seed, .. } => ik_seed,
        }
    }
}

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
pub struct DivergenceBounds {
    /// Largest `|delta_j|` (rad).
    pub max_abs_delta: f64,
    /// Largest `|p_i|` (task units).
    pub max_abs_p: f64,
}

/// A simulation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// Why a scenario cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The scenario RON does not parse.
    #[error("{file}:{line}:{col}: malformed scenario: {msg}")]
    Ron {
        /// File.
        file: String,
        /// Line.
        line: usize,
        /// Column.
        col: usize,
        /// Message.
        msg: String,
    },
    /// The model failed to load.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// `T` is not a whole multiple of `h`, or either is not positive.
    #[error("sampling period T = {T} s and RK4 step h = {h} s: {reason}")]
    BadTiming {
        /// Sampling period.
        T: f64,
        /// Step.
        h: f64,
        /// Why.
        reason: String,
    },
    /// A field of the scenario is inconsistent with itself or the model.
    #[error("scenario field {field}: {reason}")]
    BadField {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
    /// The controller cannot be designed for this model (e.g. `m > n`, an unstable pole).
    #[error("controller design: {0}")]
    Design(#[from] flexarm_timescale::TimescaleError),
    /// The trajectory's start cannot be reached, or the equilibrium not found.
    #[error("initial state: {0}")]
    Initial(String),
}

impl Scenario {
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

    /// Reads a scenario file and the model it names (relative to the scenario file).
    pub fn load(path: impl AsRef<Path>) -> Result<(Scenario, Model), SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        let sc = Scenario::from_ron(&text, &path.display().to_string())?;
        let model_path = path.parent().unwrap_or(Path::new(".")).join(&sc.model);
        let model = Model::from_file(&model_path)?;
        sc.validate(&model)?;
        Ok((sc, model))
    }

    /// Checks the scenario against itself and the model.
    pub fn validate(&self, model: &Model) -> Result<(), SimError> {
        crate::substeps(self.T, self.h)?;
        let bad = |field: &str, reason: String| Err(SimError::BadField { field: field.into(), reason });
        if let Err(reason) = self.trajectory.validate() {
            return bad("trajectory", reason);
        }
        let dim = model.task_space().dim();
        if self.trajectory.dim() != dim {
            return bad(
                "trajectory",
                format!(
                    "has dimension {}, the model's task space {:?} has {dim}",
                    self.trajectory.dim(),
                    model.task_space()
                ),
            );
        }
        if !(self.hold_after >= 0.0) {
            return bad("hold_after", format!("{} must be >= 0", self.hold_after));
        }
        if let Initial::Given { x, v } = &self.initial
            && (x.len() != model.nv() || v.len() != model.nv())
        {
            return bad("initial", format!("x and v need {} entries", model.nv()));
        }
        if self.controller.ik_seed().len() != model.n() {
            return bad("controller.ik_seed", format!("needs {} entries (one per actual joint)", model.n()));
        }
        Ok(())
    }
}

/// Builds the scenario's controller for `model`.
pub fn build_controller(model: &Model, scenario: &Scenario) -> Result<Box<dyn Controller>, SimError> {
    scenario.validate(model)?;
    Ok(match &scenario.controller {
        ControllerSpec::Collocated { pole, static_compensation, ik_seed } => {
            let config = CollocatedConfig {
                T: scenario.T,
                pole: *pole,
                static_compensation: *static_compensation,
                ik: IkOptions::standard(),
                ik_seed: ik_seed.clone(),
                law: JointLaw::Discrete,
            };
            Box::new(Collocated::<f64>::new(model, &config))
        }
        ControllerSpec::ComputedTorque { s, simplified, ik_seed } => {
            if !(*s < 0.0) {
                return Err(SimError::BadField {
                    field: "controller.s".into(),
                    reason: format!("{s} must be negative (a stable pole)"),
                });
            }
            let config = CollocatedConfig {
                T: scenario.T,
                pole: Pole::Continuous(*s),
                static_compensation: false,
                ik: IkOptions::standard(),
                ik_seed: ik_seed.clone(),
                law: JointLaw::ComputedTorque { s: *s, simplified: *simplified },
            };
            Box::new(Collocated::<f64>::new(model, &config))
        }
        ControllerSpec::Composite { slow, fast, parameters, ik_seed } => {
            let config = CompositeConfig {
                T: scenario.T,
                slow: *slow,
                fast: *fast,
                parameters: *parameters,
                ik: IkOptions::standard(),
                ik_seed: ik_seed.clone(),
            };
            Box::new(Composite::new(model, &config)?)
        }
        ControllerSpec::Adaptive {
            slow, fast, forgetting, p0, reset_above, pairing, excitation, precision, ..
        } => {
            if !(*forgetting > 0.0 && *forgetting <= 1.0) {
                return Err(SimError::BadField {
                    field: "controller.forgetting".into(),
                    reason: format!("{forgetting} must be in (0, 1]"),
                });
            }
            if !(*p0 > 0.0) {
                return Err(SimError::BadField {
                    field: "controller.p0".into(),
                    reason: format!("{p0} must be positive"),
                });
            }
            let config = AdaptiveConfig {
                T: scenario.T,
                slow: *slow,
                fast: *fast,
                rls: RlsConfig {
                    forgetting: *forgetting,
                    p0: *p0,
                    reset: ResetRule::DiagonalAbove(*reset_above),
                    form: RlsForm::BodurSezer,
                },
                pairing: *pairing,
                excitation: excitation.map(|amplitude| Excitation { amplitude }),
            };
            match precision {
                Precision::F64 => Box::new(Adaptive::<f64>::new(model, &config, None)?),
                Precision::F32 => Box::new(Adaptive::<f32>::new(model, &config, None)?),
            }
        }
    })
}
