//! Collocated control designed on the rigid model, eqs. (5.1)-(5.5), and its variant with static
//! compensation of the deflection (§5.2, second simulation).
//!
//! `tau_k = T^-2 A_qq Delta^2 q^d_k + T^-1 B_qq Delta q^d_k + c_q + K_q1 e^q_(k-1) + K_q2 e^q_(k-2)` (5.3),
//! `K_q1 = T^-2 [A_qq + (A_qq + T B_qq)(Z_q1 + I)]`, `K_q2 = T^-1 B_qq + T^-2 (A_qq + T B_qq)(Z_q2 - I)` (5.4),
//! so that `e^q_k + Z_q1 e^q_(k-1) + Z_q2 e^q_(k-2) = 0` (5.5) on the discrete rigid model (5.2).
//!
//! Without compensation the parameters are computed along the measured `q_k` with `delta = 0`,
//! and `q^d` comes from `p^d` by inverse kinematics with `delta = 0`.
//! With compensation they are computed at the measured `(q_k, delta_k)` with `Delta delta_k = 0`,
//! and `q^d` comes from `p^d` with `delta` held at the quasi-constant deflection
//! `delta_bar = -K_s^-1 c_delta`. The paper prints `delta_bar = K_s^-1 c_delta`; the static row of
//! (2.1)+(2.2), `c_delta = -K_s delta`, and (3.5) both give the minus sign (an erratum, see docs/reproduction.md).
//! Joint velocities are backward differences `Delta q_k / T` of the measurements.
//! The gains (5.4) are the slow-gain design (3.12) of `flexarm-timescale` on the rigid model
//! (`A_pp = A_qq`, `B_pp = B_qq`): the two formulas are the same.

use crate::poles::Pole;
use crate::reference::IkReference;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data, IkOptions};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Settings of [`Collocated`] (the sampling period and the IK seed are the scenario's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollocatedConfig {
    /// The double pole of (5.5) for every joint.
    pub pole: Pole,
    /// Static compensation of the deflection (§5.2, Fig. 5).
    pub static_compensation: bool,
    /// Inverse-kinematics settings (not in a scenario: the standard ones).
    #[serde(skip, default = "IkOptions::standard")]
    pub ik: IkOptions,
}

impl ControllerConfig for CollocatedConfig {
    fn variant_name(&self, _: &Model) -> Option<&'static str> {
        self.static_compensation.then_some("collocated_static")
    }
    const LEGACY_IK_SEED: bool = true;
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, ..Needs::default() }
    }
    fn validate(&self, _: &Model, T: f64, _: &[f64]) -> Result<(), ControlError> {
        spec::pole("controller.pole", self.pole, T)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Collocated::<S>::new(model, self, T, seed)))
    }
}

impl CollocatedConfig {
    /// §5.2: poles from `s = -20` by `z = 1/(1 - sT)` (use with `T = 0.005 s` and the elbow-up seed `(0, 1)`).
    pub fn bodur_sezer_1993(static_compensation: bool) -> CollocatedConfig {
        CollocatedConfig { pole: Pole::bodur_sezer_slow(), static_compensation, ik: IkOptions::standard() }
    }
}

/// The collocated controller (5.3)-(5.4), generic over the scalar (f64 by default; the counting
/// scalar measures its operations). [`Controller`](crate::Controller) is implemented for `f64`.
#[derive(Clone, Debug)]
pub struct Collocated<T: Real = f64> {
    model: Model,
    config: CollocatedConfig,
    period: f64,
    data: Data<T>,
    reference: IkReference<T>,
    Tp: T,
    Z1: T,
    Z2: T,
    B_qq: DMatrix<T>,
    inv_stiffness: Vec<T>,
    started: bool,
    report: StepReport,
    // State and history.
    x: DVector<T>,
    v: DVector<T>,
    q_prev: DVector<T>,
    e_prev: DVector<T>,
    e_now: DVector<T>,
    delta_bar: DVector<T>,
    // Scratch.
    A: DMatrix<T>,
    K1: DMatrix<T>,
    K2: DMatrix<T>,
    w: DVector<T>,
    tau: DVector<T>,
}

impl<T: Real> Collocated<T> {
    /// A controller for `model` (its rigid part is the design model) at sampling period `T`, the first
    /// inverse kinematics seeded by `ik_seed` (it chooses the branch). Panics on an inconsistent
    /// configuration (a programmer error): `T <= 0` or a seed of the wrong length; the registry
    /// ([`crate::ControllerSpec::build`]) checks both first.
    #[track_caller]
    pub fn new(model: &Model, config: &CollocatedConfig, T: f64, ik_seed: &[f64]) -> Collocated<T> {
        assert!(T > 0.0, "T must be positive");
        let (n, m, nv) = (model.n(), model.m(), model.nv());
        let (Z1, Z2) = config.pole.double(T);
        Collocated {
            model: model.clone(),
            config: config.clone(),
            period: T,
            data: Data::new(model),
            reference: IkReference::new(model, ik_seed, config.ik),
            Tp: lit(T),
            Z1: lit(Z1),
            Z2: lit(Z2),
            B_qq: DMatrix::from_diagonal(&DVector::from_iterator(n, model.damping().iter().map(|&b| lit(b)))),
            inv_stiffness: model.stiffness().iter().map(|&k| lit(1.0 / k)).collect(),
            started: false,
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            q_prev: DVector::zeros(n),
            e_prev: DVector::zeros(n),
            e_now: DVector::zeros(n),
            delta_bar: DVector::zeros(m),
            A: DMatrix::zeros(n, n),
            K1: DMatrix::zeros(n, n),
            K2: DMatrix::zeros(n, n),
            w: DVector::zeros(n),
            tau: DVector::zeros(n),
        }
    }

    /// The discrete double pole in use.
    pub fn z(&self) -> f64 {
        self.config.pole.z(self.period)
    }

    /// Back to the state after construction.
    pub fn restart(&mut self) {
        self.started = false;
        self.reference.restart();
        self.report = StepReport::default();
    }

    /// What happened in the last step.
    pub fn last_report(&self) -> StepReport {
        self.report
    }

    /// One sample of (5.3) from the measured `q_k`, `delta_k` and the desired end points
    /// `p^d_(k+1)`, `p^d_k`, with the timing convention of the crate docs. Allocation-free.
    pub fn step_with(
        &mut self,
        q: &DVector<T>,
        delta: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
    ) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let Tp = self.Tp;
        self.report = StepReport::default();
        if q.iter().chain(delta.iter()).any(|v| !v.is_finite()) {
            // Nothing sensible can be computed from a bad sample: hold the last torque.
            self.report.degraded = true;
            return &self.tau;
        }
        if !self.started {
            self.q_prev.copy_from(q);
        }
        // State for the parameters: measured q, rate Delta q / T; delta = 0 (rigid) or measured with Delta delta = 0.
        self.x.rows_mut(0, n).copy_from(q);
        for i in 0..n {
            self.v[i] = (q[i] - self.q_prev[i]) / Tp;
        }
        if self.config.static_compensation {
            self.x.rows_mut(n, m).copy_from(delta);
        } else {
            self.x.rows_mut(n, m).fill(T::zero());
        }
        self.v.rows_mut(n, m).fill(T::zero());
        dy::inertia(&self.model, &mut self.data, &self.x);
        self.A.copy_from(&self.data.A.view((0, 0), (n, n)));
        dy::bias(&self.model, &mut self.data, &self.x, &self.v);
        if self.config.static_compensation {
            // delta_bar = -K_s^-1 c_delta (sign corrected, see module docs).
            for j in 0..m {
                self.delta_bar[j] = -self.data.C[n + j] * self.inv_stiffness[j];
            }
        }
        self.started = true;
        let first = !self.reference.started();
        if !self.reference.advance(&self.model, &mut self.data, pd_next, pd_now, &self.delta_bar, q) {
            self.report.degraded = true;
        }
        if first {
            self.e_prev.copy_from(&self.reference.prev);
            self.e_prev -= q;
        }
        // Gains (5.4) = (3.12) on the rigid model, with Z1 = -2 z0 I, Z2 = z0^2 I.
        flexarm_timescale::slow_gains(&self.A.as_view(), &self.B_qq, Tp, self.Z1, self.Z2, &mut self.K1, &mut self.K2);
        // tau = T^-2 A D2qd + T^-1 B Dqd + c_q + K1 e_k + K2 e_(k-1).
        let T2 = T::one() / (Tp * Tp);
        let two = T::one() + T::one();
        let r = &self.reference;
        for i in 0..n {
            self.w[i] = (r.next[i] - two * r.now[i] + r.prev[i]) * T2;
            self.e_now[i] = r.now[i] - q[i];
        }
        self.tau.copy_from(&self.data.C.rows(0, n));
        self.tau.gemv(T::one(), &self.A, &self.w, T::one());
        for i in 0..n {
            self.tau[i] += self.B_qq[(i, i)] * (r.next[i] - r.now[i]) / Tp;
        }
        self.tau.gemv(T::one(), &self.K1, &self.e_now, T::one());
        self.tau.gemv(T::one(), &self.K2, &self.e_prev, T::one());
        // Shift the history.
        self.reference.shift();
        self.e_prev.copy_from(&self.e_now);
        self.q_prev.copy_from(q);
        &self.tau
    }
}

impl<T: Real> Law<T> for Collocated<T> {
    fn reset(&mut self) {
        self.restart();
    }

    /// One sample of (5.3), with the timing convention of the crate docs.
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        self.step_with(&y.q, &y.delta, d.next, d.now)
    }

    fn report(&self) -> StepReport {
        self.report
    }
}
