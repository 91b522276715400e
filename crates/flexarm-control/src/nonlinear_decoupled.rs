//! Nonlinear decoupled feedback (Fu, Gonzalez & Lee §5.6, after Freund 1982):
//! `u = h + c - D [M* - Lambda w]` (5.6-20), with `M*_i = alpha_1i theta_dot_i + alpha_0i theta_i`
//! (5.6-9; its upper limit is `d_i - 1 = 1`, printed `d - 1`), on the rigid design model.
//!
//! It is computed as the seed says, by one Newton-Euler pass with the joint accelerations
//! `theta_ddot_i := lambda_i w_i - alpha_1i theta_dot_i - alpha_0i theta_i` (the text's
//! "theta_dot_i substituted" is the acceleration), plus the model's joint damping. On the exact
//! model every joint then obeys its own (5.6-24), `theta_ddot_i + alpha_1i theta_dot_i +
//! alpha_0i theta_i = lambda_i w_i`, whatever the others do.
//!
//! The input `w` ([`DecoupledInput`]): the seed leaves it free. `Setpoint` gives each joint the
//! step response of (5.6-24) towards `q^d` (`w = alpha_0 q^d / lambda`); `Tracking` is
//! `w = (q_ddot^d + alpha_1 q_dot^d + alpha_0 q^d) / lambda`, which makes the law computed torque
//! with `K_p = alpha_0`, `K_v = alpha_1` (an extension: the seed does not track).

use crate::joint_target::{JointTarget, Rates, rnea_with_damping};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use flexarm_dynamics::Data;
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// What drives the decoupled joints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DecoupledInput {
    /// `w_i = alpha_0i q^d_i / lambda_i`: each joint follows (5.6-24) to the current set point.
    #[default]
    Setpoint,
    /// `w = (q_ddot^d + alpha_1 q_dot^d + alpha_0 q^d) / lambda`: tracking (equal to computed torque).
    Tracking,
}

/// Settings of [`NonlinearDecoupled`]: per joint (n entries each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonlinearDecoupledConfig {
    /// `alpha_0i > 0`.
    pub alpha0: Vec<f64>,
    /// `alpha_1i > 0`.
    pub alpha1: Vec<f64>,
    /// `lambda_i != 0`.
    pub lambda: Vec<f64>,
    /// The input `w`.
    #[serde(default)]
    pub input: DecoupledInput,
    /// Where `theta_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for NonlinearDecoupledConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        let n = model.n();
        spec::per_joint("controller.alpha0", &self.alpha0, n, |v| v > 0.0, "positive")?;
        spec::per_joint("controller.alpha1", &self.alpha1, n, |v| v > 0.0, "positive")?;
        spec::per_joint("controller.lambda", &self.lambda, n, |v| v != 0.0, "non-zero")
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| NonlinearDecoupled::<S>::new(model, self, T, seed)))
    }
}

impl NonlinearDecoupledConfig {
    /// Every joint critically damped at `omega` rad/s with unit static gain:
    /// `alpha_0 = omega^2`, `alpha_1 = 2 omega`, `lambda = omega^2`.
    pub fn critically_damped(n: usize, omega: f64, input: DecoupledInput) -> NonlinearDecoupledConfig {
        NonlinearDecoupledConfig {
            alpha0: vec![omega * omega; n],
            alpha1: vec![2.0 * omega; n],
            lambda: vec![omega * omega; n],
            input,
            rates: Rates::Tachometer,
        }
    }
}

/// Fu's nonlinear decoupled controller (5.6-20), generic over the scalar.
#[derive(Clone, Debug)]
pub struct NonlinearDecoupled<T: Real = f64> {
    model: Model,
    input: DecoupledInput,
    data: Data<T>,
    target: JointTarget<T>,
    alpha0: DVector<T>,
    alpha1: DVector<T>,
    lambda: DVector<T>,
    damping: DVector<T>,
    report: StepReport,
    x: DVector<T>,
    v: DVector<T>,
    a: DVector<T>,
    w: DVector<T>,
    tau: DVector<T>,
}

impl<T: Real> NonlinearDecoupled<T> {
    /// A controller for `model` at period `T`. Panics on `T <= 0` or wrong lengths (the registry
    /// checks them and names the field).
    #[track_caller]
    pub fn new(model: &Model, config: &NonlinearDecoupledConfig, T: f64, ik_seed: &[f64]) -> NonlinearDecoupled<T> {
        assert!(T > 0.0, "T must be positive");
        let (n, nv) = (model.n(), model.nv());
        for v in [&config.alpha0, &config.alpha1, &config.lambda] {
            assert_eq!(v.len(), n, "one entry per actual joint");
        }
        let vec = |v: &[f64]| DVector::from_iterator(n, v.iter().map(|&x| lit(x)));
        NonlinearDecoupled {
            model: model.clone(),
            input: config.input,
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            alpha0: vec(&config.alpha0),
            alpha1: vec(&config.alpha1),
            lambda: vec(&config.lambda),
            damping: vec(model.damping()),
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            w: DVector::zeros(n),
            tau: DVector::zeros(n),
        }
    }

    /// The input `w` of the last step.
    pub fn input(&self) -> &DVector<T> {
        &self.w
    }
}

impl<T: Real> Law<T> for NonlinearDecoupled<T> {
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
            let (a0, a1, l) = (self.alpha0[i], self.alpha1[i], self.lambda[i]);
            self.w[i] = match self.input {
                DecoupledInput::Setpoint => a0 * t.q_d[i] / l,
                DecoupledInput::Tracking => (t.qdd_d[i] + a1 * t.qd_d[i] + a0 * t.q_d[i]) / l,
            };
            self.x[i] = y.q[i];
            self.v[i] = t.qd[i];
            // theta_ddot_i := lambda_i w_i - alpha_1i theta_dot_i - alpha_0i theta_i, into N-E (5.6-20).
            self.a[i] = l * self.w[i] - a1 * t.qd[i] - a0 * y.q[i];
        }
        rnea_with_damping(&self.model, &mut self.data, &self.x, &self.v, &self.a, &self.damping, &mut self.tau);
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
}
