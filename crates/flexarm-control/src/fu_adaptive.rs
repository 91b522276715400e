//! Fu, Gonzalez & Lee's adaptive joint controllers (§§5.8.1-5.8.2), per joint, on the rigid design
//! model's gravity and diagonal inertia only (the seed neglects the coupling).
//!
//! **MRAC** ([`Mrac`], Dubowsky & DesForges, (5.8-1)-(5.8-8)). Reference model
//! `a y_ddot + b y_dot + y = r` with `a = 1/omega_n^2`, `b = 2 zeta/omega_n` (5.8-2), driven by
//! `r = q^d`. The printed law adapts the closed-loop coefficients `alpha`, `beta` of
//! `alpha x_ddot + beta x_dot + x = r` (5.8-3), not gains; here `alpha_hat`, `beta_hat` are the
//! commanded coefficients and the PD servo realises them on the nominal inertia:
//! `K_p = J_nom / alpha_hat`, `K_v = beta_hat K_p` (so that `J_nom x_ddot + K_v x_dot + K_p x = K_p r`
//! has them), `J_nom = D_ii(q_seed)`; the true inertia's departure is what the adaptation absorbs.
//! Steepest descent on `J = eps^2 / 2`, `eps = k_2 e_ddot + k_1 e_dot + k_0 e`, `e = y - x` (5.8-4):
//! `alpha_hat_dot = mu eps (k_2 u_ddot + k_1 u_dot + k_0 u)` (5.8-5), the same for `beta_hat` with
//! `w` (5.8-6), `u`, `w` the sensitivity filters (5.8-7), (5.8-8); the seed has no rate, here `mu`.
//! The model and filters advance by the exact zero-order-hold transition of their common
//! dynamics; `x_ddot` is the backward difference of the measured rate. Gravity is fed forward
//! (`c(q)` of the design model at the measured `q`). `alpha_hat`, `beta_hat` are kept at or
//! above 5 % of the model's `a`, `b` (a safeguard the seed does not state).
//!
//! **AR self-tuning** ([`ArSelfTuning`], Koivo & Guo, (5.8-9)-(5.8-17)). Per joint an AR model of
//! order `n` with the constant term, `2n + 1` parameters `(a^0, a^1..a^n, b^1..b^n)` ((5.8-12); the
//! `b_i^0` of (5.8-11) is a misprint), identified by RLS with forgetting `mu` (5.8-13), (5.8-14);
//! the one-step-ahead law (5.8-17). Timing, as the seed's indices say: at sample `k` the law
//! computes `u(k+1)`, which is applied over `[t_(k+1), t_(k+2))`; the torque applied over
//! `[t_k, t_(k+1))` is the one computed at `k - 1` (one period of computation delay).
//! `y^d(k+2)` is `q^d_k + 2T q_dot^d_k + 2T^2 q_ddot^d_k`. The prior is the zero-order-hold
//! discretisation of `D_ii(q_seed) x_ddot + b_i x_dot = u - c_i(q_seed)`; an optional declared
//! excitation adds a seeded +-amplitude sequence to `u`. `|b^1| <= 1e-9` with `gamma = 0`
//! degrades the step (the last torque is held).

use crate::joint_target::{JointTarget, Rates};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad, per_joint};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_estimation::{ResetRule, Rls, RlsConfig, RlsForm};
use flexarm_model::Model;
use flexarm_numeric::to_f64;
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// The exact transition over `T` of `a y_ddot + b y_dot + y = r` with `r` held: `(Phi, Gamma)`.
fn second_order_zoh(a: f64, b: f64, T: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let A = Matrix2::new(0.0, 1.0, -1.0 / a, -b / a);
    let B = Vector2::new(0.0, 1.0 / a);
    // exp([[A, B], [0, 0]] T) by RK4 with fine steps (the system is tiny and the result exact to rounding).
    let steps = 256;
    let h = T / steps as f64;
    let f = |z: &nalgebra::Matrix2x3<f64>| {
        let Phi = z.fixed_view::<2, 2>(0, 0);
        let Gam = z.fixed_view::<2, 1>(0, 2);
        let mut out = nalgebra::Matrix2x3::zeros();
        out.fixed_view_mut::<2, 2>(0, 0).copy_from(&(A * Phi));
        out.fixed_view_mut::<2, 1>(0, 2).copy_from(&(A * Gam + B));
        out
    };
    let mut z = nalgebra::Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    for _ in 0..steps {
        let k1 = f(&z);
        let k2 = f(&(z + k1 * (h / 2.0)));
        let k3 = f(&(z + k2 * (h / 2.0)));
        let k4 = f(&(z + k3 * h));
        z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    (z.fixed_view::<2, 2>(0, 0).into_owned(), z.fixed_view::<2, 1>(0, 2).into_owned())
}

/// Settings of [`Mrac`]: per joint (n entries) where a list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MracConfig {
    /// Model natural frequencies `omega_n > 0` (rad/s).
    pub omega_n: Vec<f64>,
    /// Model damping ratios `zeta > 0`.
    pub zeta: Vec<f64>,
    /// Weights `(k_0, k_1, k_2)` of (5.8-4), not all zero.
    pub weights: (f64, f64, f64),
    /// Adaptation rate `mu > 0`.
    pub rate: f64,
    /// Where `x_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for MracConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        let n = model.n();
        per_joint("controller.omega_n", &self.omega_n, n, |v| v > 0.0, "positive")?;
        per_joint("controller.zeta", &self.zeta, n, |v| v > 0.0, "positive")?;
        let w = self.weights;
        let k = [w.0, w.1, w.2];
        if k.iter().any(|v| !v.is_finite()) || k.iter().all(|v| *v == 0.0) {
            return Err(bad("controller.weights", format!("{w:?}: finite and not all zero (5.8-4)")));
        }
        spec::positive("rate", self.rate, "")
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Mrac::<S>::new(model, self, T, seed)))
    }
}

/// Dubowsky & DesForges' model-referenced adaptive control, generic over the scalar.
#[derive(Clone, Debug)]
pub struct Mrac<T: Real = f64> {
    /// While set, the adapted coefficients are held ([`Law::freeze_adaptation`]).
    frozen: bool,
    model: Model,
    data: Data<T>,
    target: JointTarget<T>,
    Tp: T,
    a: DVector<T>,
    b: DVector<T>,
    J_nom: DVector<T>,
    Phi: Vec<Matrix2<T>>,
    Gam: Vec<Vector2<T>>,
    k: [T; 3],
    mu: T,
    started: bool,
    report: StepReport,
    y: Vec<Vector2<T>>,
    u: Vec<Vector2<T>>,
    w: Vec<Vector2<T>>,
    alpha: DVector<T>,
    beta: DVector<T>,
    qd_prev: DVector<T>,
    x: DVector<T>,
    tau: DVector<T>,
    diag: Vec<f64>,
}

impl<T: Real> Mrac<T> {
    /// A controller for `model` at period `T`, the nominal inertia at `ik_seed` (the registry
    /// checks the parameters).
    pub fn new(model: &Model, config: &MracConfig, T: f64, ik_seed: &[f64]) -> Mrac<T> {
        let n = model.n();
        let a: Vec<f64> = config.omega_n.iter().map(|w| 1.0 / (w * w)).collect();
        let b: Vec<f64> = config.omega_n.iter().zip(&config.zeta).map(|(w, z)| 2.0 * z / w).collect();
        let mut d = Data::<f64>::new(model);
        let mut x = DVector::zeros(model.nv());
        x.rows_mut(0, n).copy_from_slice(ik_seed);
        let D = dy::inertia(model, &mut d, &x);
        let J_nom: Vec<f64> = (0..n).map(|i| D[(i, i)]).collect();
        let zoh: Vec<(Matrix2<f64>, Vector2<f64>)> = (0..n).map(|i| second_order_zoh(a[i], b[i], T)).collect();
        let v = |s: &[f64]| DVector::from_iterator(n, s.iter().map(|&x| lit::<T>(x)));
        Mrac {
            frozen: false,
            model: model.clone(),
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            Tp: lit(T),
            a: v(&a),
            b: v(&b),
            J_nom: v(&J_nom),
            Phi: zoh.iter().map(|(P, _)| P.map(lit)).collect(),
            Gam: zoh.iter().map(|(_, G)| G.map(lit)).collect(),
            k: [lit(config.weights.0), lit(config.weights.1), lit(config.weights.2)],
            mu: lit(config.rate),
            started: false,
            report: StepReport::default(),
            y: alloc::vec![Vector2::zeros(); n],
            u: alloc::vec![Vector2::zeros(); n],
            w: alloc::vec![Vector2::zeros(); n],
            alpha: v(&a),
            beta: v(&b),
            qd_prev: DVector::zeros(n),
            x: DVector::zeros(model.nv()),
            tau: DVector::zeros(n),
            diag: alloc::vec![0.0; 4 * n],
        }
    }

    /// The gains `(K_p, K_v)` in use for joint `i`.
    pub fn gains(&self, i: usize) -> (T, T) {
        let kp = self.J_nom[i] / self.alpha[i];
        (kp, self.beta[i] * kp)
    }
}

impl<T: Real> Law<T> for Mrac<T> {
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn reset(&mut self) {
        self.target.restart();
        self.started = false;
        self.frozen = false;
        self.report = StepReport::default();
        self.alpha.copy_from(&self.a);
        self.beta.copy_from(&self.b);
    }
    fn freeze_adaptation(&mut self, frozen: bool) {
        self.frozen = frozen;
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.tau;
        }
        if !self.started {
            // The model starts where the arm is, at rest.
            for i in 0..n {
                self.y[i] = Vector2::new(y.q[i], T::zero());
                self.u[i] = Vector2::zeros();
                self.w[i] = Vector2::zeros();
            }
            self.qd_prev.copy_from(&self.target.qd);
            self.started = true;
        }
        for i in 0..n {
            self.x[i] = y.q[i];
        }
        let g = dy::gravity(&self.model, &mut self.data, &self.x);
        let [k0, k1, k2] = self.k;
        let Tp = self.Tp;
        let floor: T = lit(0.05);
        for i in 0..n {
            let (a, b) = (self.a[i], self.b[i]);
            let r = self.target.q_d[i];
            let (ym, ymd) = (self.y[i][0], self.y[i][1]);
            let ymdd = (r - ym - b * ymd) / a;
            let (u, ud) = (self.u[i][0], self.u[i][1]);
            let udd = (-ymdd - u - b * ud) / a;
            let (w, wd) = (self.w[i][0], self.w[i][1]);
            let wdd = (-ymd - w - b * wd) / a;
            let (xq, xd) = (y.q[i], self.target.qd[i]);
            let xdd = (xd - self.qd_prev[i]) / Tp;
            let (e, ed, edd) = (ym - xq, ymd - xd, ymdd - xdd);
            // (5.8-4)-(5.8-6).
            let eps = k2 * edd + k1 * ed + k0 * e;
            let alpha = self.alpha[i] + Tp * self.mu * eps * (k2 * udd + k1 * ud + k0 * u);
            let beta = self.beta[i] + Tp * self.mu * eps * (k2 * wdd + k1 * wd + k0 * w);
            if !self.frozen {
                self.alpha[i] = if alpha < floor * a { floor * a } else { alpha };
                self.beta[i] = if beta < floor * b { floor * b } else { beta };
            }
            let kp = self.J_nom[i] / self.alpha[i];
            let kv = self.beta[i] * kp;
            self.tau[i] = kp * (r - xq) - kv * xd + g[i];
            // Advance the model and the filters over the period, their inputs held.
            self.y[i] = self.Phi[i] * self.y[i] + self.Gam[i] * r;
            self.u[i] = self.Phi[i] * self.u[i] + self.Gam[i] * (-ymdd);
            self.w[i] = self.Phi[i] * self.w[i] + self.Gam[i] * (-ymd);
            self.diag[i] = to_f64(self.alpha[i]);
            self.diag[n + i] = to_f64(self.beta[i]);
            self.diag[2 * n + i] = to_f64(ym);
            self.diag[3 * n + i] = to_f64(eps);
        }
        self.qd_prev.copy_from(&self.target.qd);
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        let n = self.model.n();
        let mut v = Vec::new();
        for name in ["alpha", "beta", "y_model", "eps"] {
            for i in 1..=n {
                v.push(format!("{name}_{i}"));
            }
        }
        v
    }
    /// `alpha_hat_i`, `beta_hat_i`, the model output `y_i` at the sample, `eps_i` of (5.8-4).
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}

/// Settings of [`ArSelfTuning`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArSelfTuningConfig {
    /// AR order `n >= 1`.
    pub order: usize,
    /// Forgetting factor `mu` in (0, 1].
    pub forgetting: f64,
    /// Initial covariance `P_0 = p0 I`, > 0.
    pub p0: f64,
    /// Effort weights `gamma_i >= 0` (n).
    pub gamma: Vec<f64>,
    /// Declared excitation: a seeded +-amplitude sequence added to `u` (N m), or none.
    #[serde(default)]
    pub excitation: Option<f64>,
}

impl ControllerConfig for ArSelfTuningConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        if self.order == 0 {
            return Err(bad("controller.order", "the AR order must be at least 1 (5.8-9)".into()));
        }
        let mu = self.forgetting;
        if !(mu > 0.0 && mu <= 1.0) {
            return Err(bad("controller.forgetting", format!("mu = {mu} must be in (0, 1] (5.8-14)")));
        }
        spec::positive("p0", self.p0, "")?;
        per_joint("controller.gamma", &self.gamma, model.n(), |v| v >= 0.0, ">= 0 (5.8-16)")?;
        spec::amplitude("excitation", self.excitation)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| ArSelfTuning::<S>::new(model, self, T, seed)))
    }
}

/// Koivo & Guo's AR self-tuning controller, generic over the scalar.
#[derive(Clone, Debug)]
pub struct ArSelfTuning<T: Real = f64> {
    /// While set, the adapted coefficients are held ([`Law::freeze_adaptation`]).
    frozen: bool,
    model: Model,
    config: ArSelfTuningConfig,
    data: Data<T>,
    target: JointTarget<T>,
    rls: Vec<Rls<T>>,
    prior: Vec<DMatrix<T>>,
    hist_y: Vec<DVector<T>>,
    hist_u: Vec<DVector<T>>,
    psi: DVector<T>,
    obs: DVector<T>,
    gamma: DVector<T>,
    Tp: T,
    started: bool,
    u_now: DVector<T>,
    u_next: DVector<T>,
    rng: flexarm_numeric::rng::XorShift64,
    report: StepReport,
    x: DVector<T>,
    diag: Vec<f64>,
}

impl<T: Real> ArSelfTuning<T> {
    /// A controller for `model` at period `T`; the prior from the design model at `ik_seed`.
    pub fn new(model: &Model, config: &ArSelfTuningConfig, T: f64, ik_seed: &[f64]) -> ArSelfTuning<T> {
        let n = model.n();
        let order = config.order;
        let p = 2 * order + 1;
        let mut d = Data::<f64>::new(model);
        let mut x = DVector::zeros(model.nv());
        x.rows_mut(0, n).copy_from_slice(ik_seed);
        let D = dy::inertia(model, &mut d, &x).clone_owned();
        let g = dy::gravity(model, &mut d, &x).clone_owned();
        let rls_config = RlsConfig {
            forgetting: config.forgetting,
            p0: config.p0,
            reset: ResetRule::Never,
            form: RlsForm::ExponentiallyWeighted,
        };
        let mut rls = Vec::new();
        let mut prior = Vec::new();
        for i in 0..n {
            let theta = ar_prior(D[(i, i)], model.damping()[i], g[i], T, order);
            let th: DMatrix<T> = theta.map(lit);
            rls.push(Rls::with_prior(th.clone(), rls_config));
            prior.push(th);
        }
        ArSelfTuning {
            frozen: false,
            model: model.clone(),
            config: config.clone(),
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, Rates::Tachometer),
            rls,
            prior,
            hist_y: alloc::vec![DVector::zeros(order); n],
            hist_u: alloc::vec![DVector::zeros(order); n],
            psi: DVector::zeros(p),
            obs: DVector::zeros(1),
            gamma: DVector::from_iterator(n, config.gamma.iter().map(|&v| lit(v))),
            Tp: lit(T),
            started: false,
            u_now: DVector::zeros(n),
            u_next: DVector::zeros(n),
            rng: flexarm_numeric::rng::XorShift64::new(1),
            report: StepReport::default(),
            x: DVector::zeros(model.nv()),
            diag: alloc::vec![0.0; n * p],
        }
    }

    /// The current estimates of joint `i`: `(a^0, a^1..a^n, b^1..b^n)`.
    pub fn estimates(&self, i: usize) -> &DMatrix<T> {
        self.rls[i].theta()
    }

    /// Overwrites the estimates of joint `i` (for studies and tests).
    pub fn set_estimates(&mut self, i: usize, theta: &DMatrix<T>) {
        self.rls[i].set_theta(theta);
    }

    fn write_psi(&mut self, i: usize) {
        let order = self.config.order;
        self.psi[0] = T::one();
        for m in 0..order {
            self.psi[1 + m] = self.hist_y[i][m];
            self.psi[1 + order + m] = self.hist_u[i][m];
        }
    }

    fn push(&mut self, i: usize, y: T, u: T) {
        let order = self.config.order;
        for m in (1..order).rev() {
            self.hist_y[i][m] = self.hist_y[i][m - 1];
            self.hist_u[i][m] = self.hist_u[i][m - 1];
        }
        self.hist_y[i][0] = y;
        self.hist_u[i][0] = u;
    }

    fn dither(&mut self) -> f64 {
        if self.rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 }
    }
}

/// The zero-order-hold AR(`order`) parameters of `J x_ddot + f x_dot = u - c`:
/// `a^1 = 1 + E`, `a^2 = -E`, `b^1 = K (T - tau + tau E)`, `b^2 = K (tau - tau E - T E)` with
/// `tau = J/f`, `K = 1/f`, `E = exp(-T/tau)`, `a^0 = -(b^1 + b^2) c` (higher orders zero). `f = 0`
/// takes the double-integrator limit. A `1 x (2 order + 1)` row.
pub fn ar_prior(J: f64, f: f64, c: f64, T: f64, order: usize) -> DMatrix<f64> {
    let p = 2 * order + 1;
    let mut th = DMatrix::zeros(1, p);
    let (a1, a2, b1, b2) = if f > 1e-12 {
        let tau = J / f;
        let K = 1.0 / f;
        let E = (-T / tau).exp();
        (1.0 + E, -E, K * (T - tau + tau * E), K * (tau - tau * E - T * E))
    } else {
        (2.0, -1.0, T * T / (2.0 * J), T * T / (2.0 * J))
    };
    if order >= 2 {
        th[(0, 1)] = a1;
        th[(0, 2)] = a2;
        th[(0, 1 + order)] = b1;
        th[(0, 2 + order)] = b2;
    } else {
        th[(0, 1)] = 1.0;
        th[(0, 2)] = b1 + b2;
    }
    th[(0, 0)] = -(b1 + b2) * c;
    th
}

impl<T: Real> Law<T> for ArSelfTuning<T> {
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn freeze_adaptation(&mut self, frozen: bool) {
        self.frozen = frozen;
    }
    fn reset(&mut self) {
        self.frozen = false;
        self.target.restart();
        self.started = false;
        self.report = StepReport::default();
        for i in 0..self.rls.len() {
            self.rls[i].set_theta(&self.prior[i]);
            self.rls[i].reset_covariance();
        }
        self.rng = flexarm_numeric::rng::XorShift64::new(1);
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        let order = self.config.order;
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.u_now;
        }
        if !self.started {
            // Start at rest: the history holds the present sample; the first torque is the model's gravity.
            for i in 0..n {
                self.x[i] = y.q[i];
            }
            let g = dy::gravity(&self.model, &mut self.data, &self.x);
            for i in 0..n {
                self.u_next[i] = g[i];
                self.hist_y[i].fill(y.q[i]);
                self.hist_u[i].fill(g[i]);
            }
            self.started = true;
        }
        // The torque over [t_k, t_(k+1)) is the one computed at k - 1.
        self.u_now.copy_from(&self.u_next);
        let Tp = self.Tp;
        let two = T::one() + T::one();
        for i in 0..n {
            // Identify with psi(k-1) and y(k) (5.8-13), (5.8-14).
            self.write_psi(i);
            self.obs[0] = y.q[i];
            if !self.frozen {
                let step = self.rls[i].update(&self.psi, &self.obs);
                if step.rejected {
                    self.report.estimator_rejected = true;
                }
            }
            // Shift in y(k), u(k): psi(k).
            let uk = self.u_now[i];
            self.push(i, y.q[i], uk);
            self.write_psi(i);
            let th = self.rls[i].theta();
            let yhat: T = (0..self.psi.len()).map(|j| th[(0, j)] * self.psi[j]).fold(T::zero(), |a, b| a + b);
            // (5.8-17).
            let b1 = th[(0, 1 + order)];
            let mut rest = th[(0, 0)] + th[(0, 1)] * yhat;
            for m in 2..=order {
                rest += th[(0, m)] * self.hist_y[i][m - 2] + th[(0, order + m)] * self.hist_u[i][m - 2];
            }
            let yd2 = self.target.q_d[i] + two * Tp * self.target.qd_d[i] + two * Tp * Tp * self.target.qdd_d[i];
            let den = b1 * b1 + self.gamma[i];
            let tiny: T = lit(1e-9);
            if b1.abs() <= tiny && self.gamma[i] == T::zero() || !(den > T::zero()) {
                self.report.degraded = true;
                self.u_next[i] = self.u_now[i];
            } else {
                self.u_next[i] = -b1 / den * (rest - yd2);
            }
            for j in 0..self.psi.len() {
                self.diag[i * self.psi.len() + j] = to_f64(th[(0, j)]);
            }
        }
        if let Some(amp) = self.config.excitation {
            for i in 0..n {
                let s = self.dither();
                self.u_next[i] += lit::<T>(amp * s);
            }
        }
        self.target.finish(y);
        &self.u_now
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        let (n, order) = (self.model.n(), self.config.order);
        let mut v = Vec::new();
        for i in 1..=n {
            v.push(format!("a0_{i}"));
            for m in 1..=order {
                v.push(format!("a{m}_{i}"));
            }
            for m in 1..=order {
                v.push(format!("b{m}_{i}"));
            }
        }
        v
    }
    /// The estimates `(a^0, a^1..a^n, b^1..b^n)` of every joint.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
