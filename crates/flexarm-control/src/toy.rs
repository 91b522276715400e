//! A toy controller behind the test-only feature `toy-controller`: the check that a controller is
//! one file plus one registry line (docs/ARCHITECTURE.md, "Adding a controller"). Nothing else in
//! the workspace names it; the tests that iterate the scenario files run it, in every scalar, and
//! the comparison table takes its row.
//!
//! The law: independent joint PD with gravity feedforward on the design model,
//! `tau = g(q) + K_p (q^d - q) + K_v (q_dot^d - q_dot)`, the reference from [`JointTarget`].

use crate::joint_target::{JointTarget, Rates};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit, to_f64};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Settings of [`Toy`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToyConfig {
    /// Position gain `K_p > 0` (N m / rad), every joint.
    pub kp: f64,
    /// Rate gain `K_v > 0` (N m s / rad), every joint.
    pub kv: f64,
    /// Where `q_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for ToyConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, _: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        spec::positive("kp", self.kp, "")?;
        spec::positive("kv", self.kv, "")
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Toy::<S>::new(model, self, T, seed)))
    }
}

/// The toy law, generic over the scalar.
#[derive(Clone, Debug)]
pub struct Toy<T: Real = f64> {
    model: Model,
    data: Data<T>,
    target: JointTarget<T>,
    kp: T,
    kv: T,
    x: DVector<T>,
    zero: DVector<T>,
    tau: DVector<T>,
    report: StepReport,
    diag: [f64; 1],
}

impl<T: Real> Toy<T> {
    /// A toy controller for `model` at period `T`; `ik_seed` chooses the IK branch.
    pub fn new(model: &Model, config: &ToyConfig, T: f64, ik_seed: &[f64]) -> Toy<T> {
        let (n, nv) = (model.n(), model.nv());
        Toy {
            model: model.clone(),
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            kp: lit(config.kp),
            kv: lit(config.kv),
            x: DVector::zeros(nv),
            zero: DVector::zeros(nv),
            tau: DVector::zeros(n),
            report: StepReport::default(),
            diag: [0.0],
        }
    }
}

impl<T: Real> Law<T> for Toy<T> {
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
        for i in 0..n {
            self.x[i] = y.q[i];
        }
        let g = dy::rnea(&self.model, &mut self.data, &self.x, &self.zero, &self.zero);
        let t = &self.target;
        let mut e2 = T::zero();
        for i in 0..n {
            let e = t.q_d[i] - y.q[i];
            e2 += e * e;
            self.tau[i] = g[i] + self.kp * e + self.kv * (t.qd_d[i] - t.qd[i]);
        }
        self.diag[0] = to_f64(e2.sqrt());
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        alloc::vec!["joint_error_norm".into()]
    }
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
