//! Luh, Walker & Paul's resolved motion acceleration control (Fu §5.7.2); see [the module](super).

use super::{condition_bound, default_max_condition};
use crate::joint_target::rnea_with_damping;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::orientation::{orientation_error, ypr_omega_map, ypr_rotation};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{Model, TaskSpace};
use flexarm_numeric::{Lu, Real, lit};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

/// Settings of [`Rmac`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RmacConfig {
    /// Velocity gain `k_1 > 0` (1/s).
    pub k1: f64,
    /// Position gain `k_2 > 0` (1/s^2).
    pub k2: f64,
    /// Condition number of `N` above which the step is degraded.
    #[serde(default = "default_max_condition")]
    pub max_condition: f64,
}

impl ControllerConfig for RmacConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
        let (n, dim) = (model.n(), model.task_space().dim());
        if dim != n {
            return Err(bad(
                "controller",
                format!("RMAC (5.7-36) inverts N: it needs a square task, here {dim} coordinates for {n} joints"),
            ));
        }
        spec::positive("k1", self.k1, " (5.7-32)")?;
        spec::positive("k2", self.k2, " (5.7-32)")?;
        condition_bound(self.max_condition)?;
        spec::start_rank(model, ik_seed, self.max_condition)
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Rmac::<S>::new(model, self, T)))
    }
}

impl RmacConfig {
    /// Critically damped at `omega` rad/s: `k_1 = 2 omega`, `k_2 = omega^2`.
    pub fn critically_damped(omega: f64) -> RmacConfig {
        RmacConfig { k1: 2.0 * omega, k2: omega * omega, max_condition: 1e8 }
    }
}

/// Luh, Walker & Paul's resolved motion acceleration control, generic over the scalar.
#[derive(Clone, Debug)]
pub struct Rmac<T: Real = f64> {
    model: Model,
    config: RmacConfig,
    data: Data<T>,
    lu: Lu<T>,
    Tp: T,
    k1: T,
    k2: T,
    damping: DVector<T>,
    report: StepReport,
    x: DVector<T>,
    v: DVector<T>,
    a: DVector<T>,
    acc: DVector<T>,
    N: DMatrix<T>,
    tw: DVector<T>,
    jdv: DVector<T>,
    tau: DVector<T>,
    diag: [f64; 1],
}

impl<T: Real> Rmac<T> {
    /// A controller for `model` at period `T` (square tasks; the registry checks).
    pub fn new(model: &Model, config: &RmacConfig, T: f64) -> Rmac<T> {
        let (n, nv) = (model.n(), model.nv());
        Rmac {
            model: model.clone(),
            config: *config,
            data: Data::new(model),
            lu: Lu::new(n),
            Tp: lit(T),
            k1: lit(config.k1),
            k2: lit(config.k2),
            damping: DVector::from_iterator(n, model.damping().iter().map(|&b| lit(b))),
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            acc: DVector::zeros(n),
            N: DMatrix::zeros(n, n),
            tw: DVector::zeros(n),
            jdv: DVector::zeros(n),
            tau: DVector::zeros(n),
            diag: [0.0],
        }
    }
}

impl<T: Real> Law<T> for Rmac<T> {
    fn reset(&mut self) {
        self.report = StepReport::default();
        self.diag = [0.0];
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let ts = self.model.task_space();
        self.report = StepReport::default();
        let finite =
            y.q.iter()
                .chain(y.qdot.iter())
                .chain(d.next.iter())
                .chain(d.now.iter())
                .chain(d.prev.iter())
                .all(|v| v.is_finite());
        if !finite {
            self.report.degraded = true;
            return &self.tau;
        }
        let Tp = self.Tp;
        let two = T::one() + T::one();
        self.x.fill(T::zero());
        self.v.fill(T::zero());
        for i in 0..n {
            self.x[i] = y.q[i];
            self.v[i] = y.qdot[i];
        }
        let ypr = matches!(ts, TaskSpace::PositionYawPitchRoll);
        if ypr {
            // Geometric form: N (6 x n), N_dot q_dot, e_p and e_o (5.7-27), (5.7-28).
            let ndq = dy::frame_jdot_v(&self.model, &mut self.data, &self.x, &self.v);
            let J6 = dy::frame_jacobian(&self.model, &mut self.data, &self.x);
            self.N.copy_from(&J6.view((0, 0), (n, n)));
            self.tw.gemv(T::one(), &self.N, &y.qdot, T::zero());
            let twist = &self.tw;
            let p = self.data.end_pos;
            let R = self.data.end_rot_world;
            for r in 0..3 {
                let pdd = (d.next[r] - two * d.now[r] + d.prev[r]) / (Tp * Tp);
                let pd = (d.next[r] - d.prev[r]) / (Tp + Tp);
                self.acc[r] = pdd + self.k1 * (pd - twist[r]) + self.k2 * (d.now[r] - p[r]) - ndq[r];
            }
            let phi = Vector3::new(d.now[3], d.now[4], d.now[5]);
            let phid = Vector3::new(
                (d.next[3] - d.prev[3]) / (Tp + Tp),
                (d.next[4] - d.prev[4]) / (Tp + Tp),
                (d.next[5] - d.prev[5]) / (Tp + Tp),
            );
            let phidd = Vector3::new(
                (d.next[3] - two * d.now[3] + d.prev[3]) / (Tp * Tp),
                (d.next[4] - two * d.now[4] + d.prev[4]) / (Tp * Tp),
                (d.next[5] - two * d.now[5] + d.prev[5]) / (Tp * Tp),
            );
            // Angular rates, not Euler rates: (5.7-6) and its derivative.
            let (B, Bdot) = ypr_omega_map(&phi, &phid);
            let w_d = B * phid;
            let wd_d = B * phidd + Bdot * phid;
            let e_o = orientation_error(&R, &ypr_rotation(&phi));
            for r in 0..3 {
                self.acc[3 + r] = wd_d[r] + self.k1 * (w_d[r] - twist[3 + r]) + self.k2 * e_o[r] - ndq[3 + r];
            }
        } else {
            // Task coordinates (position, or planar position and angle).
            self.jdv.copy_from(dy::jdot_v(&self.model, &mut self.data, &self.x, &self.v));
            let jdv = &self.jdv;
            let J = dy::jacobian(&self.model, &mut self.data, &self.x);
            self.N.copy_from(&J.view((0, 0), (n, n)));
            self.tw.gemv(T::one(), &self.N, &y.qdot, T::zero());
            let xd = &self.tw;
            let p = &self.data.p;
            for r in 0..n {
                let pdd = (d.next[r] - two * d.now[r] + d.prev[r]) / (Tp * Tp);
                let pd = (d.next[r] - d.prev[r]) / (Tp + Tp);
                self.acc[r] = pdd + self.k1 * (pd - xd[r]) + self.k2 * (d.now[r] - p[r]) - jdv[r];
            }
        }
        // q_ddot = N^-1 (a - N_dot q_dot) (5.7-36).
        let norm = flexarm_numeric::one_norm(&self.N);
        if !self.lu.factor(&self.N) {
            self.diag[0] = f64::INFINITY;
            self.report.degraded = true;
            return &self.tau;
        }
        let cond = norm * self.lu.inverse_one_norm();
        self.diag[0] = flexarm_numeric::to_f64(cond);
        if !(cond <= lit(self.config.max_condition)) {
            self.report.degraded = true;
            return &self.tau;
        }
        self.lu.solve_in_place(&mut self.acc);
        for i in 0..n {
            self.a[i] = self.acc[i];
        }
        for j in 0..m {
            self.a[n + j] = T::zero();
        }
        rnea_with_damping(&self.model, &mut self.data, &self.x, &self.v, &self.a, &self.damping, &mut self.tau);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        alloc::vec!["condition".into()]
    }
    /// The 1-norm condition number of `N`.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
