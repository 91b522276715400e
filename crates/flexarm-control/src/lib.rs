#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! Controllers of flexible manipulators, Bodur & Sezer (1993) §§3-5.
//!
//! Every controller implements [`Controller`]: once per sampling period `T` it takes the sample
//! index, the [`Measurement`] `(q_k, delta_k, p_k, q_dot_k)` and the [`Desired`] end points (and
//! joint reference), and writes the actuator torque into a buffer it owns. Construction
//! allocates; a step never does. A law is written once, generic over the scalar ([`Law`]), and
//! runs in f64, f32 or the counting scalar ([`Precision`]); a [`Controller`] is a `Law<f64>`
//! (one trait, not two copies of its methods).
//!
//! Timing convention. The discrete model (2.7) uses backward differences: the torque `tau_k`
//! held over `[t_(k-1), t_k)` moves the arm from `p_(k-1)` to `p_k`. A controller stepping at
//! sample `k` (measurement `p_k`) therefore computes the paper's `tau_(k+1)`: with the paper's
//! indices shifted by one, `Delta^2 p^d_(k+1)`, `e_k` and `e_(k-1)` enter the law. The error
//! recursions (3.13), (5.5) then hold with the placed poles.
//!
//! Without the default `std` feature the crate is `#![no_std]` and holds only what a real-time
//! target needs: the [`Controller`] trait and its types, [`poles`], and the model-free
//! [`adaptive::AdaptiveCore`] (estimator + laws (4.7)-(4.8)); it allocates at construction only.
//!
//! - [`spec`]: the registry: one line per controller naming its config ([`LawConfig`]), the
//!   scenario's [`ControllerSpec`] (law, scalar, older IK seed), [`ControllerConfig`] (each config's
//!   `validate`, `needs` and `build`, in the controller's file) and [`Needs`].
//! - [`collocated`]: the rigid-model joint-space law (5.3)-(5.4), optionally with static compensation (§5.2).
//! - [`composite`]: the non-collocated two-time-scale law (3.10) + (3.15) with calculated parameters.
//! - [`adaptive`]: the self-tuning law (4.7) + (4.8) with recursive least squares (§4).
//! - [`computed_torque`]: Fu et al.'s computed torque, L-E form (5.3-65) and N-E form (5.3-69), baselines.
//! - [`pd_servo`]: Fu's PUMA-style joint servo (5.3-27), armature voltages from gains (5.3-36)-(5.3-46).
//! - [`near_min_time`]: Kahn & Roth's near-minimum-time bang-bang on the decoupled linearisation (5.4-13)-(5.4-16).
//! - [`variable_structure`]: Young's sliding-mode control (5.5-3)-(5.5-7).
//! - [`nonlinear_decoupled`]: Freund's nonlinear decoupled feedback (5.6-20), by one Newton-Euler pass.
//! - [`resolved_motion`]: Fu's resolved motion rate (5.7.1) and acceleration (5.7.2) control of the hand.
//! - [`fu_adaptive`]: Fu's adaptive joint controllers: MRAC (5.8-1)-(5.8-8) and AR self-tuning (5.8-9)-(5.8-17).
//! - [`joint_target`]: the joint reference and measured rates the Fu joint-space laws share.
//! - [`reference`](mod@reference): the warm-started joint reference by inverse kinematics, shared by the joint-space laws.
//! - [`scalar`]: a [`Law`] in any scalar behind the f64 [`Controller`] interface.
//! - [`poles`]: pole specifications and the mapping `z = 1/(1 - sT)` used in §5.

#![cfg_attr(not(feature = "std"), no_std)]
#![allow(non_snake_case)]

extern crate alloc;

pub mod adaptive;
#[cfg(feature = "std")]
pub mod collocated;
#[cfg(feature = "std")]
pub mod composite;
#[cfg(feature = "std")]
pub mod computed_torque;
#[cfg(feature = "std")]
pub mod fu_adaptive;
#[cfg(feature = "std")]
pub mod joint_target;
#[cfg(feature = "std")]
pub mod near_min_time;
#[cfg(feature = "std")]
pub mod nonlinear_decoupled;
#[cfg(feature = "std")]
pub mod pd_servo;
#[cfg(feature = "std")]
pub mod perturbation;
pub mod poles;
#[cfg(feature = "std")]
pub mod reference;
#[cfg(feature = "std")]
pub mod resolved_motion;
pub mod scalar;
#[cfg(feature = "std")]
pub mod spec;
#[cfg(feature = "toy-controller")]
pub mod toy;
#[cfg(feature = "std")]
pub mod variable_structure;

#[cfg(feature = "std")]
pub use spec::{ControlError, ControllerConfig, ControllerSpec, LawConfig, Needs, Precision};

use alloc::boxed::Box;
use alloc::string::String;

/// Whether `v` is its type's default (serde's `skip_serializing_if` of optional fields).
#[cfg(feature = "std")]
pub(crate) fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}
use alloc::vec::Vec;
use flexarm_numeric::Real;
use nalgebra::DVector;

/// What the controller sees at a sample: the paper measures the end point and the deflections;
/// Fu's servos also read the joint rates (a tachometer, §5.3.2), and force control a wrist wrench.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement<T: Real = f64> {
    /// Actual joint angles `q_k` (n).
    pub q: DVector<T>,
    /// Fictitious-joint deflections `delta_k = eps_k` (m).
    pub delta: DVector<T>,
    /// End point `p_k` in task coordinates.
    pub p: DVector<T>,
    /// Measured joint rates `q_dot_k` (n): the tachometer channel.
    pub qdot: DVector<T>,
    /// Wrist force/torque `[f; n]` (6), or empty where the arm has no force sensor.
    pub wrench: DVector<T>,
}

impl<T: Real> Measurement<T> {
    /// Zero measurement of the right sizes, without a wrist sensor.
    pub fn zeros(n: usize, m: usize, dim: usize) -> Measurement<T> {
        Measurement {
            q: DVector::zeros(n),
            delta: DVector::zeros(m),
            p: DVector::zeros(dim),
            qdot: DVector::zeros(n),
            wrench: DVector::zeros(0),
        }
    }
}

/// The joint-space reference around sample `k`: `q^d_(k+1)`, `q^d_k`, `q^d_(k-1)` and the rates
/// `q_dot^d_k`, `q_ddot^d_k` (from a joint trajectory, or resolved from the task path by inverse
/// kinematics and Fu's (5.7-11), (5.7-14)).
#[derive(Clone, Debug, PartialEq)]
pub struct JointDesired<T: Real = f64> {
    /// `q^d_(k+1)`.
    pub next: DVector<T>,
    /// `q^d_k`.
    pub now: DVector<T>,
    /// `q^d_(k-1)`.
    pub prev: DVector<T>,
    /// `q_dot^d_k`.
    pub qd: DVector<T>,
    /// `q_ddot^d_k`.
    pub qdd: DVector<T>,
}

impl<T: Real> JointDesired<T> {
    /// Zeros for `n` joints.
    pub fn zeros(n: usize) -> JointDesired<T> {
        JointDesired {
            next: DVector::zeros(n),
            now: DVector::zeros(n),
            prev: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
        }
    }
}

/// Desired motion around sample `k`: the end points `p^d_(k+1)`, `p^d_k`, `p^d_(k-1)` and, where the
/// driver provides it (the simulator always does), the joint reference.
#[derive(Clone, Copy, Debug)]
pub struct Desired<'a, T: Real = f64> {
    /// `p^d_(k+1)`: where the torque computed now should bring the end point.
    pub next: &'a DVector<T>,
    /// `p^d_k`.
    pub now: &'a DVector<T>,
    /// `p^d_(k-1)`.
    pub prev: &'a DVector<T>,
    /// The joint reference, or `None` (a controller that needs it resolves `q^d` itself, or degrades).
    pub joint: Option<&'a JointDesired<T>>,
}

impl<'a, T: Real> Desired<'a, T> {
    /// A task-space reference without a joint part.
    pub fn task(next: &'a DVector<T>, now: &'a DVector<T>, prev: &'a DVector<T>) -> Desired<'a, T> {
        Desired { next, now, prev, joint: None }
    }
}

/// What happened in a step, reported as data (hot paths do not return `Result`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// The step could not compute its parameters as designed (a singular Jacobian, an IK failure,
    /// a non-finite measurement) and kept its previous values.
    pub degraded: bool,
    /// The estimator's covariance was reset this step.
    pub estimator_reset: bool,
    /// The estimator rejected this step's data as non-finite.
    pub estimator_rejected: bool,
}

/// What a controller's output means: joint torques (the default; an ideal actuator applies them,
/// a dc-motor drive converts them to voltages, Fu §5.3.6) or armature voltages (Fu's servo (5.3-27),
/// which needs dc motors in the plant).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Command {
    /// Joint torques (N m).
    #[default]
    Torque,
    /// Armature voltages (V), one per joint motor.
    Voltage,
}

/// A control law in its own scalar `T` (f64, f32, the counting scalar): what a controller file
/// implements. [`scalar::InScalar`] puts it behind the f64 [`Controller`] interface.
///
/// A law has no name and no period of its own: the registry gives a built law both
/// ([`Controller`], [`Built`]), from its config ([`spec::ControllerConfig::variant_name`]) and the
/// scenario's `T`.
pub trait Law<T: Real> {
    /// What the output means (torques unless the law says otherwise).
    fn command(&self) -> Command {
        Command::Torque
    }
    /// Whether the law reads the wrist force/torque sensor ([`Measurement::wrench`]); the
    /// simulator refuses a scenario without one.
    fn needs_force_sensor(&self) -> bool {
        false
    }
    /// Whether the law commands a contact force, so that the scenario needs an environment.
    fn needs_environment(&self) -> bool {
        false
    }
    /// Returns to the state just after construction.
    fn reset(&mut self);
    /// Whether the law reads [`Desired::joint`]: the driver then resolves the joint reference of a
    /// task path at load (inverse kinematics along the whole path), which costs time otherwise saved.
    fn wants_joint_reference(&self) -> bool {
        false
    }
    /// While `frozen`, holds the law's adapted parameters (its estimator) where they are; the rest
    /// of the step runs as usual. A law that adapts nothing ignores it (the default). The
    /// linearisation reads a frozen law's step (`flexarm_report::loops`): the loop with the
    /// current estimate, as certainty equivalence has it. [`Law::reset`] unfreezes.
    fn freeze_adaptation(&mut self, _frozen: bool) {}
    /// Computes the torque for the next period; allocation-free.
    fn step(&mut self, k: usize, y: &Measurement<T>, desired: &Desired<'_, T>) -> &DVector<T>;
    /// What happened in the last step.
    fn report(&self) -> StepReport;
    /// Names of the law's diagnostic values (called once, outside the loop).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Diagnostic values of the last step.
    fn diagnostics(&self) -> &[f64] {
        &[]
    }
}

/// A sampled-data controller on the simulator's f64 interface: a [`Law`] in f64 with the name and
/// the period it was built with. The law's methods are written once, in [`Law`]; a law in another
/// scalar runs in f64 through [`scalar::InScalar`]; the registry wraps the built law in [`Built`],
/// and the simulator holds a `Box<dyn Controller>`.
pub trait Controller: Law<f64> {
    /// Short name for reports (a trace's `controller`, the comparison table's key).
    fn name(&self) -> &str;
    /// The sampling period `T` (s) the law was designed for.
    fn period(&self) -> f64;
}

/// A law with its name and period: what [`ControllerSpec::build`] returns, and how a law built by
/// hand (not from a scenario's spec) enters the simulator.
pub struct Built {
    law: Box<dyn Law<f64>>,
    name: alloc::borrow::Cow<'static, str>,
    period: f64,
}

impl core::fmt::Debug for Built {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Built").field("name", &self.name).field("period", &self.period).finish()
    }
}

impl Built {
    /// `law`, named `name` in reports, designed for the period `period` (s).
    pub fn new(law: impl Law<f64> + 'static, name: impl Into<alloc::borrow::Cow<'static, str>>, period: f64) -> Built {
        Built::boxed(Box::new(law), name, period)
    }

    /// [`Built::new`] of a boxed law.
    pub fn boxed(law: Box<dyn Law<f64>>, name: impl Into<alloc::borrow::Cow<'static, str>>, period: f64) -> Built {
        Built { law, name: name.into(), period }
    }
}

impl Law<f64> for Built {
    fn command(&self) -> Command {
        self.law.command()
    }
    fn needs_force_sensor(&self) -> bool {
        self.law.needs_force_sensor()
    }
    fn needs_environment(&self) -> bool {
        self.law.needs_environment()
    }
    fn reset(&mut self) {
        self.law.reset();
    }
    fn wants_joint_reference(&self) -> bool {
        self.law.wants_joint_reference()
    }
    fn freeze_adaptation(&mut self, frozen: bool) {
        self.law.freeze_adaptation(frozen);
    }
    fn step(&mut self, k: usize, y: &Measurement<f64>, desired: &Desired<'_, f64>) -> &DVector<f64> {
        self.law.step(k, y, desired)
    }
    fn report(&self) -> StepReport {
        self.law.report()
    }
    fn diagnostic_names(&self) -> Vec<String> {
        self.law.diagnostic_names()
    }
    fn diagnostics(&self) -> &[f64] {
        self.law.diagnostics()
    }
}

impl Controller for Built {
    fn name(&self) -> &str {
        &self.name
    }
    fn period(&self) -> f64 {
        self.period
    }
}
