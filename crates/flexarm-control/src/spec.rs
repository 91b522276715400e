//! The registry: every controller of flexarm as one variant of [`ControllerSpec`] (what a
//! scenario file names) and one arm of [`ControllerSpec::build`], in the scalar the scenario
//! chooses ([`Precision`]).
//!
//! Adding a controller: a file with its law (implementing [`crate::Law`] for any `T: Real`), a
//! variant here, and its arm in `build` (docs/ARCHITECTURE.md, "Adding a controller").

use crate::Controller;
use crate::adaptive::{Adaptive, AdaptiveConfig, Excitation, Pairing};
use crate::collocated::{Collocated, CollocatedConfig};
use crate::composite::{Composite, CompositeConfig, ParameterSource};
use crate::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use crate::poles::Pole;
use crate::scalar::InScalar;
use flexarm_dynamics::IkOptions;
use flexarm_estimation::{ResetRule, RlsConfig, RlsForm};
use flexarm_model::Model;
use flexarm_opcount::Counted;
use flexarm_timescale::TimescaleError;
use serde::{Deserialize, Serialize};

/// The scalar a controller computes in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Precision {
    /// Double precision (the default).
    #[default]
    F64,
    /// Single precision, as on an embedded target.
    F32,
    /// The counting `f64` of `flexarm-opcount` (same values as f64, operations counted).
    Counted,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// A controller and its parameters, as a scenario names it. The sampling period and the IK seed
/// are the scenario's; the `ik_seed` still accepted in a variant is the older place for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ControllerSpec {
    /// Collocated rigid-model control (5.3)-(5.4), optionally with static compensation (Bodur & Sezer §5.2).
    Collocated {
        /// Double pole of (5.5).
        pole: Pole,
        /// Static compensation of the deflection (Fig. 5).
        static_compensation: bool,
        /// Initial IK guess of `q` (older place; prefer the scenario's `ik_seed`).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        ik_seed: Vec<f64>,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Fu et al.'s computed torque (5.3-65) on the rigid model, a baseline.
    ComputedTorque {
        /// Continuous double pole `s` (1/s): `K_p = s^2`, `K_v = -2s`.
        s: f64,
        /// Fu's simplified form: diagonal inertia and gravity only.
        simplified: bool,
        /// Initial IK guess of `q` (older place; prefer the scenario's `ik_seed`).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        ik_seed: Vec<f64>,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Non-collocated composite control (3.10) + (3.15) with calculated parameters.
    Composite {
        /// Slow double pole of (3.13).
        slow: Pole,
        /// Fast double pole of (3.9).
        fast: Pole,
        /// Where the parameters are computed.
        parameters: ParameterSource,
        /// Initial IK guess of `q` (older place; prefer the scenario's `ik_seed`).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        ik_seed: Vec<f64>,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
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
        #[serde(default)]
        precision: Precision,
        /// Initial IK guess of `q` (older place, unused by this controller; prefer the scenario's `ik_seed`).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        ik_seed: Vec<f64>,
    },
}

/// Why a controller cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is out of its range or inconsistent with the model.
    #[error("controller field {field}: {reason}")]
    BadField {
        /// The field, as written in a scenario (e.g. `controller.forgetting`).
        field: String,
        /// Why.
        reason: String,
    },
    /// The design cannot be made for this model (e.g. `m > n`, an unstable pole).
    #[error("controller design: {0}")]
    Design(#[from] TimescaleError),
}

fn bad(field: &str, reason: String) -> ControlError {
    ControlError::BadField { field: field.into(), reason }
}

/// Puts a law in the chosen scalar behind the f64 interface. `$make` builds the law for the scalar `S`.
macro_rules! in_precision {
    ($precision:expr, $model:expr, |$S:ident| $make:expr) => {{
        let (n, m, dim) = ($model.n(), $model.m(), $model.task_space().dim());
        let boxed: Box<dyn Controller> = match $precision {
            Precision::F64 => {
                type $S = f64;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
            Precision::F32 => {
                type $S = f32;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
            Precision::Counted => {
                type $S = Counted;
                Box::new(InScalar::<$S, _>::new($make, n, m, dim))
            }
        };
        boxed
    }};
}

impl ControllerSpec {
    /// The IK seed written in the variant (the older place; empty if none).
    pub fn ik_seed(&self) -> &[f64] {
        match self {
            ControllerSpec::Collocated { ik_seed, .. }
            | ControllerSpec::ComputedTorque { ik_seed, .. }
            | ControllerSpec::Composite { ik_seed, .. }
            | ControllerSpec::Adaptive { ik_seed, .. } => ik_seed,
        }
    }

    /// The scalar the controller computes in.
    pub fn precision(&self) -> Precision {
        match self {
            ControllerSpec::Collocated { precision, .. }
            | ControllerSpec::ComputedTorque { precision, .. }
            | ControllerSpec::Composite { precision, .. }
            | ControllerSpec::Adaptive { precision, .. } => *precision,
        }
    }

    /// Whether the controller needs the IK seed (it resolves `q^d` or its parameters by inverse kinematics).
    pub fn needs_ik_seed(&self) -> bool {
        !matches!(self, ControllerSpec::Adaptive { .. })
    }

    /// Builds the controller for `model` at sampling period `T` (s); `ik_seed` (n entries) chooses
    /// the arm's branch for the controllers that solve inverse kinematics.
    pub fn build(&self, model: &Model, T: f64, ik_seed: &[f64]) -> Result<Box<dyn Controller>, ControlError> {
        if !(T.is_finite() && T > 0.0) {
            return Err(bad("T", format!("{T} must be positive")));
        }
        if self.needs_ik_seed() && ik_seed.len() != model.n() {
            return Err(bad(
                "ik_seed",
                format!("needs {} entries (one per actual joint), got {}", model.n(), ik_seed.len()),
            ));
        }
        let check_pole = |field: &str, p: Pole| {
            flexarm_timescale::check_pole("double", p.z(T)).map_err(|e| bad(field, format!("{p:?} at T = {T} s: {e}")))
        };
        Ok(match self {
            ControllerSpec::Collocated { pole, static_compensation, precision, .. } => {
                check_pole("controller.pole", *pole)?;
                let config = CollocatedConfig {
                    pole: *pole,
                    static_compensation: *static_compensation,
                    ik: IkOptions::standard(),
                };
                in_precision!(precision, model, |S| Collocated::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::ComputedTorque { s, simplified, precision, .. } => {
                if !(*s < 0.0 && s.is_finite()) {
                    return Err(bad("controller.s", format!("{s} must be negative (a stable pole)")));
                }
                let config = ComputedTorqueConfig { s: *s, simplified: *simplified, ik: IkOptions::standard() };
                in_precision!(precision, model, |S| ComputedTorque::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::Composite { slow, fast, parameters, precision, .. } => {
                let config =
                    CompositeConfig { slow: *slow, fast: *fast, parameters: *parameters, ik: IkOptions::standard() };
                in_precision!(precision, model, |S| Composite::<S>::new(model, &config, T, ik_seed)?)
            }
            ControllerSpec::Adaptive {
                slow,
                fast,
                forgetting,
                p0,
                reset_above,
                pairing,
                excitation,
                precision,
                ..
            } => {
                if !(*forgetting > 0.0 && *forgetting <= 1.0) {
                    return Err(bad("controller.forgetting", format!("{forgetting} must be in (0, 1]")));
                }
                if !(*p0 > 0.0 && p0.is_finite()) {
                    return Err(bad("controller.p0", format!("{p0} must be positive")));
                }
                if !(*reset_above > 0.0) {
                    return Err(bad("controller.reset_above", format!("{reset_above} must be positive")));
                }
                if let Some(a) = excitation
                    && !(a.is_finite() && *a >= 0.0)
                {
                    return Err(bad("controller.excitation", format!("{a} must be a finite amplitude >= 0")));
                }
                let config = AdaptiveConfig {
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
                    Precision::F64 => Box::new(Adaptive::<f64>::new(model, &config, T, None)?),
                    Precision::F32 => Box::new(Adaptive::<f32>::new(model, &config, T, None)?),
                    Precision::Counted => Box::new(Adaptive::<Counted>::new(model, &config, T, None)?),
                }
            }
        })
    }
}
