//! The registry: every controller of flexarm as one line of `registry!` naming its config (what
//! a scenario file names), in the scalar the scenario chooses ([`Precision`]).
//!
//! A controller is its config: each `*Config` is the serde type of its fields, with their defaults,
//! and implements [`ControllerConfig`] beside them in the controller's file: `validate` (every
//! refusal names `controller.<field>`), `needs` (what the law reads, checked at load) and `build`.
//! Adding a controller: that file and one line here (docs/ARCHITECTURE.md, "Adding a controller").

mod check;
mod form;
mod registry;

use registry::registry;

pub(crate) use check::{amplitude, bad, in_precision, per_joint, pole, positive, start_rank};

use crate::adaptive::AdaptiveConfig;
use crate::collocated::CollocatedConfig;
use crate::composite::CompositeConfig;
use crate::computed_torque::{ComputedTorqueConfig, ComputedTorqueNeConfig};
use crate::fu_adaptive::{ArSelfTuningConfig, MracConfig};
use crate::near_min_time::NearMinTimeConfig;
use crate::nonlinear_decoupled::NonlinearDecoupledConfig;
use crate::pd_servo::PdServoConfig;
use crate::perturbation::{AdaptivePerturbationConfig, ResolvedMotionAdaptiveConfig};
use crate::resolved_motion::{RmacConfig, RmfcConfig, RmrcConfig};
use crate::variable_structure::VariableStructureConfig;
use crate::{Command, Controller, Law};
use flexarm_model::Model;
use flexarm_timescale::TimescaleError;
use serde::de::{DeserializeOwned, EnumAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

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

/// What a law reads and commands beyond the measurement `(q, delta, p)` and the task reference,
/// declared by its config before anything is built: the loader checks each against the scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    /// The IK seed: the law solves inverse kinematics (its joint reference or its parameters).
    pub ik_seed: bool,
    /// The joint reference [`crate::Desired::joint`], resolved along a task path at load.
    pub joint_reference: bool,
    /// The wrist force/torque sensor ([`crate::Measurement::wrench`]).
    pub force_sensor: bool,
    /// An environment to push on (a commanded contact force).
    pub environment: bool,
    /// What the output means (armature voltages need dc motors in the plant).
    pub command: Command,
}

/// A controller's config: its fields (the serde type a scenario names), their checks, what the
/// law reads, and how it is built in each scalar.
pub trait ControllerConfig: Clone + core::fmt::Debug + PartialEq + Serialize + DeserializeOwned {
    /// Whether a scenario may write `ik_seed` inside this variant (the older place of the seed).
    const LEGACY_IK_SEED: bool = false;
    /// What the law reads and commands.
    fn needs(&self) -> Needs;
    /// Checks every field against the model and the period `T`; a refusal names its field.
    fn validate(&self, model: &Model, T: f64, ik_seed: &[f64]) -> Result<(), ControlError>;
    /// The slow and fast double poles of a two-time-scale design (3.9), (3.13), for the laws that
    /// place them (composite and adaptive); `None` for the rest.
    fn slow_fast_poles(&self) -> Option<(crate::poles::Pole, crate::poles::Pole)> {
        None
    }
    /// Builds the validated controller in the scalar `precision`.
    fn build(
        &self,
        model: &Model,
        T: f64,
        ik_seed: &[f64],
        precision: Precision,
    ) -> Result<Box<dyn Law<f64>>, ControlError>;
    /// The law's name in reports (a trace's `controller`, the comparison table's key) when the
    /// config selects a variant of the law (`collocated_static`, `rmrc_redundant`); `None` (the
    /// default) names it by its kind in snake_case (`PdServo` is `pd_servo`).
    fn variant_name(&self, _model: &Model) -> Option<&'static str> {
        None
    }
}

/// `PdServo` -> `pd_servo`: a kind's name in reports.
pub(crate) fn snake_case(kind: &str) -> String {
    let mut out = String::with_capacity(kind.len() + 4);
    for (i, c) in kind.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_lowercase());
    }
    out
}

registry! {
    /// Collocated rigid-model control (5.3)-(5.4), optionally with static compensation (Bodur & Sezer §5.2).
    Collocated(CollocatedConfig),
    /// Fu et al.'s computed torque (5.3-65) on the rigid model, a baseline.
    ComputedTorque(ComputedTorqueConfig),
    /// Fu et al.'s computed torque in Newton-Euler form (5.3-69): one RNEA pass.
    ComputedTorqueNe(ComputedTorqueNeConfig),
    /// Fu's PUMA-style joint servo (5.3-27): armature voltages (the plant needs dc motors).
    PdServo(PdServoConfig),
    /// Kahn & Roth's near-minimum-time control (5.4-12)-(5.4-16) to a target pose.
    NearMinTime(NearMinTimeConfig),
    /// Young's variable structure control (5.5-3)-(5.5-7).
    VariableStructure(VariableStructureConfig),
    /// Freund's nonlinear decoupled feedback (5.6-20).
    NonlinearDecoupled(NonlinearDecoupledConfig),
    /// Whitney's resolved motion rate control (5.7-18), (5.7-23) with a computed-torque joint servo.
    Rmrc(RmrcConfig),
    /// Luh, Walker & Paul's resolved motion acceleration control (5.7-36), square tasks.
    Rmac(RmacConfig),
    /// Wu & Paul's resolved motion force control (5.7-37)-(5.7-45).
    Rmfc(RmfcConfig),
    /// Dubowsky & DesForges' model-referenced adaptive control (5.8-1)-(5.8-8).
    Mrac(MracConfig),
    /// Koivo & Guo's autoregressive self-tuning control (5.8-9)-(5.8-17).
    ArSelfTuning(ArSelfTuningConfig),
    /// Lee & Chung's adaptive perturbation control (5.8-18)-(5.8-39), on a rigid design model.
    AdaptivePerturbation(AdaptivePerturbationConfig),
    /// Lee & Chung's resolved motion adaptive control (§5.8.4) on the hand state (5.8-46).
    ResolvedMotionAdaptive(ResolvedMotionAdaptiveConfig),
    /// Non-collocated composite control (3.10) + (3.15) with calculated parameters.
    Composite(CompositeConfig),
    /// Adaptive self-tuning control (4.7) + (4.8) with RLS (4.5)-(4.6).
    Adaptive(AdaptiveConfig),
    /// A toy joint PD with gravity feedforward: the test of adding a controller (test-only feature).
    #[cfg(feature = "toy-controller")]
    Toy(crate::toy::ToyConfig),
}

/// A controller as a scenario names it: the law and its config, the scalar it computes in, and the
/// IK seed written in the variant (the older place; the scenario's own `ik_seed` is preferred).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// The law and its parameters.
    pub law: LawConfig,
    /// The scalar of the controller's arithmetic.
    pub precision: Precision,
    /// The IK seed written in the variant (empty if none).
    pub ik_seed: Vec<f64>,
}

impl Serialize for ControllerSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let common = form::Common { precision: self.precision, ik_seed: self.ik_seed.clone() };
        self.law.serialize_with(&common, s)
    }
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ControllerSpec, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ControllerSpec;
            fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                f.write_str("a controller, e.g. Adaptive(...)")
            }
            fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<ControllerSpec, A::Error> {
                read_variant(data)
            }
        }
        d.deserialize_enum("ControllerSpec", LawConfig::KINDS, V)
    }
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

impl ControllerSpec {
    /// `law` in f64, without a seed in the variant.
    pub fn new(law: LawConfig) -> ControllerSpec {
        ControllerSpec { law, precision: Precision::F64, ik_seed: Vec::new() }
    }

    /// The IK seed written in the variant (the older place; empty if none).
    pub fn ik_seed(&self) -> &[f64] {
        &self.ik_seed
    }

    /// The scalar the controller computes in.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The same controller computing in `p`.
    pub fn with_precision(&self, p: Precision) -> ControllerSpec {
        ControllerSpec { precision: p, ..self.clone() }
    }

    /// The controller's name as a scenario writes it (`Adaptive`, `Rmfc`, ...).
    pub fn kind(&self) -> &'static str {
        self.law.kind()
    }

    /// What the law reads and commands (see [`Needs`]).
    pub fn needs(&self) -> Needs {
        self.law.needs()
    }

    /// Whether the controller needs the IK seed (it resolves `q^d` or its parameters by inverse kinematics).
    pub fn needs_ik_seed(&self) -> bool {
        self.needs().ik_seed
    }

    /// Checks the period, the seed and every field of the config, without building.
    pub fn validate(&self, model: &Model, T: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
        if !(T.is_finite() && T > 0.0) {
            return Err(bad("T", format!("{T} must be positive")));
        }
        if self.needs_ik_seed() && ik_seed.len() != model.n() {
            return Err(bad(
                "ik_seed",
                format!("needs {} entries (one per actual joint), got {}", model.n(), ik_seed.len()),
            ));
        }
        self.law.validate(model, T, ik_seed)
    }

    /// Builds the controller for `model` at sampling period `T` (s); `ik_seed` (n entries) chooses
    /// the arm's branch for the controllers that solve inverse kinematics.
    ///
    /// ```
    /// use flexarm_control::{ControlError, ControllerSpec, LawConfig, adaptive::AdaptiveConfig};
    ///
    /// let model = flexarm_model::sample::bodur_sezer_2link();
    /// let spec = ControllerSpec::new(LawConfig::Adaptive(AdaptiveConfig::bodur_sezer_1993()));
    /// let controller = spec.build(&model, 0.005, &[0.0, 1.0])?;
    /// assert_eq!((controller.name(), controller.period()), ("adaptive", 0.005));
    /// // A bad period is refused with the field named.
    /// let err = spec.build(&model, -0.005, &[0.0, 1.0]).err().expect("a negative period");
    /// assert_eq!(err.to_string(), "controller field T: -0.005 must be positive");
    /// # Ok::<(), ControlError>(())
    /// ```
    pub fn build(&self, model: &Model, T: f64, ik_seed: &[f64]) -> Result<Box<dyn Controller>, ControlError> {
        self.validate(model, T, ik_seed)?;
        self.law.build_in(model, T, ik_seed, self.precision)
    }
}

#[cfg(test)]
mod tests {
    use super::snake_case;

    #[test]
    fn a_kind_is_named_in_snake_case() {
        for (kind, name) in [
            ("PdServo", "pd_servo"),
            ("ComputedTorqueNe", "computed_torque_ne"),
            ("Rmrc", "rmrc"),
            ("ArSelfTuning", "ar_self_tuning"),
            ("ResolvedMotionAdaptive", "resolved_motion_adaptive"),
        ] {
            assert_eq!(snake_case(kind), name);
        }
    }
}
