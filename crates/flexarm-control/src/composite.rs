//! The non-collocated composite control (3.10) + (3.15) with calculated parameters (§3, Fig. 6).
//!
//! Slow part (3.10): `tau_bar = T^-2 A_pp D2p^d + T^-1 B_pp Dp^d + c_p + K1_bar e_(k-1) + K2_bar e_(k-2)`,
//! gains (3.12) placing the slow poles of (3.13). Fast part (3.15):
//! `tau_hat = K1_hat eps_(k-1) + K2_hat eps_(k-2) - (K1_hat + K2_hat) eps_bar`, with the
//! quasi-constant deflection `eps_bar` of (3.5) and gains (3.8) placing the fast poles of (3.9).
//! The slow velocity `Delta p_bar` in (3.5) is the measured `Delta p` (measurable, as the paper requires).
//!
//! Parameters `A_pp ... c_eps` come from the model (2.6) either along the desired trajectory (the
//! paper's choice for Fig. 6: the end point at `p^d_k`, the deflection at its quasi-static value
//! `-K_s^-1 (T^-2 A_ep D2p^d + c_eps)` of §4, joint rates from `J_q^-1 Dp^d / T`), or along the
//! measured state (`q_k`, `delta_k` and their backward differences).

use crate::poles::Pole;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data, IkOptions, IkWorkspace};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use flexarm_timescale::{self as ts, DiscreteModel, FastWorkspace, SlowWorkspace, TimescaleError};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Where the model parameters are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ParameterSource {
    /// Along the desired trajectory, with the quasi-static deflection (the paper's Fig. 6).
    DesiredTrajectory,
    /// Along the measured state.
    MeasuredState,
}

/// Settings of [`Composite`] (the sampling period and the IK seed are the scenario's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeConfig {
    /// Slow double pole of (3.13).
    pub slow: Pole,
    /// Fast double pole of (3.9).
    pub fast: Pole,
    /// Where the parameters come from.
    pub parameters: ParameterSource,
    /// Output redefinition for spillover (not in the paper; 1 = the paper's law, bit for bit): the
    /// law feeds back `p_alpha = f(q, 0) + alpha (p - f(q, 0))` instead of the measured end point
    /// `p` (the rigid end point plus a fraction `alpha` of what the bending adds, the "reflected"
    /// or redefined output of Wang & Vidyasagar, 1992, and De Luca & Lanari, 1995), and tracks
    /// `p^d - (1 - alpha) (f(x^d) - f(q^d, 0))` with it, so that the tip still reaches `p^d` when
    /// the bending is the model's quasi-static one. `alpha < 1` moves the zeros of the loop
    /// from the tip towards the joints, where unmodelled modes of a beam no longer drive the
    /// slow loop unstable (`flexarm_report::spillover`). In `(0, 1]`; needs desired-trajectory
    /// parameters.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub output_weight: f64,
    /// Washout of the fast control's deflection error, corner `omega_w` (rad/s; not in the paper;
    /// 0 = the paper's law, bit for bit). The fast control (3.15) drives `delta` to the model's
    /// quasi-static deflection `eps_bar` of (3.5); on a plant whose static bending differs from the
    /// design model's (a beam of more segments than the design's), `delta - eps_bar` does not
    /// vanish at rest, and the fast gains, much larger than the slow ones, hold the end point off
    /// by `K_f/K_s` times that residual. With a washout the law tracks the residual's low
    /// frequencies, `b_k = b_(k-1) + g (delta_k - eps_bar_k - b_(k-1))` with
    /// `g = omega_w T / (1 + omega_w T)` (the low-pass `s = -omega_w` mapped by the paper's
    /// `z = 1/(1 - sT)`; `b` starts at the first residual), and regulates `delta` to `eps_bar + b`: the fast
    /// control acts on the deflection's vibration above `omega_w` only, as the singular
    /// perturbation argument of §3 has it, and the slow loop (3.10) sets the end point at rest.
    /// A first-order high-pass, the classical washout filter (e.g. Franklin, Powell &
    /// Emami-Naeini, *Feedback Control of Dynamic Systems*, on yaw dampers); `omega_w` well below
    /// the first flexible mode. Finite and `>= 0`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub washout: f64,
    /// Inverse kinematics (desired-trajectory parameters; not in a scenario: the standard ones).
    #[serde(skip, default = "IkOptions::standard")]
    pub ik: IkOptions,
}

fn one() -> f64 {
    1.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl ControllerConfig for CompositeConfig {
    /// `composite_redefined` with a redefined output (`output_weight` < 1), else
    /// `composite_washout` with a washout.
    fn variant_name(&self, _: &Model) -> Option<&'static str> {
        if self.output_weight != 1.0 {
            Some("composite_redefined")
        } else if self.washout != 0.0 {
            Some("composite_washout")
        } else {
            None
        }
    }
    const LEGACY_IK_SEED: bool = true;
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, ..Needs::default() }
    }
    fn validate(&self, _: &Model, T: f64, _: &[f64]) -> Result<(), ControlError> {
        spec::pole("controller.slow", self.slow, T)?;
        spec::pole("controller.fast", self.fast, T)?;
        let a = self.output_weight;
        if !(a > 0.0 && a <= 1.0) {
            return Err(spec::bad("controller.output_weight", format!("{a} must be in (0, 1]")));
        }
        if a < 1.0 && self.parameters != ParameterSource::DesiredTrajectory {
            return Err(spec::bad(
                "controller.output_weight",
                format!(
                    "{a} < 1 needs `parameters: DesiredTrajectory` (the tip's quasi-static bending along the path)"
                ),
            ));
        }
        let w = self.washout;
        if !(w.is_finite() && w >= 0.0) {
            return Err(spec::bad("controller.washout", format!("{w} must be finite and >= 0 (rad/s; 0: none)")));
        }
        Ok(())
    }
    fn slow_fast_poles(&self) -> Option<(crate::poles::Pole, crate::poles::Pole)> {
        Some((self.slow, self.fast))
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Composite::<S>::new(model, self, T, seed)?))
    }
}

impl CompositeConfig {
    /// §5.3: slow `s = -20`, fast `s = -60` mapped by `z = 1/(1 - sT)` (with T = 5 ms), parameters along the desired trajectory.
    pub fn bodur_sezer_1993() -> CompositeConfig {
        CompositeConfig {
            slow: Pole::bodur_sezer_slow(),
            fast: Pole::bodur_sezer_fast(),
            parameters: ParameterSource::DesiredTrajectory,
            output_weight: 1.0,
            washout: 0.0,
            ik: IkOptions::standard(),
        }
    }
}

/// The composite controller, generic over the scalar (f64 by default; [`Controller`](crate::Controller) is for f64).
#[derive(Clone, Debug)]
pub struct Composite<T: Real = f64> {
    model: Model,
    config: CompositeConfig,
    period: f64,
    data: Data<T>,
    ik_ws: IkWorkspace<T>,
    dm: DiscreteModel<T>,
    slow_ws: SlowWorkspace<T>,
    fast_ws: FastWorkspace<T>,
    Tp: T,
    inv_ks: Vec<T>,
    zs: (T, T),
    zf: (T, T),
    started: bool,
    report: StepReport,
    /// The last valid gains.
    pub K1_bar: DMatrix<T>,
    /// Slow gain `K2_bar`.
    pub K2_bar: DMatrix<T>,
    /// Fast gain `K1_hat`.
    pub K1_hat: DMatrix<T>,
    /// Fast gain `K2_hat`.
    pub K2_hat: DMatrix<T>,
    x: DVector<T>,
    v: DVector<T>,
    x_des: DVector<T>,
    x_seed: DVector<T>,
    q_prev: DVector<T>,
    d_prev: DVector<T>,
    p_prev: DVector<T>,
    e_prev: DVector<T>,
    e_now: DVector<T>,
    eps_prev: DVector<T>,
    d2pd: DVector<T>,
    dpd: DVector<T>,
    dp: DVector<T>,
    tau_bar: DVector<T>,
    eps_bar: DVector<T>,
    tmp_m: DVector<T>,
    qdot: DVector<T>,
    pd_rate: DVector<T>,
    tau: DVector<T>,
    /// `alpha` of [`CompositeConfig::output_weight`] and the scratch of the redefined output.
    alpha: T,
    x_rigid: DVector<T>,
    p_rigid: DVector<T>,
    p_bend_des: DVector<T>,
    p_alpha: DVector<T>,
    /// `g` of [`CompositeConfig::washout`], whether it is on, and the residual `b`.
    washout_gain: T,
    washout_on: bool,
    bias: DVector<T>,
}

impl<T: Real> Composite<T> {
    /// A composite controller for `model` at sampling period `T`, the first inverse kinematics
    /// seeded by `ik_seed`. Fails for `m > n` or a pole outside the unit circle; panics on `T <= 0`
    /// or a seed of the wrong length (the registry checks both).
    pub fn new(
        model: &Model,
        config: &CompositeConfig,
        T: f64,
        ik_seed: &[f64],
    ) -> Result<Composite<T>, TimescaleError> {
        let (n, m, nv) = (model.n(), model.m(), model.nv());
        assert_eq!(ik_seed.len(), n, "ik_seed needs one entry per actual joint");
        assert!(T > 0.0, "T must be positive");
        if m > n {
            return Err(TimescaleError::Underactuated { n, m });
        }
        ts::check_pole("slow", config.slow.z(T))?;
        ts::check_pole("fast", config.fast.z(T))?;
        let mut x_seed = DVector::zeros(nv);
        for (i, &v) in ik_seed.iter().enumerate() {
            x_seed[i] = lit(v);
        }
        let pair = |(a, b): (f64, f64)| (lit::<T>(a), lit::<T>(b));
        Ok(Composite {
            model: model.clone(),
            config: config.clone(),
            period: T,
            data: Data::new(model),
            ik_ws: IkWorkspace::new(model),
            dm: DiscreteModel::new(model, T),
            slow_ws: SlowWorkspace::new(n),
            fast_ws: FastWorkspace::new(n, m),
            Tp: lit(T),
            inv_ks: model.stiffness().iter().map(|&k| lit(1.0 / k)).collect(),
            zs: pair(config.slow.double(T)),
            zf: pair(config.fast.double(T)),
            started: false,
            report: StepReport::default(),
            K1_bar: DMatrix::zeros(n, n),
            K2_bar: DMatrix::zeros(n, n),
            K1_hat: DMatrix::zeros(n, m),
            K2_hat: DMatrix::zeros(n, m),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            x_des: x_seed.clone(),
            x_seed,
            q_prev: DVector::zeros(n),
            d_prev: DVector::zeros(m),
            p_prev: DVector::zeros(n),
            e_prev: DVector::zeros(n),
            e_now: DVector::zeros(n),
            eps_prev: DVector::zeros(m),
            d2pd: DVector::zeros(n),
            dpd: DVector::zeros(n),
            dp: DVector::zeros(n),
            tau_bar: DVector::zeros(n),
            eps_bar: DVector::zeros(m),
            tmp_m: DVector::zeros(m),
            qdot: DVector::zeros(n),
            pd_rate: DVector::zeros(n),
            tau: DVector::zeros(n),
            alpha: lit(config.output_weight),
            x_rigid: DVector::zeros(nv),
            p_rigid: DVector::zeros(n),
            p_bend_des: DVector::zeros(n),
            p_alpha: DVector::zeros(n),
            washout_gain: lit(config.washout * T / (1.0 + config.washout * T)),
            washout_on: config.washout > 0.0,
            bias: DVector::zeros(m),
        })
    }

    /// The discrete model (2.7) of the last step (for analysis and tests).
    pub fn discrete_model(&self) -> &DiscreteModel<T> {
        &self.dm
    }

    /// Discrete slow and fast poles in use.
    pub fn poles(&self) -> (f64, f64) {
        (self.config.slow.z(self.period), self.config.fast.z(self.period))
    }

    /// Parameters along the desired trajectory: end point at `p^d_k`, quasi-static deflection.
    fn desired_parameters(&mut self, pd_next: &DVector<T>, pd_now: &DVector<T>, pd_prev: &DVector<T>) -> bool {
        let (n, m, Tp) = (self.model.n(), self.model.m(), self.Tp);
        for _ in 0..3 {
            if dy::inverse_kinematics(
                &self.model,
                &mut self.data,
                &mut self.ik_ws,
                pd_now,
                &mut self.x_des,
                &self.config.ik,
            )
            .is_err()
            {
                return false;
            }
            // Joint rates from the desired end-point rate (central difference), delta_dot = 0.
            self.v.fill(T::zero());
            let cm = match dy::cartesian_model(&self.model, &mut self.data, &self.x_des, &self.v, 1e8) {
                Ok(cm) => cm,
                Err(_) => return false,
            };
            for i in 0..n {
                self.pd_rate[i] = (pd_next[i] - pd_prev[i]) / (Tp + Tp);
            }
            self.qdot.gemv(T::one(), &cm.J_q_inv, &self.pd_rate, T::zero());
            self.v.rows_mut(0, n).copy_from(&self.qdot);
            let cm = match dy::cartesian_model(&self.model, &mut self.data, &self.x_des, &self.v, 1e8) {
                Ok(cm) => cm,
                Err(_) => return false,
            };
            // eps = -K_s^-1 (T^-2 A_ep D2p^d + c_eps), §4.
            self.tmp_m.copy_from(&cm.c_e);
            self.tmp_m.gemv(T::one() / (Tp * Tp), &cm.A_ep, &self.d2pd, T::one());
            for j in 0..m {
                self.x_des[n + j] = -self.tmp_m[j] * self.inv_ks[j];
            }
        }
        self.x.copy_from(&self.x_des);
        true
    }
}

impl<T: Real> Composite<T> {
    /// Back to the state after construction.
    pub fn restart(&mut self) {
        self.started = false;
        self.report = StepReport::default();
        self.x_des.copy_from(&self.x_seed);
        self.tau.fill(T::zero());
    }

    /// One sample of (3.10) + (3.15) from the measurement `y` (`q_k`, `delta_k`, `p_k`) and the desired
    /// end points `p^d_(k+1)`, `p^d_k`, `p^d_(k-1)`, with the timing convention of the crate docs.
    /// Allocation-free.
    pub fn step_with(
        &mut self,
        y: &Measurement<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) -> &DVector<T> {
        let (n, m, Tp) = (self.model.n(), self.model.m(), self.Tp);
        let two = T::one() + T::one();
        self.report = StepReport::default();
        if y.p.iter().chain(y.delta.iter()).chain(y.q.iter()).any(|v| !v.is_finite()) {
            self.report.degraded = true;
            return &self.tau;
        }
        let redefined = self.alpha != T::one();
        // The end point the law feeds back: the measured p, or the redefined output.
        self.p_alpha.copy_from(&y.p);
        if redefined {
            self.x_rigid.fill(T::zero());
            self.x_rigid.rows_mut(0, n).copy_from(&y.q);
            self.p_rigid.copy_from(dy::end_point(&self.model, &mut self.data, &self.x_rigid));
            for i in 0..n {
                self.p_alpha[i] = self.p_rigid[i] + self.alpha * (y.p[i] - self.p_rigid[i]);
            }
        }
        if !self.started {
            self.q_prev.copy_from(&y.q);
            self.d_prev.copy_from(&y.delta);
            self.p_prev.copy_from(&self.p_alpha);
            self.eps_prev.copy_from(&y.delta);
            for i in 0..n {
                self.e_prev[i] = pd_now[i] - self.p_alpha[i];
            }
        }
        for i in 0..n {
            self.d2pd[i] = pd_next[i] - two * pd_now[i] + pd_prev[i];
            self.dpd[i] = pd_next[i] - pd_now[i];
            self.dp[i] = self.p_alpha[i] - self.p_prev[i];
            self.e_now[i] = pd_now[i] - self.p_alpha[i];
        }
        // Parameters of (2.7).
        let ok = match self.config.parameters {
            ParameterSource::DesiredTrajectory => {
                let ok = self.desired_parameters(pd_next, pd_now, pd_prev);
                if ok && redefined {
                    // What the quasi-static bending adds to the tip along the path, f(x^d) - f(q^d, 0):
                    // the redefined output's target is p^d minus (1 - alpha) of it.
                    self.p_bend_des.copy_from(dy::end_point(&self.model, &mut self.data, &self.x_des));
                    self.x_rigid.fill(T::zero());
                    self.x_rigid.rows_mut(0, n).copy_from(&self.x_des.rows(0, n));
                    let p0 = dy::end_point(&self.model, &mut self.data, &self.x_rigid);
                    for i in 0..n {
                        self.p_bend_des[i] -= p0[i];
                        self.e_now[i] -= (T::one() - self.alpha) * self.p_bend_des[i];
                    }
                    if !self.started {
                        self.e_prev.copy_from(&self.e_now);
                    }
                }
                ok
            }
            ParameterSource::MeasuredState => {
                self.x.rows_mut(0, n).copy_from(&y.q);
                self.x.rows_mut(n, m).copy_from(&y.delta);
                for i in 0..n {
                    self.v[i] = (y.q[i] - self.q_prev[i]) / Tp;
                }
                for j in 0..m {
                    self.v[n + j] = (y.delta[j] - self.d_prev[j]) / Tp;
                }
                true
            }
        };
        let designed =
            ok && match dy::cartesian_model(&self.model, &mut self.data, &self.x, &self.v, 1e8) {
                Ok(cm) => self.dm.update(cm).is_ok(),
                Err(_) => false,
            } && {
                let A_pp = self.dm.A.view((0, 0), (n, n));
                ts::slow_gains(&A_pp, &self.dm.B_pp, Tp, self.zs.0, self.zs.1, &mut self.K1_bar, &mut self.K2_bar);
                ts::fast_gains(&self.dm, self.zf.0, self.zf.1, &mut self.fast_ws, &mut self.K1_hat, &mut self.K2_hat)
                    .is_ok()
            };
        if !designed {
            // Keep the previous parameters and gains (the first step has none: zero torque).
            self.report.degraded = true;
            if !self.started {
                self.started = true;
                return &self.tau;
            }
        }
        let first = !self.started;
        self.started = true;
        // Slow control (3.10).
        let A_pp = self.dm.A.view((0, 0), (n, n));
        self.tau_bar.copy_from(&self.dm.c_p);
        self.tau_bar.gemv(T::one() / (Tp * Tp), &A_pp, &self.d2pd, T::one());
        self.tau_bar.gemv(T::one() / Tp, &self.dm.B_pp, &self.dpd, T::one());
        self.tau_bar.gemv(T::one(), &self.K1_bar, &self.e_now, T::one());
        self.tau_bar.gemv(T::one(), &self.K2_bar, &self.e_prev, T::one());
        // Quasi-constant deflection (3.5) and fast control (3.14)/(3.15).
        if ts::quasi_static_deflection(&self.dm, &self.tau_bar, &self.dp, &mut self.slow_ws, &mut self.eps_bar).is_err()
        {
            self.report.degraded = true;
            self.eps_bar.copy_from(&y.delta);
        }
        self.tau.copy_from(&self.tau_bar);
        if self.washout_on {
            // The residual's low frequencies join the fast subsystem's target (washout).
            for j in 0..m {
                let r = y.delta[j] - self.eps_bar[j];
                self.bias[j] = if first { r } else { self.bias[j] + self.washout_gain * (r - self.bias[j]) };
                self.eps_bar[j] += self.bias[j];
            }
        }
        for j in 0..m {
            self.tmp_m[j] = y.delta[j] - self.eps_bar[j];
        }
        self.tau.gemv(T::one(), &self.K1_hat, &self.tmp_m, T::one());
        for j in 0..m {
            self.tmp_m[j] = self.eps_prev[j] - self.eps_bar[j];
        }
        self.tau.gemv(T::one(), &self.K2_hat, &self.tmp_m, T::one());
        // History.
        self.q_prev.copy_from(&y.q);
        self.d_prev.copy_from(&y.delta);
        self.p_prev.copy_from(&self.p_alpha);
        self.eps_prev.copy_from(&y.delta);
        self.e_prev.copy_from(&self.e_now);
        &self.tau
    }

    /// What happened in the last step.
    pub fn last_report(&self) -> StepReport {
        self.report
    }
}

impl<T: Real> Law<T> for Composite<T> {
    fn reset(&mut self) {
        self.restart();
    }

    /// One sample of (3.10) + (3.15), with the timing convention of the crate docs.
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        self.step_with(y, d.next, d.now, d.prev)
    }

    fn report(&self) -> StepReport {
        self.report
    }
}
