//! Fu, Gonzalez & Lee's computed torque (eq. 5.3-65), a baseline on the same plants as the
//! paper's laws: `tau = D(q) (q_ddot^d + K_v (q_dot^d - q_dot) + K_p (q^d - q)) + h(q, q_dot) + c(q)`
//! (+ `B q_dot` of our model's viscous joint damping), on the rigid model (`delta = 0`), with
//! `K_p = s^2`, `K_v = -2s` for a continuous double pole `s < 0`, evaluated every `T`.
//!
//! The joint reference is the one the driver provides in [`Desired::joint`] (a joint trajectory, or
//! the task path resolved by inverse kinematics); without one, `q^d` comes from `p^d` by the shared
//! warm-started inverse kinematics ([`IkReference`]). Either way `q_dot^d` and `q_ddot^d` are the
//! central differences of the sampled `q^d` and `q_dot` is the backward difference of the measured
//! `q` (Fu's sampled form; the tachometer channel is not used here, so that the run is the same
//! with and without one).
//!
//! Fu's simplified form (§5.3.4 after 5.3-65) keeps only the diagonal of `D` and gravity.

use crate::joint_target::{JointTarget, Rates, rnea_with_damping};
use crate::reference::IkReference;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data, IkOptions};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Settings of [`ComputedTorque`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComputedTorqueConfig {
    /// Continuous double pole (1/s), e.g. -20: `K_p = s^2`, `K_v = -2s`.
    pub s: f64,
    /// Fu's simplified form: `diag(D)` and gravity only (no velocity coupling, no damping).
    pub simplified: bool,
    /// Inverse kinematics, when the reference has no joint part (not in a scenario: the standard ones).
    #[serde(skip, default = "IkOptions::standard")]
    pub ik: IkOptions,
}

/// A continuous pole `s` (1/s) of computed torque must be negative.
fn stable(s: f64) -> Result<(), ControlError> {
    if s < 0.0 && s.is_finite() {
        Ok(())
    } else {
        Err(spec::bad("controller.s", format!("{s} must be negative (a stable pole)")))
    }
}

impl ControllerConfig for ComputedTorqueConfig {
    fn variant_name(&self, _: &Model) -> Option<&'static str> {
        self.simplified.then_some("computed_torque_simplified")
    }
    const LEGACY_IK_SEED: bool = true;
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, _: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        stable(self.s)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| ComputedTorque::<S>::new(model, self, T, seed)))
    }
}

impl ComputedTorqueConfig {
    /// Poles at `s = -20` (the bandwidth of the paper's collocated design), full or simplified.
    pub fn fu(simplified: bool) -> ComputedTorqueConfig {
        ComputedTorqueConfig { s: -20.0, simplified, ik: IkOptions::standard() }
    }
}

/// Fu's computed torque (5.3-65), generic over the scalar.
#[derive(Clone, Debug)]
pub struct ComputedTorque<T: Real = f64> {
    model: Model,
    config: ComputedTorqueConfig,
    data: Data<T>,
    reference: IkReference<T>,
    Tp: T,
    kp: T,
    kv: T,
    damping: DVector<T>,
    started: bool,
    report: StepReport,
    x: DVector<T>,
    v: DVector<T>,
    q_prev: DVector<T>,
    zeros_m: DVector<T>,
    A: DMatrix<T>,
    w: DVector<T>,
    tau: DVector<T>,
}

impl<T: Real> ComputedTorque<T> {
    /// A controller for `model` at sampling period `T`; `ik_seed` chooses the branch when `q^d` is
    /// resolved here. Panics on `T <= 0` or a seed of the wrong length (the registry checks both).
    #[track_caller]
    pub fn new(model: &Model, config: &ComputedTorqueConfig, T: f64, ik_seed: &[f64]) -> ComputedTorque<T> {
        assert!(T > 0.0, "T must be positive");
        let (n, m, nv) = (model.n(), model.m(), model.nv());
        ComputedTorque {
            model: model.clone(),
            config: *config,
            data: Data::new(model),
            reference: IkReference::new(model, ik_seed, config.ik),
            Tp: lit(T),
            kp: lit(config.s * config.s),
            kv: lit(-2.0 * config.s),
            damping: DVector::from_iterator(n, model.damping().iter().map(|&b| lit(b))),
            started: false,
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            q_prev: DVector::zeros(n),
            zeros_m: DVector::zeros(m),
            A: DMatrix::zeros(n, n),
            w: DVector::zeros(n),
            tau: DVector::zeros(n),
        }
    }

    /// `(K_p, K_v)` in use.
    pub fn gains(&self) -> (f64, f64) {
        (self.config.s * self.config.s, -2.0 * self.config.s)
    }
}

impl<T: Real> Law<T> for ComputedTorque<T> {
    /// Yes: the driver's joint reference is exact for joint moves (its own IK is the fallback).
    fn wants_joint_reference(&self) -> bool {
        true
    }

    fn reset(&mut self) {
        self.started = false;
        self.reference.restart();
        self.report = StepReport::default();
    }

    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let Tp = self.Tp;
        self.report = StepReport::default();
        if y.q.iter().any(|v| !v.is_finite()) {
            self.report.degraded = true;
            return &self.tau;
        }
        if !self.started {
            self.q_prev.copy_from(&y.q);
            self.started = true;
        }
        // Rigid-model state: measured q, rate Delta q / T, delta = 0.
        self.x.rows_mut(0, n).copy_from(&y.q);
        self.x.rows_mut(n, m).fill(T::zero());
        self.v.fill(T::zero());
        for i in 0..n {
            self.v[i] = (y.q[i] - self.q_prev[i]) / Tp;
        }
        dy::inertia(&self.model, &mut self.data, &self.x);
        self.A.copy_from(&self.data.A.view((0, 0), (n, n)));
        if !self.config.simplified {
            // h + c; the simplified form needs gravity only (computed below).
            dy::bias(&self.model, &mut self.data, &self.x, &self.v);
        }
        // The joint reference: the driver's, or resolved here from p^d.
        let (qn, q0, qp) = match d.joint {
            Some(j) => (&j.next, &j.now, &j.prev),
            None => {
                if !self.reference.advance(&self.model, &mut self.data, d.next, d.now, &self.zeros_m, &y.q) {
                    self.report.degraded = true;
                }
                (&self.reference.next, &self.reference.now, &self.reference.prev)
            }
        };
        // Fu (5.3-65): tau = D (q_ddot^d + K_v (q_dot^d - q_dot) + K_p (q^d - q)) + h + c.
        let two = T::one() + T::one();
        for i in 0..n {
            let qdd_d = (qn[i] - two * q0[i] + qp[i]) / (Tp * Tp);
            let qd_d = (qn[i] - qp[i]) / (Tp + Tp);
            self.w[i] = qdd_d + self.kv * (qd_d - self.v[i]) + self.kp * (q0[i] - y.q[i]);
        }
        if self.config.simplified {
            dy::gravity(&self.model, &mut self.data, &self.x);
            for i in 0..n {
                self.tau[i] = self.A[(i, i)] * self.w[i] + self.data.tau[i];
            }
        } else {
            self.tau.copy_from(&self.data.C.rows(0, n));
            self.tau.gemv(T::one(), &self.A, &self.w, T::one());
            for i in 0..n {
                self.tau[i] += self.damping[i] * self.v[i];
            }
        }
        if d.joint.is_none() {
            self.reference.shift();
        }
        self.q_prev.copy_from(&y.q);
        &self.tau
    }

    fn report(&self) -> StepReport {
        self.report
    }
}

/// Settings of [`ComputedTorqueNe`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComputedTorqueNeConfig {
    /// Continuous double pole (1/s): `K_p = s^2`, `K_v = -2s` (diagonal).
    pub s: f64,
    /// Where `q_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for ComputedTorqueNeConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, _: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        stable(self.s)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| ComputedTorqueNe::<S>::new(model, self, T, seed)))
    }
}

/// Fu's computed torque in Newton-Euler form (5.3-69): one RNEA pass of the rigid design model at
/// the measured `(q, q_dot)` with the joint accelerations `q_ddot^d + K_v (q_dot^d - q_dot) +
/// K_p (q^d - q)` (the printed `q_dot^d` of its first term is `q_ddot^d`), plus the model's joint
/// damping `B q_dot`. O(n), against the O(n^2) CRBA form of [`ComputedTorque`]; on the exact
/// model the error obeys (5.3-67), `e_ddot + K_v e_dot + K_p e = 0`.
///
/// The reference rates are the driver's (analytic for a joint move) or, without a joint
/// reference, central differences of `q^d` by IK ([`JointTarget`]).
#[derive(Clone, Debug)]
pub struct ComputedTorqueNe<T: Real = f64> {
    model: Model,
    data: Data<T>,
    target: JointTarget<T>,
    kp: T,
    kv: T,
    damping: DVector<T>,
    report: StepReport,
    x: DVector<T>,
    v: DVector<T>,
    a: DVector<T>,
    tau: DVector<T>,
}

impl<T: Real> ComputedTorqueNe<T> {
    /// A controller for `model` at period `T`; `ik_seed` chooses the IK branch. Panics on `T <= 0`
    /// or a seed of the wrong length (the registry checks both).
    #[track_caller]
    pub fn new(model: &Model, config: &ComputedTorqueNeConfig, T: f64, ik_seed: &[f64]) -> ComputedTorqueNe<T> {
        assert!(T > 0.0, "T must be positive");
        let (n, nv) = (model.n(), model.nv());
        ComputedTorqueNe {
            model: model.clone(),
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            kp: lit(config.s * config.s),
            kv: lit(-2.0 * config.s),
            damping: DVector::from_iterator(n, model.damping().iter().map(|&b| lit(b))),
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            tau: DVector::zeros(n),
        }
    }
}

impl<T: Real> Law<T> for ComputedTorqueNe<T> {
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn reset(&mut self) {
        self.target.restart();
        self.report = StepReport::default();
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.tau;
        }
        let t = &self.target;
        for i in 0..n {
            self.x[i] = y.q[i];
            self.v[i] = t.qd[i];
            // (5.3-69)
            self.a[i] = t.qdd_d[i] + self.kv * (t.qd_d[i] - t.qd[i]) + self.kp * (t.q_d[i] - y.q[i]);
        }
        rnea_with_damping(&self.model, &mut self.data, &self.x, &self.v, &self.a, &self.damping, &mut self.tau);
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
}
