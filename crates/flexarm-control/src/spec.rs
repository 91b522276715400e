//! The registry: every controller of flexarm as one variant of [`ControllerSpec`] (what a
//! scenario file names) and one arm of [`ControllerSpec::build`], in the scalar the scenario
//! chooses ([`Precision`]).
//!
//! Adding a controller: a file with its law (implementing [`crate::Law`] for any `T: Real`), a
//! variant here, and its arm in `build` (docs/ARCHITECTURE.md, "Adding a controller").

use crate::Controller;
use crate::adaptive::{Adaptive, AdaptiveConfig, Excitation, Pairing, RobustEstimation};
use crate::collocated::{Collocated, CollocatedConfig};
use crate::composite::{Composite, CompositeConfig, ParameterSource};
use crate::computed_torque::{ComputedTorque, ComputedTorqueConfig, ComputedTorqueNe, ComputedTorqueNeConfig};
use crate::fu_adaptive::{ArSelfTuning, ArSelfTuningConfig, Mrac, MracConfig};
use crate::joint_target::Rates;
use crate::near_min_time::{NearMinTime, NearMinTimeConfig};
use crate::nonlinear_decoupled::{DecoupledInput, NonlinearDecoupled, NonlinearDecoupledConfig};
use crate::pd_servo::{Derivative, MotorConstants, PdServo, PdServoConfig, PdServoDesign, Resonance};
use crate::perturbation::{AdaptivePerturbation, AdaptivePerturbationConfig, CovarianceUpdate, Discretisation, Space};
use crate::poles::Pole;
use crate::resolved_motion::{
    ContactCommand, ForceConvergence, HandFeedback, NullSpace, Rmac, RmacConfig, Rmfc, RmfcConfig, Rmrc, RmrcConfig,
};
use crate::scalar::InScalar;
use crate::variable_structure::{VariableStructure, VariableStructureConfig};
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

fn default_servo_pole() -> f64 {
    -20.0
}

fn default_max_condition() -> f64 {
    1e8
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
    /// Fu et al.'s computed torque in Newton-Euler form (5.3-69): one RNEA pass.
    ComputedTorqueNe {
        /// Continuous double pole `s` (1/s): `K_p = s^2`, `K_v = -2s`.
        s: f64,
        /// Where `q_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Fu's PUMA-style joint servo (5.3-27): armature voltages (the plant needs dc motors).
    PdServo {
        /// Natural frequency per joint (rad/s); empty: `omega_r / 2`.
        #[serde(default)]
        omega_n: Vec<f64>,
        /// Damping ratio, `>= 1`.
        zeta: f64,
        /// The motor constants designed with, one per joint.
        motors: Vec<MotorConstants>,
        /// What is known of the structural resonance.
        #[serde(default)]
        resonance: Resonance,
        /// Accept `omega_n > omega_r / 2`.
        #[serde(default)]
        allow_resonance: bool,
        /// Gravity feedforward (5.3-63).
        #[serde(default)]
        gravity_feedforward: bool,
        /// Where the derivative acts.
        #[serde(default)]
        derivative: Derivative,
        /// Set-point period (s), a multiple of `T` (Fu §5.2: 0.028 with `T` = 0.000875).
        #[serde(default)]
        setpoint_period: Option<f64>,
        /// Refuse `T` beyond (5.3-70).
        #[serde(default)]
        sampling_rule: bool,
        /// Where `theta_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Kahn & Roth's near-minimum-time control (5.4-12)-(5.4-16) to a target pose.
    NearMinTime {
        /// Target pose `q_f` (n).
        target: Vec<f64>,
        /// Torque bounds `u_max` (n), N m.
        u_max: Vec<f64>,
        /// Where `q_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Young's variable structure control (5.5-3)-(5.5-7).
    VariableStructure {
        /// Surface slopes `c_i > 0` (n), 1/s.
        c: Vec<f64>,
        /// Declared model-error bounds `rho_i >= 0` in joint acceleration (n), rad/s^2.
        rho: Vec<f64>,
        /// Reaching margins `eta_i > 0` (n), rad/s^2.
        eta: Vec<f64>,
        /// Boundary layer `phi >= 0` (0: the sign function).
        #[serde(default)]
        phi: f64,
        /// Track the reference's rates (an extension; the seed regulates).
        #[serde(default)]
        tracking: bool,
        /// Where `q_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Freund's nonlinear decoupled feedback (5.6-20).
    NonlinearDecoupled {
        /// `alpha_0i > 0` (n).
        alpha0: Vec<f64>,
        /// `alpha_1i > 0` (n).
        alpha1: Vec<f64>,
        /// `lambda_i != 0` (n).
        lambda: Vec<f64>,
        /// The input `w`.
        #[serde(default)]
        input: DecoupledInput,
        /// Where `q_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Whitney's resolved motion rate control (5.7-18), (5.7-23) with a computed-torque joint servo.
    Rmrc {
        /// The weighting `A` of (5.7-23), rows of an n x n symmetric positive definite matrix; empty: identity.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        weighting: Vec<Vec<f64>>,
        /// Damped least squares `lambda >= 0` (0: none).
        #[serde(default)]
        damping: f64,
        /// Hand feedback (an extension; default open loop, as Whitney).
        #[serde(default)]
        feedback: HandFeedback,
        /// Null-space task (beyond the seed).
        #[serde(default)]
        null_space: NullSpace,
        /// The joint servo's double pole (1/s).
        #[serde(default = "default_servo_pole")]
        servo_pole: f64,
        /// Condition number above which a step is degraded.
        #[serde(default = "default_max_condition")]
        max_condition: f64,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Luh, Walker & Paul's resolved motion acceleration control (5.7-36), square tasks.
    Rmac {
        /// Velocity gain `k_1 > 0` (1/s).
        k1: f64,
        /// Position gain `k_2 > 0` (1/s^2).
        k2: f64,
        /// Condition number above which a step is degraded.
        #[serde(default = "default_max_condition")]
        max_condition: f64,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Wu & Paul's resolved motion force control (5.7-37)-(5.7-45).
    Rmfc {
        /// `K_v > 0` of (5.7-41) (1/s).
        kv: f64,
        /// `K_p > 0` of (5.7-41) (1/s^2).
        kp: f64,
        /// The load's mass `m` (kg) of (5.7-43).
        mass: f64,
        /// The load's principal moments `(I_xx, I_yy, I_zz)` (kg m^2).
        inertia: (f64, f64, f64),
        /// Force convergence (5.7-45); `None`: plain (5.7-44).
        #[serde(default)]
        convergence: Option<ForceConvergence>,
        /// A commanded contact force along a surface normal (an extension).
        #[serde(default)]
        contact: Option<ContactCommand>,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Dubowsky & DesForges' model-referenced adaptive control (5.8-1)-(5.8-8).
    Mrac {
        /// Model natural frequencies `omega_n > 0` (n), rad/s.
        omega_n: Vec<f64>,
        /// Model damping ratios `zeta > 0` (n).
        zeta: Vec<f64>,
        /// Weights `(k_0, k_1, k_2)` of (5.8-4), not all zero.
        weights: (f64, f64, f64),
        /// Adaptation rate `mu > 0`.
        rate: f64,
        /// Where `x_dot` comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        rates: Rates,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Koivo & Guo's autoregressive self-tuning control (5.8-9)-(5.8-17).
    ArSelfTuning {
        /// AR order `n >= 1`.
        order: usize,
        /// Forgetting factor `mu` in (0, 1].
        forgetting: f64,
        /// Initial covariance `P_0 = p0 I`.
        p0: f64,
        /// Effort weights `gamma_i >= 0` (n).
        gamma: Vec<f64>,
        /// Declared excitation amplitude (N m), or none.
        #[serde(default)]
        excitation: Option<f64>,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Lee & Chung's adaptive perturbation control (5.8-18)-(5.8-39), on a rigid design model.
    AdaptivePerturbation {
        /// Weighting factor `rho` in (0, 1) (5.8-34).
        forgetting: f64,
        /// `P(0) = alpha I`, `alpha > 0` (5.8-35).
        alpha: f64,
        /// Diagonal of `Q >= 0` (2n), not all zero (5.8-38).
        q: Vec<f64>,
        /// Diagonal of `R > 0` (n) (5.8-38).
        r: Vec<f64>,
        /// How `F(0)`, `G(0)` are discretised ((5.8-36)/(5.8-37) printed, series, exact).
        #[serde(default)]
        discretisation: Discretisation,
        /// Which covariance update (5.8-33): with the `1/rho` of forgetting, or as printed.
        #[serde(default)]
        covariance: CovarianceUpdate,
        /// Declared dither amplitude added to the feedback torque (N m), or none.
        #[serde(default)]
        dither: Option<f64>,
        /// An extension: identify `dx(k+1) = F dx + G du + b` (see `AdaptivePerturbationConfig::affine`).
        #[serde(default, skip_serializing_if = "is_default")]
        affine: bool,
        /// Scalar of the controller's arithmetic.
        #[serde(default, skip_serializing_if = "is_default")]
        precision: Precision,
    },
    /// Lee & Chung's resolved motion adaptive control (§5.8.4): the same identification and
    /// one-step law on the hand state (p, Phi, v, Omega) (5.8-46) of a square task, the N-E
    /// feedforward on the joint reference resolved from the hand set points (5.7-11), (5.7-14).
    ResolvedMotionAdaptive {
        /// Weighting factor `rho` in (0, 1) (5.8-34).
        forgetting: f64,
        /// `P(0) = alpha I`, `alpha > 0` (5.8-35).
        alpha: f64,
        /// Diagonal of `Q >= 0` (2n), not all zero (5.8-38).
        q: Vec<f64>,
        /// Diagonal of `R > 0` (n) (5.8-38).
        r: Vec<f64>,
        /// How `F(0)`, `G(0)` are discretised ((5.8-36)/(5.8-37) printed, series, exact).
        #[serde(default)]
        discretisation: Discretisation,
        /// Which covariance update (5.8-33): with the `1/rho` of forgetting, or as printed.
        #[serde(default)]
        covariance: CovarianceUpdate,
        /// Declared dither amplitude added to the feedback torque (N m), or none.
        #[serde(default)]
        dither: Option<f64>,
        /// An extension: identify `dx(k+1) = F dx + G du + b` (see `AdaptivePerturbationConfig::affine`).
        #[serde(default, skip_serializing_if = "is_default")]
        affine: bool,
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
        /// The robust variants of the estimator (filtered regression, dead zone, projection,
        /// bounded covariance); absent: the paper's estimator.
        #[serde(default, skip_serializing_if = "is_default")]
        robust: RobustEstimation,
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

/// Refuses a start pose (the IK seed) where the task Jacobian is rank-deficient: condition number
/// of `N N^T` above `max_condition`.
fn check_start_rank(model: &Model, seed: &[f64], max_condition: f64) -> Result<(), ControlError> {
    let (n, dim) = (model.n(), model.task_space().dim());
    let mut data = flexarm_dynamics::Data::<f64>::new(model);
    let mut x = nalgebra::DVector::zeros(model.nv());
    x.rows_mut(0, n).copy_from_slice(seed);
    let J = flexarm_dynamics::jacobian(model, &mut data, &x).view((0, 0), (dim, n)).clone_owned();
    let M = &J * J.transpose();
    let mut lu = flexarm_numeric::Lu::new(dim);
    let cond = if lu.factor(&M) { flexarm_numeric::one_norm(&M) * lu.inverse_one_norm() } else { f64::INFINITY };
    if !(cond <= max_condition) {
        return Err(bad(
            "ik_seed",
            format!(
                "the task Jacobian is rank-deficient at the start pose {seed:?} (condition number of N N^T {cond:.3e} > {max_condition:.1e})"
            ),
        ));
    }
    Ok(())
}

/// Checks a per-joint list: `n` finite entries, each passing `ok` (described by `what`).
fn per_joint(field: &str, v: &[f64], n: usize, ok: impl Fn(f64) -> bool, what: &str) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(bad(field, format!("needs {n} entries (one per actual joint), has {}", v.len())));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !(x.is_finite() && ok(**x))) {
        return Err(bad(field, format!("entry {i} = {x} must be finite and {what}")));
    }
    Ok(())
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
            ControllerSpec::ComputedTorqueNe { .. }
            | ControllerSpec::PdServo { .. }
            | ControllerSpec::NearMinTime { .. }
            | ControllerSpec::VariableStructure { .. }
            | ControllerSpec::NonlinearDecoupled { .. }
            | ControllerSpec::Rmrc { .. }
            | ControllerSpec::Rmac { .. }
            | ControllerSpec::Rmfc { .. }
            | ControllerSpec::Mrac { .. }
            | ControllerSpec::ArSelfTuning { .. }
            | ControllerSpec::AdaptivePerturbation { .. }
            | ControllerSpec::ResolvedMotionAdaptive { .. } => &[],
        }
    }

    /// The scalar the controller computes in.
    pub fn precision(&self) -> Precision {
        match self {
            ControllerSpec::Collocated { precision, .. }
            | ControllerSpec::ComputedTorque { precision, .. }
            | ControllerSpec::Composite { precision, .. }
            | ControllerSpec::Adaptive { precision, .. }
            | ControllerSpec::ComputedTorqueNe { precision, .. }
            | ControllerSpec::PdServo { precision, .. }
            | ControllerSpec::NearMinTime { precision, .. }
            | ControllerSpec::VariableStructure { precision, .. }
            | ControllerSpec::NonlinearDecoupled { precision, .. }
            | ControllerSpec::Rmrc { precision, .. }
            | ControllerSpec::Rmac { precision, .. }
            | ControllerSpec::Rmfc { precision, .. }
            | ControllerSpec::Mrac { precision, .. }
            | ControllerSpec::ArSelfTuning { precision, .. }
            | ControllerSpec::AdaptivePerturbation { precision, .. }
            | ControllerSpec::ResolvedMotionAdaptive { precision, .. } => *precision,
        }
    }

    /// The same controller computing in `p`.
    pub fn with_precision(&self, p: Precision) -> ControllerSpec {
        let mut s = self.clone();
        match &mut s {
            ControllerSpec::Collocated { precision, .. }
            | ControllerSpec::ComputedTorque { precision, .. }
            | ControllerSpec::Composite { precision, .. }
            | ControllerSpec::Adaptive { precision, .. }
            | ControllerSpec::ComputedTorqueNe { precision, .. }
            | ControllerSpec::PdServo { precision, .. }
            | ControllerSpec::NearMinTime { precision, .. }
            | ControllerSpec::VariableStructure { precision, .. }
            | ControllerSpec::NonlinearDecoupled { precision, .. }
            | ControllerSpec::Rmrc { precision, .. }
            | ControllerSpec::Rmac { precision, .. }
            | ControllerSpec::Rmfc { precision, .. }
            | ControllerSpec::Mrac { precision, .. }
            | ControllerSpec::ArSelfTuning { precision, .. }
            | ControllerSpec::AdaptivePerturbation { precision, .. }
            | ControllerSpec::ResolvedMotionAdaptive { precision, .. } => *precision = p,
        }
        s
    }

    /// Whether the controller needs the IK seed (it resolves `q^d` or its parameters by inverse kinematics).
    pub fn needs_ik_seed(&self) -> bool {
        !matches!(self, ControllerSpec::Adaptive { .. } | ControllerSpec::NearMinTime { .. })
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
            ControllerSpec::ComputedTorqueNe { s, rates, precision } => {
                if !(*s < 0.0 && s.is_finite()) {
                    return Err(bad("controller.s", format!("{s} must be negative (a stable pole)")));
                }
                let config = ComputedTorqueNeConfig { s: *s, rates: *rates };
                in_precision!(precision, model, |S| ComputedTorqueNe::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::PdServo {
                omega_n,
                zeta,
                motors,
                resonance,
                allow_resonance,
                gravity_feedforward,
                derivative,
                setpoint_period,
                sampling_rule,
                rates,
                precision,
            } => {
                let config = PdServoConfig {
                    omega_n: omega_n.clone(),
                    zeta: *zeta,
                    motors: motors.clone(),
                    resonance: resonance.clone(),
                    allow_resonance: *allow_resonance,
                    gravity_feedforward: *gravity_feedforward,
                    derivative: *derivative,
                    setpoint_period: *setpoint_period,
                    sampling_rule: *sampling_rule,
                    rates: *rates,
                };
                let design = PdServoDesign::new(model, &config, T, ik_seed)
                    .map_err(|(f, r)| bad(&if f == "T" { f } else { format!("controller.{f}") }, r))?;
                in_precision!(precision, model, |S| PdServo::<S>::new(model, &config, design.clone(), T, ik_seed))
            }
            ControllerSpec::NearMinTime { target, u_max, rates, precision } => {
                let n = model.n();
                per_joint("controller.target", target, n, |_| true, "finite")?;
                per_joint("controller.u_max", u_max, n, |v| v > 0.0, "positive")?;
                let (_, g) = NearMinTime::<f64>::linearisation(model, target);
                for i in 0..n {
                    if g[i].abs() >= u_max[i] {
                        return Err(bad(
                            "controller.u_max",
                            format!(
                                "joint {i}: |c_i| = |g_i(q_f)| = {:.4} N m is not below u_max = {} N m: the arm cannot hold the target (5.4-16)",
                                g[i].abs(),
                                u_max[i]
                            ),
                        ));
                    }
                }
                let config = NearMinTimeConfig { target: target.clone(), u_max: u_max.clone(), rates: *rates };
                in_precision!(precision, model, |S| NearMinTime::<S>::new(model, &config, T))
            }
            ControllerSpec::VariableStructure { c, rho, eta, phi, tracking, rates, precision } => {
                let n = model.n();
                per_joint("controller.c", c, n, |v| v > 0.0, "positive")?;
                per_joint("controller.rho", rho, n, |v| v >= 0.0, ">= 0")?;
                per_joint("controller.eta", eta, n, |v| v > 0.0, "positive")?;
                if !(*phi >= 0.0 && phi.is_finite()) {
                    return Err(bad("controller.phi", format!("{phi} must be finite and >= 0")));
                }
                let config = VariableStructureConfig {
                    c: c.clone(),
                    rho: rho.clone(),
                    eta: eta.clone(),
                    phi: *phi,
                    tracking: *tracking,
                    rates: *rates,
                };
                in_precision!(precision, model, |S| VariableStructure::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::NonlinearDecoupled { alpha0, alpha1, lambda, input, rates, precision } => {
                let n = model.n();
                per_joint("controller.alpha0", alpha0, n, |v| v > 0.0, "positive")?;
                per_joint("controller.alpha1", alpha1, n, |v| v > 0.0, "positive")?;
                per_joint("controller.lambda", lambda, n, |v| v != 0.0, "non-zero")?;
                let config = NonlinearDecoupledConfig {
                    alpha0: alpha0.clone(),
                    alpha1: alpha1.clone(),
                    lambda: lambda.clone(),
                    input: *input,
                    rates: *rates,
                };
                in_precision!(precision, model, |S| NonlinearDecoupled::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::Rmrc { weighting, damping, feedback, null_space, servo_pole, max_condition, precision } => {
                let (n, dim) = (model.n(), model.task_space().dim());
                if dim > n {
                    return Err(bad(
                        "controller",
                        format!(
                            "resolved motion needs at least as many joints as task coordinates: the task has {dim}, the arm {n}"
                        ),
                    ));
                }
                let A = if weighting.is_empty() {
                    None
                } else {
                    if weighting.len() != n || weighting.iter().any(|r| r.len() != n) {
                        return Err(bad("controller.weighting", format!("needs {n} rows of {n} entries")));
                    }
                    let A = nalgebra::DMatrix::from_fn(n, n, |r, c| weighting[r][c]);
                    let sym = (0..n)
                        .all(|r| (0..n).all(|c| (A[(r, c)] - A[(c, r)]).abs() <= 1e-12 * (1.0 + A[(r, c)].abs())));
                    if !sym || A.iter().any(|v| !v.is_finite()) || A.clone().cholesky().is_none() {
                        return Err(bad("controller.weighting", "must be symmetric positive definite (5.7-23)".into()));
                    }
                    Some(A)
                };
                if !(*damping >= 0.0 && damping.is_finite()) {
                    return Err(bad("controller.damping", format!("{damping} must be finite and >= 0")));
                }
                match feedback {
                    HandFeedback::Open => {}
                    HandFeedback::Commanded { gain } | HandFeedback::Measured { gain } => {
                        if !(*gain >= 0.0 && gain.is_finite()) {
                            return Err(bad("controller.feedback", format!("gain {gain} must be finite and >= 0")));
                        }
                    }
                }
                match null_space {
                    NullSpace::None => {}
                    NullSpace::RestPosture { rest, gain } => {
                        per_joint("controller.null_space", rest, n, |_| true, "finite")?;
                        if !(*gain >= 0.0 && gain.is_finite()) {
                            return Err(bad("controller.null_space", format!("gain {gain} must be finite and >= 0")));
                        }
                    }
                    NullSpace::JointLimits { lower, upper, gain } => {
                        per_joint("controller.null_space", lower, n, |_| true, "finite")?;
                        per_joint("controller.null_space", upper, n, |_| true, "finite")?;
                        if let Some(i) = (0..n).find(|&i| !(upper[i] > lower[i])) {
                            return Err(bad(
                                "controller.null_space",
                                format!("joint {i}: upper limit must exceed the lower"),
                            ));
                        }
                        if !(*gain >= 0.0 && gain.is_finite()) {
                            return Err(bad("controller.null_space", format!("gain {gain} must be finite and >= 0")));
                        }
                    }
                }
                if !(*servo_pole < 0.0 && servo_pole.is_finite()) {
                    return Err(bad("controller.servo_pole", format!("{servo_pole} must be negative (a stable pole)")));
                }
                if !(*max_condition > 1.0) {
                    return Err(bad("controller.max_condition", format!("{max_condition} must exceed 1")));
                }
                check_start_rank(model, ik_seed, *max_condition)?;
                let config = RmrcConfig {
                    weighting: A,
                    damping: *damping,
                    feedback: *feedback,
                    null_space: null_space.clone(),
                    servo_pole: *servo_pole,
                    max_condition: *max_condition,
                };
                in_precision!(precision, model, |S| Rmrc::<S>::new(model, &config, T))
            }
            ControllerSpec::Rmac { k1, k2, max_condition, precision } => {
                let (n, dim) = (model.n(), model.task_space().dim());
                if dim != n {
                    return Err(bad(
                        "controller",
                        format!(
                            "RMAC (5.7-36) inverts N: it needs a square task, here {dim} coordinates for {n} joints"
                        ),
                    ));
                }
                for (f, v) in [("controller.k1", k1), ("controller.k2", k2)] {
                    if !(*v > 0.0 && v.is_finite()) {
                        return Err(bad(f, format!("{v} must be positive (5.7-32)")));
                    }
                }
                if !(*max_condition > 1.0) {
                    return Err(bad("controller.max_condition", format!("{max_condition} must exceed 1")));
                }
                check_start_rank(model, ik_seed, *max_condition)?;
                let config = RmacConfig { k1: *k1, k2: *k2, max_condition: *max_condition };
                in_precision!(precision, model, |S| Rmac::<S>::new(model, &config, T))
            }
            ControllerSpec::Rmfc { kv, kp, mass, inertia, convergence, contact, precision } => {
                for (f, v) in [("controller.kv", kv), ("controller.kp", kp)] {
                    if !(*v > 0.0 && v.is_finite()) {
                        return Err(bad(f, format!("{v} must be positive (5.7-42)")));
                    }
                }
                if !(*mass > 0.0 && mass.is_finite()) {
                    return Err(bad("controller.mass", format!("{mass} must be positive (5.7-43)")));
                }
                let I = [inertia.0, inertia.1, inertia.2];
                if I.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
                    return Err(bad(
                        "controller.inertia",
                        format!("{inertia:?}: each moment must be positive (5.7-43)"),
                    ));
                }
                if let Some(fc) = convergence {
                    if !(fc.threshold >= 0.0 && fc.threshold.is_finite()) {
                        return Err(bad(
                            "controller.convergence.threshold",
                            format!("{} must be finite and >= 0", fc.threshold),
                        ));
                    }
                    if fc.iterations == 0 {
                        return Err(bad("controller.convergence.iterations", "N must be at least 1 (5.7-45)".into()));
                    }
                }
                if let Some(c) = contact {
                    let nn = [c.normal.0, c.normal.1, c.normal.2];
                    if !(nn.iter().all(|v| v.is_finite()) && nn.iter().any(|v| *v != 0.0)) {
                        return Err(bad(
                            "controller.contact.normal",
                            format!("{:?} must be finite and non-zero", c.normal),
                        ));
                    }
                    if !(c.force > 0.0 && c.force.is_finite()) {
                        return Err(bad("controller.contact.force", format!("{} must be positive", c.force)));
                    }
                    if convergence.is_none() {
                        return Err(bad(
                            "controller.convergence",
                            "a contact force needs force convergence (the sensor closes the force loop)".into(),
                        ));
                    }
                }
                let config = RmfcConfig {
                    kv: *kv,
                    kp: *kp,
                    mass: *mass,
                    inertia: I,
                    convergence: *convergence,
                    contact: *contact,
                };
                in_precision!(precision, model, |S| Rmfc::<S>::new(model, &config, T))
            }
            ControllerSpec::Mrac { omega_n, zeta, weights, rate, rates, precision } => {
                let n = model.n();
                per_joint("controller.omega_n", omega_n, n, |v| v > 0.0, "positive")?;
                per_joint("controller.zeta", zeta, n, |v| v > 0.0, "positive")?;
                let k = [weights.0, weights.1, weights.2];
                if k.iter().any(|v| !v.is_finite()) || k.iter().all(|v| *v == 0.0) {
                    return Err(bad("controller.weights", format!("{weights:?}: finite and not all zero (5.8-4)")));
                }
                if !(*rate > 0.0 && rate.is_finite()) {
                    return Err(bad("controller.rate", format!("{rate} must be positive")));
                }
                let config = MracConfig {
                    omega_n: omega_n.clone(),
                    zeta: zeta.clone(),
                    weights: *weights,
                    rate: *rate,
                    rates: *rates,
                };
                in_precision!(precision, model, |S| Mrac::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::ArSelfTuning { order, forgetting, p0, gamma, excitation, precision } => {
                let n = model.n();
                if *order == 0 {
                    return Err(bad("controller.order", "the AR order must be at least 1 (5.8-9)".into()));
                }
                if !(*forgetting > 0.0 && *forgetting <= 1.0) {
                    return Err(bad("controller.forgetting", format!("mu = {forgetting} must be in (0, 1] (5.8-14)")));
                }
                if !(*p0 > 0.0 && p0.is_finite()) {
                    return Err(bad("controller.p0", format!("{p0} must be positive")));
                }
                per_joint("controller.gamma", gamma, n, |v| v >= 0.0, ">= 0 (5.8-16)")?;
                if let Some(a) = excitation
                    && !(a.is_finite() && *a >= 0.0)
                {
                    return Err(bad("controller.excitation", format!("{a} must be a finite amplitude >= 0")));
                }
                let config = ArSelfTuningConfig {
                    order: *order,
                    forgetting: *forgetting,
                    p0: *p0,
                    gamma: gamma.clone(),
                    excitation: *excitation,
                };
                in_precision!(precision, model, |S| ArSelfTuning::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::AdaptivePerturbation {
                forgetting,
                alpha,
                q,
                r,
                discretisation,
                covariance,
                dither,
                affine,
                precision,
            }
            | ControllerSpec::ResolvedMotionAdaptive {
                forgetting,
                alpha,
                q,
                r,
                discretisation,
                covariance,
                dither,
                affine,
                precision,
            } => {
                let n = model.n();
                let space = if matches!(self, ControllerSpec::ResolvedMotionAdaptive { .. }) {
                    Space::Hand
                } else {
                    Space::Joint
                };
                if space == Space::Hand {
                    let ts = model.task_space();
                    if ts.dim() != n || ts == flexarm_model::TaskSpace::PositionYawPitch {
                        return Err(bad(
                            "controller",
                            format!(
                                "resolved motion adaptive control needs a square task (dim = n = {n}) with the hand state (5.8-46); the task {ts:?} has dim {}",
                                ts.dim()
                            ),
                        ));
                    }
                    check_start_rank(model, ik_seed, 1e8)?;
                }
                if model.m() != 0 {
                    return Err(bad(
                        "controller_model",
                        format!(
                            "adaptive perturbation identifies the [q; q_dot] map of a rigid design model; this one has {} fictitious joints",
                            model.m()
                        ),
                    ));
                }
                if !(*forgetting > 0.0 && *forgetting < 1.0) {
                    return Err(bad("controller.forgetting", format!("rho = {forgetting} must be in (0, 1) (5.8-34)")));
                }
                if !(*alpha > 0.0 && alpha.is_finite()) {
                    return Err(bad(
                        "controller.alpha",
                        format!("P(0) = alpha I needs alpha > 0, not {alpha} (5.8-35)"),
                    ));
                }
                per_joint("controller.q", q, 2 * n, |v| v >= 0.0, ">= 0 (Q positive semidefinite, 5.8-38)").map_err(
                    |e| match e {
                        ControlError::BadField { field, reason } => ControlError::BadField {
                            field,
                            reason: reason.replace("one per actual joint", "2n: positions then rates"),
                        },
                        e => e,
                    },
                )?;
                if q.iter().all(|v| *v == 0.0) {
                    return Err(bad("controller.q", "Q = 0 asks for no feedback at all (5.8-38)".into()));
                }
                per_joint("controller.r", r, n, |v| v > 0.0, "> 0 (R positive definite, 5.8-38)")?;
                if let Some(a) = dither
                    && !(a.is_finite() && *a >= 0.0)
                {
                    return Err(bad("controller.dither", format!("{a} must be a finite amplitude >= 0")));
                }
                let config = AdaptivePerturbationConfig {
                    forgetting: *forgetting,
                    alpha: *alpha,
                    q: q.clone(),
                    r: r.clone(),
                    discretisation: *discretisation,
                    covariance: *covariance,
                    dither: *dither,
                    affine: *affine,
                    space,
                };
                in_precision!(precision, model, |S| AdaptivePerturbation::<S>::new(model, &config, T, ik_seed))
            }
            ControllerSpec::Composite { slow, fast, parameters, precision, .. } => {
                check_pole("controller.slow", *slow)?;
                check_pole("controller.fast", *fast)?;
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
                robust,
                precision,
                ..
            } => {
                check_robust(robust, T)?;
                check_pole("controller.slow", *slow)?;
                check_pole("controller.fast", *fast)?;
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
                    robust: *robust,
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

/// The robust estimator's fields, each refusal naming `controller.robust.<field>`.
fn check_robust(r: &RobustEstimation, T: f64) -> Result<(), ControlError> {
    if let Some(f) = &r.filter {
        f.pole_at(T).map_err(|reason| bad("controller.robust.filter", format!("{f:?}: {reason}")))?;
    }
    if !(r.noise_std >= 0.0 && r.noise_std.is_finite()) {
        return Err(bad("controller.robust.noise_std", format!("{} must be a finite std >= 0", r.noise_std)));
    }
    if !(r.dead_zone >= 0.0 && r.dead_zone.is_finite()) {
        return Err(bad("controller.robust.dead_zone", format!("{} must be a finite multiple >= 0", r.dead_zone)));
    }
    if r.dead_zone > 0.0 && r.noise_std == 0.0 {
        return Err(bad(
            "controller.robust.dead_zone",
            "a dead zone needs the declared noise level `noise_std` > 0".into(),
        ));
    }
    if let Some(p) = r.projection
        && !(p > 0.0 && p.is_finite())
    {
        return Err(bad(
            "controller.robust.projection",
            format!("{p}: the box must have a positive finite half-width (an empty set otherwise)"),
        ));
    }
    if let Some(c) = r.max_trace
        && !(c > 0.0 && c.is_finite())
    {
        return Err(bad("controller.robust.max_trace", format!("{c} must be positive and finite")));
    }
    Ok(())
}
