//! The adaptive self-tuning non-collocated control (§4, Fig. 7): (4.7) + (4.8) with parameters
//! estimated on line by recursive least squares (4.5)-(4.6) on the regression (4.1)-(4.4).
//!
//! Regression. `y_k = [Delta v_k; Delta w_k] = T^-1 [Delta^2 p_k; Delta^2 eps_k]` (4.1), and
//! `y_k = Theta phi_k`, `phi_k = [u_k; 1]`, `Theta = [E, -T E c]` (4.3)-(4.4), `B_pp = B_pe = 0`.
//!
//! Which torques does `Delta^2 p_k = p_k - 2 p_(k-1) + p_(k-2)` depend on? With the torque held over
//! each period (zero-order hold), the second difference of the sampled motion is the acceleration
//! weighted by a triangle of width `2T` centred at `t_(k-1)`:
//! `Delta^2 p_k = int_(t_(k-2))^(t_k) (T - |t - t_(k-1)|) p_ddot(t) dt`. The torque enters through
//! the two periods around `t_(k-1)` with weights 1/2 each, and the spring through `eps(t_(k-1))`.
//! The pairing that matches the data is therefore ([`Pairing::Centred`])
//! `u_k = [T (tau_(k-2,k-1) + tau_(k-1,k)) / 2; -T K_s eps_(k-1) - K_d (eps_k - eps_(k-2)) / 2]`,
//! with `tau_(a,b)` the torque applied over `[t_a, t_b)`, excitation included.
//! The literal reading of (4.3) with the backward-difference model (2.7) ([`Pairing::Literal`])
//! pairs `Delta^2 p_k` with the single torque held over `[t_(k-1), t_k)` and with `eps_k`; when the
//! excitation changes every sample that is a different regression, and its estimate is biased.
//!
//! Control. At sample `k` (paper's `k+1`, see the crate docs), with the estimate `E^e`,
//! `A^e = (E^e)^-1`, `c^e = -T^-1 A^e theta_c` and
//! `w = Delta^2 p^d + (Z1_bar + 2I) e_k + (Z2_bar - I) e_(k-1)`:
//! `tau_bar = T^-2 A^e_pp w + c^e_p` (4.7),
//! `tau_hat = K1_hat eps_k + K2_hat eps_(k-1) + (K1_hat + K2_hat) K_s^-1 (c^e_eps + T^-2 A^e_ep w)` (4.8),
//! with the fast gains (3.8) from the blocks of `E^e` directly. Persistent excitation (§5.3):
//! zero-mean triangular torques of amplitude 50 N m, period `3T` on joint 1 and `5T` on joint 2
//! (joint `i` gets `(2i + 1) T`); a sampled triangle of odd period is made zero-mean by removing
//! its mean over one period. It is added from the second sample on, so that the default initial
//! state of the simulator (static equilibrium under the first torque) is that of the control torque.
//!
//! The step needs no robot model: only `K_s`, `K_d`, `T`, the poles and the estimator. The model
//! is used once, at the first sample, for the prior `Theta_0` (E and c at the measured start,
//! "calculated using inverse kinematic relations at the start of the trajectory assuming static
//! deflections"), unless a prior is given.

use crate::StepReport;
use crate::poles::Pole;
#[cfg(feature = "std")]
use crate::{Controller, Desired, Measurement};
use flexarm_estimation::{Rls, RlsConfig, RlsStep};
use flexarm_numeric::{Lu, Real, lit};
use flexarm_timescale::{self as ts, FastWorkspace, TimescaleError};
use nalgebra::{DMatrix, DVector};
#[cfg(feature = "std")]
use {
    alloc::{format, string::String, vec, vec::Vec},
    flexarm_dynamics::{self as dy, Data},
    flexarm_model::Model,
};

/// How the regression pairs `Delta^2 p_k` with torques and deflections (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub enum Pairing {
    /// Centred at `t_(k-1)`: the mean of the two torques held around it, `eps_(k-1)`. Matches the data.
    Centred,
    /// The paper's (4.3) read with (2.7): the torque held over `[t_(k-1), t_k)`, `eps_k`, `Delta eps_k`.
    Literal,
}

/// The persistent excitation of §5.3.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct Excitation {
    /// Amplitude (N m).
    pub amplitude: f64,
}

impl Excitation {
    /// §5.3: 50 N m.
    pub fn bodur_sezer_1993() -> Excitation {
        Excitation { amplitude: 50.0 }
    }
    /// Zero-mean triangular value for joint `i` at sample `k`: period `(2i + 3)` samples.
    pub fn value(&self, joint: usize, k: usize) -> f64 {
        let period = 2 * joint + 3;
        let tri = |j: usize| {
            let phase = (j % period) as f64 / period as f64;
            let d = phase - 0.5;
            self.amplitude * (1.0 - 4.0 * if d < 0.0 { -d } else { d })
        };
        let mean = (0..period).map(tri).sum::<f64>() / period as f64;
        tri(k) - mean
    }
}

/// Settings of [`Adaptive`].
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveConfig {
    /// Slow double pole.
    pub slow: Pole,
    /// Fast double pole.
    pub fast: Pole,
    /// The estimator.
    pub rls: RlsConfig,
    /// Regression pairing.
    pub pairing: Pairing,
    /// Persistent excitation (None: off).
    pub excitation: Option<Excitation>,
}

impl AdaptiveConfig {
    /// §5.3: poles from s = -20 / -60 (with T = 5 ms), RLS (0.8, 20 I, reset above 50), 50 N m excitation, centred pairing.
    pub fn bodur_sezer_1993() -> AdaptiveConfig {
        AdaptiveConfig {
            slow: Pole::bodur_sezer_slow(),
            fast: Pole::bodur_sezer_fast(),
            rls: RlsConfig::bodur_sezer_1993(),
            pairing: Pairing::Centred,
            excitation: Some(Excitation::bodur_sezer_1993()),
        }
    }
}

/// The model-free part of the adaptive controller: estimator, history and the laws (4.7)-(4.8),
/// generic over the scalar (f64, f32). Construction allocates; [`AdaptiveCore::step`] does not.
#[derive(Clone, Debug)]
pub struct AdaptiveCore<T: Real> {
    n: usize,
    m: usize,
    T: T,
    zs: (T, T),
    zf: (T, T),
    pairing: Pairing,
    excitation: Option<Excitation>,
    K_s: DVector<T>,
    K_d: DVector<T>,
    /// The estimator of `Theta = [E, -T E c]`.
    pub rls: Rls<T>,
    fast_ws: FastWorkspace<T>,
    K1_hat: DMatrix<T>,
    K2_hat: DMatrix<T>,
    A_hat: DMatrix<T>,
    c_hat: DVector<T>,
    lu: Lu<T>,
    col: DVector<T>,
    // History: X = [p; eps] at k-1, k-2; applied torques over the last two periods; errors.
    X1: DVector<T>,
    X2: DVector<T>,
    tau_app1: DVector<T>,
    tau_app2: DVector<T>,
    e_prev: DVector<T>,
    samples: usize,
    phi: DVector<T>,
    y: DVector<T>,
    w: DVector<T>,
    tmp_m: DVector<T>,
    tau: DVector<T>,
    /// What the last step did.
    pub report: StepReport,
    /// The last estimator step.
    pub last_rls: RlsStep<T>,
}

impl<T: Real> AdaptiveCore<T> {
    /// A core for `n` actual and `m` fictitious joints with the given spring constants, sampling
    /// period `T` (s) and prior `Theta_0`.
    pub fn new(
        n: usize,
        m: usize,
        K_s: &[f64],
        K_d: &[f64],
        config: &AdaptiveConfig,
        T: f64,
        theta0: DMatrix<T>,
    ) -> Result<AdaptiveCore<T>, TimescaleError> {
        if m > n {
            return Err(TimescaleError::Underactuated { n, m });
        }
        let (zs, zf) = (config.slow.z(T), config.fast.z(T));
        ts::check_pole("slow", zs)?;
        ts::check_pole("fast", zf)?;
        let N = n + m;
        assert_eq!(theta0.shape(), (N, N + 1), "Theta_0 must be (n+m) x (n+m+1)");
        let pair = |p: Pole| {
            let (a, b) = p.double(T);
            (lit::<T>(a), lit::<T>(b))
        };
        Ok(AdaptiveCore {
            n,
            m,
            T: lit(T),
            zs: pair(config.slow),
            zf: pair(config.fast),
            pairing: config.pairing,
            excitation: config.excitation,
            K_s: DVector::from_iterator(m, K_s.iter().map(|&k| lit(k))),
            K_d: DVector::from_iterator(m, K_d.iter().map(|&k| lit(k))),
            rls: Rls::with_prior(theta0, config.rls),
            fast_ws: FastWorkspace::new(n, m),
            K1_hat: DMatrix::zeros(n, m),
            K2_hat: DMatrix::zeros(n, m),
            A_hat: DMatrix::zeros(N, N),
            c_hat: DVector::zeros(N),
            lu: Lu::new(N),
            col: DVector::zeros(N),
            X1: DVector::zeros(N),
            X2: DVector::zeros(N),
            tau_app1: DVector::zeros(n),
            tau_app2: DVector::zeros(n),
            e_prev: DVector::zeros(n),
            samples: 0,
            phi: DVector::zeros(N + 1),
            y: DVector::zeros(N),
            w: DVector::zeros(n),
            tmp_m: DVector::zeros(m),
            tau: DVector::zeros(n),
            report: StepReport::default(),
            last_rls: RlsStep { prediction_error: T::zero(), reset: false, rejected: false },
        })
    }

    /// Back to the state after construction, with the prior `theta0`: history cleared, `P = P_0`. Allocation-free.
    pub fn restart(&mut self, theta0: &DMatrix<T>) {
        self.rls.set_theta(theta0);
        self.rls.reset_covariance();
        self.samples = 0;
        self.tau.fill(T::zero());
        self.tau_app1.fill(T::zero());
        self.tau_app2.fill(T::zero());
        self.report = StepReport::default();
    }

    /// The estimated `E` (first `n+m` columns of `Theta`).
    pub fn estimated_E(&self) -> nalgebra::DMatrixView<'_, T> {
        let N = self.n + self.m;
        self.rls.theta().view((0, 0), (N, N))
    }

    /// Parameters `A^e = (E^e)^-1`, `c^e = -T^-1 A^e theta_c` from the estimate (held as `A_hat`, `c_hat`,
    /// so that they cannot be read as the eps-blocks `A_ee`, `c_e`); false if `E^e` is singular.
    pub fn parameters(&mut self) -> bool {
        let N = self.n + self.m;
        let theta = self.rls.theta();
        if !self.lu.factor(&theta.view((0, 0), (N, N))) {
            return false;
        }
        self.lu.inverse_to(&mut self.A_hat);
        self.col.copy_from(&theta.column(N));
        self.c_hat.gemv(-T::one() / self.T, &self.A_hat, &self.col, T::zero());
        self.A_hat.iter().all(|v| v.is_finite())
    }

    /// One sample: estimator update with the newest data ([`AdaptiveCore::update_estimator`]), the
    /// parameters from the estimate ([`AdaptiveCore::parameters`]), then (4.7) + (4.8) + excitation
    /// ([`AdaptiveCore::control_law`]). `p`, `eps` are the measurements at sample `k`; `pd_*` the
    /// desired end points. Allocation-free.
    pub fn step(
        &mut self,
        k: usize,
        p: &DVector<T>,
        eps: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) -> &DVector<T> {
        self.report = StepReport::default();
        if p.iter().chain(eps.iter()).any(|v| !v.is_finite()) {
            self.report.degraded = true;
            self.report.estimator_rejected = true;
            return &self.tau;
        }
        self.update_estimator(p, eps, pd_now);
        let ok = self.parameters();
        self.control_law(k, ok, p, eps, pd_next, pd_now, pd_prev);
        &self.tau
    }

    /// The RLS update (4.6) on the regression (4.1)-(4.4) with the newest sample (from the third sample on).
    pub fn update_estimator(&mut self, p: &DVector<T>, eps: &DVector<T>, pd_now: &DVector<T>) {
        let (n, m, N, Tp) = (self.n, self.m, self.n + self.m, self.T);
        if self.samples == 0 {
            self.X1.rows_mut(0, n).copy_from(p);
            self.X1.rows_mut(n, m).copy_from(eps);
            self.X2.copy_from(&self.X1);
            for i in 0..n {
                self.e_prev[i] = pd_now[i] - p[i];
            }
        }
        if self.samples >= 2 {
            let half: T = lit(0.5);
            for i in 0..N {
                let x0 = if i < n { p[i] } else { eps[i - n] };
                self.y[i] = (x0 - (self.X1[i] + self.X1[i]) + self.X2[i]) / Tp;
            }
            for i in 0..n {
                self.phi[i] = Tp
                    * match self.pairing {
                        Pairing::Centred => (self.tau_app1[i] + self.tau_app2[i]) * half,
                        Pairing::Literal => self.tau_app1[i],
                    };
            }
            for j in 0..m {
                let (e0, e1, e2) = (eps[j], self.X1[n + j], self.X2[n + j]);
                self.phi[n + j] = match self.pairing {
                    Pairing::Centred => -Tp * self.K_s[j] * e1 - self.K_d[j] * (e0 - e2) * half,
                    Pairing::Literal => -Tp * self.K_s[j] * e0 - self.K_d[j] * (e0 - e1),
                };
            }
            self.phi[N] = T::one();
            self.last_rls = self.rls.update(&self.phi, &self.y);
            self.report.estimator_reset = self.last_rls.reset;
            self.report.estimator_rejected = self.last_rls.rejected;
        }
    }

    /// Fast gains (3.8) from the estimate, the laws (4.7) + (4.8) and the excitation; shifts the history.
    /// `parameters_ok` is the result of [`AdaptiveCore::parameters`] this sample.
    pub fn control_law(
        &mut self,
        k: usize,
        parameters_ok: bool,
        p: &DVector<T>,
        eps: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) {
        let (n, m, Tp) = (self.n, self.m, self.T);
        let ok = parameters_ok && {
            let E = self.rls.theta();
            let E_ep = E.view((n, 0), (m, n));
            let E_ee = E.view((n, n), (m, m));
            ts::fast_gains_from(
                &E_ep,
                &E_ee,
                &self.K_s,
                Tp,
                self.zf.0,
                self.zf.1,
                &mut self.fast_ws,
                &mut self.K1_hat,
                &mut self.K2_hat,
            )
            .is_ok()
        };
        if !ok {
            self.report.degraded = true;
        }
        // w = D2p^d + (Z1 + 2) e_k + (Z2 - 1) e_(k-1).
        let two = T::one() + T::one();
        for i in 0..n {
            let e = pd_now[i] - p[i];
            self.w[i] = pd_next[i] - two * pd_now[i]
                + pd_prev[i]
                + (self.zs.0 + two) * e
                + (self.zs.1 - T::one()) * self.e_prev[i];
            self.e_prev[i] = e;
        }
        let T2 = T::one() / (Tp * Tp);
        // (4.7)
        self.tau.copy_from(&self.c_hat.rows(0, n));
        self.tau.gemv(T2, &self.A_hat.view((0, 0), (n, n)), &self.w, T::one());
        // (4.8): tmp = K_s^-1 (c^e_eps + T^-2 A^e_ep w), then K1 eps_k + K2 eps_(k-1) + (K1 + K2) tmp.
        self.tmp_m.copy_from(&self.c_hat.rows(n, m));
        self.tmp_m.gemv(T2, &self.A_hat.view((n, 0), (m, n)), &self.w, T::one());
        for j in 0..m {
            self.tmp_m[j] /= self.K_s[j];
        }
        for j in 0..m {
            let (a, b) = (eps[j] + self.tmp_m[j], self.X1[n + j] + self.tmp_m[j]);
            for i in 0..n {
                self.tau[i] += self.K1_hat[(i, j)] * a + self.K2_hat[(i, j)] * b;
            }
        }
        if let (Some(ex), true) = (self.excitation, self.samples > 0) {
            for i in 0..n {
                self.tau[i] += lit::<T>(ex.value(i, k));
            }
        }
        // History.
        self.X2.copy_from(&self.X1);
        self.X1.rows_mut(0, n).copy_from(p);
        self.X1.rows_mut(n, m).copy_from(eps);
        self.tau_app2.copy_from(&self.tau_app1);
        self.tau_app1.copy_from(&self.tau);
        self.samples += 1;
    }
}

#[cfg(feature = "std")]
/// `Theta = [E, -T E c]` of the model at the state `(x, v)`: the prior, and the true value in tests.
pub fn model_theta(model: &Model, x: &DVector<f64>, v: &DVector<f64>, T: f64) -> Option<DMatrix<f64>> {
    let N = model.nv();
    let mut data = Data::<f64>::new(model);
    let cm = dy::cartesian_model(model, &mut data, x, v, 1e8).ok()?;
    let mut A = DMatrix::zeros(N, N);
    let n = model.n();
    A.view_mut((0, 0), (n, n)).copy_from(&cm.A_pp);
    A.view_mut((0, n), (n, N - n)).copy_from(&cm.A_pe);
    A.view_mut((n, 0), (N - n, n)).copy_from(&cm.A_ep);
    A.view_mut((n, n), (N - n, N - n)).copy_from(&cm.A_ee);
    let E = A.try_inverse()?;
    let mut cvec = DVector::zeros(N);
    cvec.rows_mut(0, n).copy_from(&cm.c_p);
    cvec.rows_mut(n, N - n).copy_from(&cm.c_e);
    let mut theta = DMatrix::zeros(N, N + 1);
    theta.view_mut((0, 0), (N, N)).copy_from(&E);
    theta.set_column(N, &(-(&E * cvec) * T));
    Some(theta)
}

#[cfg(feature = "std")]
/// The adaptive controller on the simulator's f64 interface, with the core in scalar `T`
/// (f64, or f32 as on an embedded target: measurements are rounded to `T`, torques widened back).
///
/// With a given prior nothing but the core runs in a step. Without one, the first step after
/// construction or [`Controller::reset`] computes the prior from the model at the measured start
/// (this initialisation allocates once); every later step is allocation-free.
#[derive(Clone, Debug)]
pub struct Adaptive<T: Real = f64> {
    model: Model,
    period: f64,
    given_prior: Option<DMatrix<T>>,
    prior_ready: bool,
    core: AdaptiveCore<T>,
    p: DVector<T>,
    eps: DVector<T>,
    pd: [DVector<T>; 3],
    tau: DVector<f64>,
    report: StepReport,
    name: &'static str,
    /// Diagnostics: `Theta` row-major, then the a-priori prediction error and the reset count.
    diag: Vec<f64>,
}

#[cfg(feature = "std")]
impl<T: Real> Adaptive<T> {
    /// An adaptive controller at sampling period `T` (s); `prior` is `Theta_0`, or `None` to compute
    /// it from `model` at the first measurement. Fails for `m > n` or an unstable pole.
    pub fn new(
        model: &Model,
        config: &AdaptiveConfig,
        T: f64,
        prior: Option<DMatrix<f64>>,
    ) -> Result<Adaptive<T>, TimescaleError> {
        let (n, m) = (model.n(), model.m());
        let given_prior = prior.map(|t| t.map(lit::<T>));
        let theta0 = given_prior.clone().unwrap_or_else(|| DMatrix::zeros(n + m, n + m + 1));
        let core = AdaptiveCore::<T>::new(n, m, model.stiffness(), model.spring_damping(), config, T, theta0)?;
        Ok(Adaptive {
            model: model.clone(),
            period: T,
            prior_ready: given_prior.is_some(),
            given_prior,
            core,
            p: DVector::zeros(n),
            eps: DVector::zeros(m),
            pd: [DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)],
            tau: DVector::zeros(n),
            report: StepReport::default(),
            name: match config.pairing {
                Pairing::Centred => "adaptive",
                Pairing::Literal => "adaptive_literal",
            },
            diag: vec![0.0; (n + m) * (n + m + 1) + 2],
        })
    }

    /// The model-free core.
    pub fn core(&self) -> &AdaptiveCore<T> {
        &self.core
    }
}

#[cfg(feature = "std")]
impl<T: Real> Controller for Adaptive<T> {
    fn name(&self) -> &str {
        self.name
    }

    fn period(&self) -> f64 {
        self.period
    }

    fn reset(&mut self) {
        match &self.given_prior {
            Some(t0) => {
                self.core.restart(t0);
                self.prior_ready = true;
            }
            None => self.prior_ready = false,
        }
        self.report = StepReport::default();
    }

    fn step(&mut self, k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> &DVector<f64> {
        let (n, m) = (self.model.n(), self.model.m());
        if !self.prior_ready {
            // Initialisation: the prior from the model at the measured start, at rest.
            let x = DVector::from_iterator(n + m, y.q.iter().chain(y.delta.iter()).copied());
            match model_theta(&self.model, &x, &DVector::zeros(n + m), self.period) {
                Some(t0) => self.core.restart(&t0.map(lit::<T>)),
                None => {
                    self.report = StepReport { degraded: true, ..StepReport::default() };
                    return &self.tau;
                }
            }
            self.prior_ready = true;
        }
        for i in 0..n {
            self.p[i] = lit(y.p[i]);
            self.pd[0][i] = lit(d.next[i]);
            self.pd[1][i] = lit(d.now[i]);
            self.pd[2][i] = lit(d.prev[i]);
        }
        for j in 0..m {
            self.eps[j] = lit(y.delta[j]);
        }
        let tau = self.core.step(k, &self.p, &self.eps, &self.pd[0], &self.pd[1], &self.pd[2]);
        for i in 0..n {
            self.tau[i] = nalgebra::try_convert::<T, f64>(tau[i]).unwrap_or(f64::NAN);
        }
        self.report = self.core.report;
        let theta = self.core.rls.theta();
        let (rows, cols) = theta.shape();
        for r in 0..rows {
            for c_ in 0..cols {
                self.diag[r * cols + c_] = nalgebra::try_convert::<T, f64>(theta[(r, c_)]).unwrap_or(f64::NAN);
            }
        }
        self.diag[rows * cols] =
            nalgebra::try_convert::<T, f64>(self.core.last_rls.prediction_error).unwrap_or(f64::NAN);
        self.diag[rows * cols + 1] = self.core.rls.resets() as f64;
        &self.tau
    }

    fn report(&self) -> StepReport {
        self.report
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let N = self.model.nv();
        let mut names = Vec::new();
        for r in 0..N {
            for c_ in 0..=N {
                names.push(format!("theta_{}_{}", r + 1, c_ + 1));
            }
        }
        names.push("prediction_error".into());
        names.push("resets".into());
        names
    }

    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
