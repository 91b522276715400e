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
//!
//! The same controller runs Fu et al.'s computed torque (5.3-65) as a baseline ([`JointLaw`]):
//! the reference and the rigid-model parameters are shared, only the torque law differs.

use crate::poles::Pole;
use crate::{Controller, Desired, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data, IkOptions, IkWorkspace, Real, c};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector};

/// Which joint-space law runs on the rigid model and the joint reference `q^d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointLaw {
    /// The paper's discrete law (5.3) with the gains (5.4) placing the poles of (5.5).
    Discrete,
    /// Fu et al.'s computed torque (5.3-65), `tau = D (q_ddot^d + K_v e_dot + K_p e) + h + c` (+ `B q_dot`
    /// of our model), with `K_p = s^2`, `K_v = -2s` for a continuous double pole `s < 0`, evaluated at
    /// the samples with difference-approximated rates. A baseline on the same plant.
    ComputedTorque {
        /// Continuous double pole (1/s), e.g. -20.
        s: f64,
        /// Fu's simplified form: `diag(D)` and gravity only (no velocity coupling, no damping).
        simplified: bool,
    },
}

/// Settings of [`Collocated`].
#[derive(Clone, Debug, PartialEq)]
pub struct CollocatedConfig {
    /// Sampling period `T` (s).
    pub T: f64,
    /// The double pole of (5.5) for every joint.
    pub pole: Pole,
    /// Static compensation of the deflection (§5.2, Fig. 5).
    pub static_compensation: bool,
    /// Inverse-kinematics settings.
    pub ik: IkOptions,
    /// Initial guess of `q` for the first inverse kinematics: it chooses the branch (the paper's arm: elbow `q2 > 0`).
    pub ik_seed: Vec<f64>,
    /// The law: the paper's (5.3)-(5.4) or Fu's computed torque.
    pub law: JointLaw,
}

impl CollocatedConfig {
    /// §5.2: `T = 0.005 s`, poles from `s = -20` by `z = 1/(1 - sT)`, elbow-up seed `(0, 1)` for the paper's arm.
    pub fn bodur_sezer_1993(static_compensation: bool) -> CollocatedConfig {
        CollocatedConfig {
            T: 0.005,
            pole: Pole::bodur_sezer_slow(),
            static_compensation,
            ik: IkOptions::standard(),
            ik_seed: vec![0.0, 1.0],
            law: JointLaw::Discrete,
        }
    }

    /// Fu et al.'s computed torque (5.3-65) on the paper's arm, poles at `s = -20`, full or simplified.
    pub fn fu_computed_torque(simplified: bool) -> CollocatedConfig {
        CollocatedConfig {
            law: JointLaw::ComputedTorque { s: -20.0, simplified },
            ..CollocatedConfig::bodur_sezer_1993(false)
        }
    }
}

/// The collocated controller (5.3)-(5.4), generic over the scalar (f64 by default; the counting
/// scalar measures its operations). [`Controller`] is implemented for `f64`.
#[derive(Clone, Debug)]
pub struct Collocated<T: Real = f64> {
    model: Model,
    config: CollocatedConfig,
    data: Data<T>,
    ik_ws: IkWorkspace<T>,
    seed: DVector<T>,
    Tp: T,
    Z1: T,
    Z2: T,
    damping: Vec<T>,
    inv_stiffness: Vec<T>,
    started: bool,
    report: StepReport,
    // State and history.
    x: DVector<T>,
    v: DVector<T>,
    x_ik: DVector<T>,
    q_prev: DVector<T>,
    qd_now: DVector<T>,
    qd_prev: DVector<T>,
    qd_next: DVector<T>,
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
    /// A controller for `model` (its rigid part is used as the design model). Panics on an
    /// inconsistent configuration (a programmer error): `T <= 0` or a seed of the wrong length.
    #[track_caller]
    pub fn new(model: &Model, config: &CollocatedConfig) -> Collocated<T> {
        assert!(config.T > 0.0, "T must be positive");
        let (n, m, nv) = (model.n(), model.m(), model.nv());
        assert_eq!(config.ik_seed.len(), n, "ik_seed needs one entry per actual joint");
        let (Z1, Z2) = config.pole.double(config.T);
        Collocated {
            model: model.clone(),
            config: config.clone(),
            data: Data::new(model),
            ik_ws: IkWorkspace::new(model),
            seed: DVector::from_iterator(n, config.ik_seed.iter().map(|&v| c(v))),
            Tp: c(config.T),
            Z1: c(Z1),
            Z2: c(Z2),
            damping: model.damping().iter().map(|&b| c(b)).collect(),
            inv_stiffness: model.stiffness().iter().map(|&k| c(1.0 / k)).collect(),
            started: false,
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            x_ik: DVector::zeros(nv),
            q_prev: DVector::zeros(n),
            qd_now: DVector::zeros(n),
            qd_prev: DVector::zeros(n),
            qd_next: DVector::zeros(n),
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
        self.config.pole.z(self.config.T)
    }

    /// Back to the state after construction.
    pub fn restart(&mut self) {
        self.started = false;
        self.report = StepReport::default();
    }

    /// What happened in the last step.
    pub fn last_report(&self) -> StepReport {
        self.report
    }

    /// Inverse kinematics of `p` with `delta` held at `delta_bar` (0 without compensation),
    /// warm-started from the seed (first sample, into `qd_now`) or from `qd_now` (into `qd_next`).
    /// Returns false on failure (the output untouched).
    fn ik(&mut self, p: &DVector<T>, out_next: bool) -> bool {
        let n = self.model.n();
        if out_next {
            self.x_ik.rows_mut(0, n).copy_from(&self.qd_now);
        } else {
            self.x_ik.rows_mut(0, n).copy_from(&self.seed);
        }
        self.x_ik.rows_mut(n, self.model.m()).copy_from(&self.delta_bar);
        let ok =
            dy::inverse_kinematics(&self.model, &mut self.data, &mut self.ik_ws, p, &mut self.x_ik, &self.config.ik)
                .is_ok();
        if ok {
            let target = if out_next { &mut self.qd_next } else { &mut self.qd_now };
            target.copy_from(&self.x_ik.rows(0, n));
        }
        ok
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
        if !self.started {
            if !self.ik(pd_now, false) {
                self.qd_now.copy_from(q);
                self.report.degraded = true;
            }
            self.qd_prev.copy_from(&self.qd_now);
            self.e_prev.copy_from(&self.qd_prev);
            self.e_prev -= q;
            self.started = true;
        }
        let two = T::one() + T::one();
        if !self.ik(pd_next, true) {
            // Extrapolate the joint path; report.
            for i in 0..n {
                self.qd_next[i] = two * self.qd_now[i] - self.qd_prev[i];
            }
            self.report.degraded = true;
        }
        if let JointLaw::ComputedTorque { s, simplified } = self.config.law {
            // Fu (5.3-65): tau = D (q_ddot^d + K_v (q_dot^d - q_dot) + K_p (q^d - q)) + h + c.
            let (kp, kv): (T, T) = (c(s * s), c(-2.0 * s));
            for i in 0..n {
                let qdd_d = (self.qd_next[i] - two * self.qd_now[i] + self.qd_prev[i]) / (Tp * Tp);
                let qd_d = (self.qd_next[i] - self.qd_prev[i]) / (Tp + Tp);
                self.w[i] = qdd_d + kv * (qd_d - self.v[i]) + kp * (self.qd_now[i] - q[i]);
            }
            if simplified {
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
            self.qd_prev.copy_from(&self.qd_now);
            self.qd_now.copy_from(&self.qd_next);
            self.q_prev.copy_from(q);
            return &self.tau;
        }
        // Gains (5.4) with Z1 = -2 z0 I, Z2 = z0^2 I.
        let (Z1, Z2) = (self.Z1, self.Z2);
        let T2 = T::one() / (Tp * Tp);
        for i in 0..n {
            for j in 0..n {
                let b = if i == j { self.damping[i] } else { T::zero() };
                let a = self.A[(i, j)];
                let apb = a + Tp * b;
                self.K1[(i, j)] = T2 * (a + apb * (Z1 + T::one()));
                self.K2[(i, j)] = b / Tp + T2 * apb * (Z2 - T::one());
            }
        }
        // tau = T^-2 A D2qd + T^-1 B Dqd + c_q + K1 e_k + K2 e_(k-1).
        for i in 0..n {
            self.w[i] = (self.qd_next[i] - two * self.qd_now[i] + self.qd_prev[i]) * T2;
            self.e_now[i] = self.qd_now[i] - q[i];
        }
        self.tau.copy_from(&self.data.C.rows(0, n));
        self.tau.gemv(T::one(), &self.A, &self.w, T::one());
        for i in 0..n {
            self.tau[i] += self.damping[i] * (self.qd_next[i] - self.qd_now[i]) / Tp;
        }
        self.tau.gemv(T::one(), &self.K1, &self.e_now, T::one());
        self.tau.gemv(T::one(), &self.K2, &self.e_prev, T::one());
        // Shift the history.
        self.qd_prev.copy_from(&self.qd_now);
        self.qd_now.copy_from(&self.qd_next);
        self.e_prev.copy_from(&self.e_now);
        self.q_prev.copy_from(q);
        &self.tau
    }
}

impl Controller for Collocated<f64> {
    fn name(&self) -> &str {
        match (self.config.law, self.config.static_compensation) {
            (JointLaw::ComputedTorque { simplified: true, .. }, _) => "computed_torque_simplified",
            (JointLaw::ComputedTorque { .. }, _) => "computed_torque",
            (JointLaw::Discrete, true) => "collocated_static",
            (JointLaw::Discrete, false) => "collocated",
        }
    }

    fn reset(&mut self) {
        self.restart();
    }

    /// One sample of (5.3), with the timing convention of the crate docs.
    fn step(&mut self, _k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> &DVector<f64> {
        self.step_with(&y.q, &y.delta, d.next, d.now)
    }

    fn report(&self) -> StepReport {
        self.report
    }
}
