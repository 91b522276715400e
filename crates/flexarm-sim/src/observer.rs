//! A state observer between the sensors and the controller (a scenario's `observer`, issue 30):
//! it estimates `s = [q; delta; q_dot; delta_dot]` on the controller's design model (2.1)+(2.2),
//! from whichever sensor channels it is told to read, and the controller reads the estimate
//! (`q`, `delta`, `p = f(q, delta)` of (2.3), `q_dot`) instead of the raw measurement. Any law
//! can sit behind it. Not in the paper, whose laws read ideal sensors.
//!
//! - [`ObserverSpec::Kalman`]: an extended Kalman filter (Anderson & Moore 1979, §8.2). The
//!   prediction integrates the design model under the torque applied over the period (RK4 at the
//!   scenario's `h`, as the plant); the covariance goes through `F = R_4(h A)^(T/h)`, with `A` the
//!   exact Jacobian of the forward dynamics at the estimate (dual numbers) and `R_4` RK4's
//!   stability polynomial, so that `F` is the linearisation of the prediction step itself. The
//!   process noise is a white generalised acceleration held over each period (the discrete white
//!   noise acceleration model, Bar-Shalom, Li & Kirubarajan 2001, §6.3.2), one level for the joints
//!   and one for the deflections. Each channel is a scalar update ([`flexarm_estimation::kalman`])
//!   with the variance the filter is designed for (`noise_std`, plus a quantiser's `step^2 / 12`),
//!   linearised at the prediction. A channel slower than the loop is read when it samples.
//! - [`ObserverSpec::Luenberger`]: the same prediction, and a fixed gain on the position channels
//!   (`q`, `delta`): for each coordinate `x += l_1 e`, `x_dot += l_2 e` with `l_1 = 1 - z^2`,
//!   `l_2 = (1 - z)^2 / T`, which places a double pole at `z` for a double integrator (the
//!   kinematic part of each coordinate; the model's coupling moves the poles a little).
//!
//! [`Observed`] puts an observer in front of any controller: the simulator's loop wraps the law it
//! runs (the scenario's, or a user's) and [`crate::Deployed`] the law it hands to a host (Python,
//! the C ABI), so the observer is part of the controller wherever it runs. A user's own plant loop
//! ([`crate::Stepper`]) reads the raw sensors. After construction nothing allocates.

use crate::sensors::{Channel, SensorConfig};
use flexarm_control::{Command, Controller, Desired, Law, Measurement, StepReport, poles::Pole};
use flexarm_dynamics::{Data, end_point, forward_dynamics};
use flexarm_estimation::kalman::Kalman;
use flexarm_model::Model;
use flexarm_opcount::Dual;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The observer a scenario puts between its sensors and its controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ObserverSpec {
    /// An extended Kalman filter.
    Kalman(KalmanSpec),
    /// A fixed-gain (Luenberger) observer on the position channels.
    Luenberger(LuenbergerSpec),
}

/// A sensor channel the observer reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObservedChannel {
    /// The joint encoders `q`.
    Q,
    /// The deflection sensors `delta`.
    Delta,
    /// The end-point sensor `p`.
    P,
    /// The tachometers `q_dot`.
    Qdot,
}

/// The noise standard deviation of each channel a Kalman filter is designed for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignNoise {
    /// Joint encoders (rad).
    pub q: f64,
    /// Deflection sensors (rad).
    pub delta: f64,
    /// End-point sensor (task units).
    pub p: f64,
    /// Tachometers (rad/s).
    #[serde(default)]
    pub qdot: f64,
}

/// The extended Kalman filter's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanSpec {
    /// The sensor noise the filter is designed for; absent: the scenario's own `sensors`
    /// (then a sweep that scales the noise redesigns the filter with it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_std: Option<DesignNoise>,
    /// Standard deviation of the unmodelled generalised acceleration of each joint (rad/s^2).
    pub accel_std_q: f64,
    /// The same for each deflection (rad/s^2).
    pub accel_std_delta: f64,
    /// The channels read (default: `[Q, Delta, P]`).
    #[serde(default = "default_channels")]
    pub channels: Vec<ObservedChannel>,
    /// Initial standard deviation of every rate (rad/s); the positions start at the first
    /// measurement with its variance. Default 0.01: the runs start at rest.
    #[serde(default = "default_rate_std")]
    pub initial_rate_std: f64,
}

/// The Luenberger observer's setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LuenbergerSpec {
    /// The double pole of each coordinate's estimation error (mapped as the laws' poles).
    pub pole: Pole,
}

fn default_channels() -> Vec<ObservedChannel> {
    vec![ObservedChannel::Q, ObservedChannel::Delta, ObservedChannel::P]
}
fn default_rate_std() -> f64 {
    0.01
}

/// The smallest variance given to a channel (a noise-free, unquantised sensor).
pub const MIN_VARIANCE: f64 = 1e-14;

impl ObserverSpec {
    /// Checks the settings against the sensors they read and the period; the message names the
    /// field (under `observer`).
    pub fn validate(&self, sensors: &SensorConfig, T: f64) -> Result<(), (String, String)> {
        let bad = |f: &str, r: String| Err((format!("observer.{f}"), r));
        let immediate = |c: ObservedChannel, ch: &Channel, f: &str| {
            if ch.latency > 0 {
                return bad(
                    f,
                    format!(
                        "{c:?} has a latency of {} periods: the observer reads channels without latency",
                        ch.latency
                    ),
                );
            }
            Ok(())
        };
        match self {
            ObserverSpec::Kalman(k) => {
                for (name, v) in [("accel_std_q", k.accel_std_q), ("accel_std_delta", k.accel_std_delta)] {
                    if !(v.is_finite() && v >= 0.0) {
                        return bad(name, format!("{v} must be finite and >= 0"));
                    }
                }
                if !(k.initial_rate_std.is_finite() && k.initial_rate_std > 0.0) {
                    return bad("initial_rate_std", format!("{} must be finite and > 0", k.initial_rate_std));
                }
                if let Some(d) = &k.noise_std {
                    for (name, v) in [("q", d.q), ("delta", d.delta), ("p", d.p), ("qdot", d.qdot)] {
                        if !(v.is_finite() && v >= 0.0) {
                            return bad(&format!("noise_std.{name}"), format!("{v} must be finite and >= 0"));
                        }
                    }
                }
                if k.channels.is_empty() {
                    return bad("channels", "is empty: the filter reads at least one channel".into());
                }
                for (i, c) in k.channels.iter().enumerate() {
                    if k.channels[..i].contains(c) {
                        return bad("channels", format!("{c:?} is listed twice"));
                    }
                    immediate(*c, channel_of(sensors, *c), "channels")?;
                }
                if !k.channels.iter().any(|c| matches!(c, ObservedChannel::Q | ObservedChannel::P)) {
                    return bad("channels", "reads neither Q nor P: the arm's configuration is unobservable".into());
                }
            }
            ObserverSpec::Luenberger(l) => {
                let z = l.pole.z(T);
                if !(z.is_finite() && (0.0..1.0).contains(&z)) {
                    return bad("pole", format!("z = {z} at T = {T}: the error pole must lie in [0, 1)"));
                }
                for (c, ch) in [(ObservedChannel::Q, &sensors.q), (ObservedChannel::Delta, &sensors.delta)] {
                    immediate(c, ch, "pole")?;
                    if ch.every != 1 {
                        return bad(
                            "pole",
                            format!(
                                "{c:?} samples every {} periods: the Luenberger gain needs q and delta every period",
                                ch.every
                            ),
                        );
                    }
                }
            }
        }
        Ok(())
    }
}

/// The scenario's observer, on the controller's design model (`model` with `controller_model`).
pub fn for_scenario(model: &Model, sc: &crate::Scenario) -> Result<Option<Observer>, crate::SimError> {
    let Some(spec) = &sc.observer else { return Ok(None) };
    let design = sc.controller_model.apply(model, "controller_model")?;
    Ok(Some(Observer::new(spec, &design, &sc.sensors, sc.T, sc.h)))
}

fn channel_of(sensors: &SensorConfig, c: ObservedChannel) -> &Channel {
    match c {
        ObservedChannel::Q => &sensors.q,
        ObservedChannel::Delta => &sensors.delta,
        ObservedChannel::P => &sensors.p,
        ObservedChannel::Qdot => &sensors.qdot,
    }
}

/// One channel as the filter reads it: its rows of the measurement, its variance, its rate.
#[derive(Clone, Debug)]
struct Read {
    channel: ObservedChannel,
    variance: f64,
    every: usize,
}

enum Gain {
    Kalman { kf: Box<Kalman<f64>>, reads: Vec<Read>, Qd: DMatrix<f64>, initial_rate_var: f64 },
    Luenberger { l1: f64, l2: f64 },
}

/// The observer of a run: the design model, its data, the estimate and the work buffers.
pub struct Observer {
    model: Model,
    data: Data<f64>,
    dual: Data<Dual>,
    gain: Gain,
    /// The estimate `[x; v]` (`2 nv`), kept in the Kalman filter or here for Luenberger.
    s: DVector<f64>,
    T: f64,
    h: f64,
    subs: usize,
    started: bool,
    // Work: RK4 stages, dual seeds, the Jacobians, the transition matrix.
    x: DVector<f64>,
    v: DVector<f64>,
    tau: DVector<f64>,
    k1: [DVector<f64>; 4],
    xs: DVector<f64>,
    vs: DVector<f64>,
    xd: DVector<Dual>,
    vd: DVector<Dual>,
    td: DVector<Dual>,
    A: DMatrix<f64>,
    F: DMatrix<f64>,
    Rh: DMatrix<f64>,
    M: DMatrix<f64>,
    Cp: DMatrix<f64>,
    p_hat: DVector<f64>,
    s_prior: DVector<f64>,
    row: DVector<f64>,
    normalised: Vec<f64>,
}

impl Observer {
    /// The observer for `spec` on the design `model`, reading `sensors` at period `T` with the
    /// plant's RK4 step `h` (`T / h` whole, checked by the scenario). Allocates; the steps do not.
    pub fn new(spec: &ObserverSpec, model: &Model, sensors: &SensorConfig, T: f64, h: f64) -> Observer {
        let (n, nv) = (model.n(), model.nv());
        let ns = 2 * nv;
        let dim = model.task_space().dim();
        let gain = match spec {
            ObserverSpec::Kalman(k) => {
                let reads = k
                    .channels
                    .iter()
                    .map(|&c| {
                        let ch = channel_of(sensors, c);
                        let std = match (&k.noise_std, c) {
                            (Some(d), ObservedChannel::Q) => d.q,
                            (Some(d), ObservedChannel::Delta) => d.delta,
                            (Some(d), ObservedChannel::P) => d.p,
                            (Some(d), ObservedChannel::Qdot) => d.qdot,
                            (None, _) => ch.noise_std,
                        };
                        let step = ch.step();
                        Read {
                            channel: c,
                            variance: (std * std + step * step / 12.0).max(MIN_VARIANCE),
                            every: ch.every,
                        }
                    })
                    .collect();
                let mut Qd = DMatrix::zeros(ns, ns);
                for i in 0..nv {
                    let sd = if i < n { k.accel_std_q } else { k.accel_std_delta };
                    let w = sd * sd;
                    Qd[(i, i)] = w * T.powi(4) / 4.0;
                    Qd[(i, nv + i)] = w * T.powi(3) / 2.0;
                    Qd[(nv + i, i)] = w * T.powi(3) / 2.0;
                    Qd[(nv + i, nv + i)] = w * T * T;
                }
                let kf = Box::new(Kalman::new(DVector::zeros(ns), DMatrix::identity(ns, ns)));
                Gain::Kalman { kf, reads, Qd, initial_rate_var: k.initial_rate_std * k.initial_rate_std }
            }
            ObserverSpec::Luenberger(l) => {
                let z = l.pole.z(T);
                Gain::Luenberger { l1: 1.0 - z * z, l2: (1.0 - z) * (1.0 - z) / T }
            }
        };
        let rows = n + nv + dim + n;
        Observer {
            model: model.clone(),
            data: Data::new(model),
            dual: Data::new(model),
            gain,
            s: DVector::zeros(ns),
            T,
            h,
            subs: ((T / h).round() as usize).max(1),
            started: false,
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            tau: DVector::zeros(n),
            k1: core::array::from_fn(|_| DVector::zeros(ns)),
            xs: DVector::zeros(nv),
            vs: DVector::zeros(nv),
            xd: DVector::from_element(nv, Dual::constant(0.0)),
            vd: DVector::from_element(nv, Dual::constant(0.0)),
            td: DVector::from_element(n, Dual::constant(0.0)),
            A: DMatrix::zeros(ns, ns),
            F: DMatrix::zeros(ns, ns),
            Rh: DMatrix::zeros(ns, ns),
            M: DMatrix::zeros(ns, ns),
            Cp: DMatrix::zeros(dim, nv),
            p_hat: DVector::zeros(dim),
            s_prior: DVector::zeros(ns),
            row: DVector::zeros(ns),
            normalised: Vec::with_capacity(rows),
        }
    }

    /// The estimate `[q; delta; q_dot; delta_dot]`: after [`Observer::correct`] the corrected one,
    /// after [`Observer::predict`] the next sample's prediction.
    pub fn estimate(&self) -> &DVector<f64> {
        match &self.gain {
            Gain::Kalman { kf, .. } => kf.state(),
            Gain::Luenberger { .. } => &self.s,
        }
    }

    /// The Kalman filter's covariance of [`Observer::estimate`] (None for Luenberger).
    pub fn covariance(&self) -> Option<&DMatrix<f64>> {
        match &self.gain {
            Gain::Kalman { kf, .. } => Some(kf.covariance()),
            Gain::Luenberger { .. } => None,
        }
    }

    /// The normalised innovations of the last correction (Kalman: one per scalar channel read, in
    /// the order of `channels`; empty for Luenberger).
    pub fn normalised_innovations(&self) -> &[f64] {
        &self.normalised
    }

    /// The correction at sample `k` by the raw measurement `y`, which is then overwritten with the
    /// estimate (`q`, `delta`, `p = f(q, delta)`, `q_dot`; a wrist wrench is left as measured). The
    /// first call starts the estimate at the measured positions, at rest.
    pub fn correct(&mut self, k: usize, y: &mut Measurement<f64>) {
        let (n, nv) = (self.model.n(), self.model.nv());
        if !self.started {
            self.start(y);
        }
        self.normalised.clear();
        match &mut self.gain {
            Gain::Luenberger { l1, l2 } => {
                for i in 0..nv {
                    let meas = if i < n { y.q[i] } else { y.delta[i - n] };
                    let e = meas - self.s[i];
                    if e.is_finite() {
                        self.s[i] += *l1 * e;
                        self.s[nv + i] += *l2 * e;
                    }
                }
            }
            Gain::Kalman { kf, reads, .. } => {
                // The prior and its predicted end point and Jacobian: every channel is linearised
                // here, so that the scalar updates equal the batch update of the linearised model.
                self.s_prior.copy_from(kf.state());
                self.x.copy_from(&self.s_prior.rows(0, nv));
                self.p_hat.copy_from(end_point(&self.model, &mut self.data, &self.x));
                let dim = self.p_hat.len();
                if reads.iter().any(|r| r.channel == ObservedChannel::P) {
                    end_point_jacobian(&self.model, &mut self.dual, &self.x, &mut self.xd, &mut self.Cp);
                }
                for r in reads.iter() {
                    if !k.is_multiple_of(r.every) {
                        continue;
                    }
                    let len = match r.channel {
                        ObservedChannel::Q | ObservedChannel::Qdot => n,
                        ObservedChannel::Delta => nv - n,
                        ObservedChannel::P => dim,
                    };
                    for i in 0..len {
                        self.row.fill(0.0);
                        let (meas, predicted) = match r.channel {
                            ObservedChannel::Q => {
                                self.row[i] = 1.0;
                                (y.q[i], self.s_prior[i])
                            }
                            ObservedChannel::Delta => {
                                self.row[n + i] = 1.0;
                                (y.delta[i], self.s_prior[n + i])
                            }
                            ObservedChannel::Qdot => {
                                self.row[nv + i] = 1.0;
                                (y.qdot[i], self.s_prior[nv + i])
                            }
                            ObservedChannel::P => {
                                for j in 0..nv {
                                    self.row[j] = self.Cp[(i, j)];
                                }
                                (y.p[i], self.p_hat[i])
                            }
                        };
                        // The innovation against the prediction linearised at the prior.
                        let moved = self.row.dot(kf.state()) - self.row.dot(&self.s_prior);
                        let e = meas - predicted - moved;
                        if let Some(u) = kf.update_scalar(self.row.as_slice(), r.variance, e) {
                            self.normalised.push(u.normalised);
                        }
                    }
                }
                self.s.copy_from(kf.state());
            }
        }
        // The controller reads the estimate.
        self.x.copy_from(&self.s.rows(0, nv));
        y.q.copy_from(&self.s.rows(0, n));
        y.delta.copy_from(&self.s.rows(n, nv - n));
        y.qdot.copy_from(&self.s.rows(nv, n));
        y.p.copy_from(end_point(&self.model, &mut self.data, &self.x));
    }

    fn start(&mut self, y: &Measurement<f64>) {
        let (n, nv) = (self.model.n(), self.model.nv());
        self.s.fill(0.0);
        self.s.rows_mut(0, n).copy_from(&y.q);
        self.s.rows_mut(n, nv - n).copy_from(&y.delta);
        if let Gain::Kalman { kf, reads, initial_rate_var, .. } = &mut self.gain {
            let var_of = |c: ObservedChannel, fallback: f64| {
                reads.iter().find(|r| r.channel == c).map_or(fallback, |r| r.variance)
            };
            // Positions the filter does not read start with a wide variance (0.1 rad).
            let (vq, vd) = (var_of(ObservedChannel::Q, 1e-2), var_of(ObservedChannel::Delta, 1e-2));
            let mut P0 = DMatrix::zeros(2 * nv, 2 * nv);
            for i in 0..nv {
                P0[(i, i)] = if i < n { vq } else { vd };
                P0[(nv + i, nv + i)] = *initial_rate_var;
            }
            kf.restart(&self.s, &P0);
        }
        self.started = true;
    }

    /// The prediction over the period under the applied torque `tau` (held, as the plant's).
    pub fn predict(&mut self, tau: &DVector<f64>) {
        if !self.started || !tau.iter().all(|v| v.is_finite()) {
            return;
        }
        let nv = self.model.nv();
        self.tau.copy_from(tau);
        let s_now = match &self.gain {
            Gain::Kalman { kf, .. } => kf.state(),
            Gain::Luenberger { .. } => &self.s,
        };
        self.x.copy_from(&s_now.rows(0, nv));
        self.v.copy_from(&s_now.rows(nv, nv));
        if let Gain::Kalman { .. } = self.gain {
            self.transition();
        }
        for _ in 0..self.subs {
            self.rk4();
        }
        let s = match &mut self.gain {
            Gain::Kalman { kf, Qd, .. } => {
                kf.predict(&self.F, Qd);
                kf.state_mut()
            }
            Gain::Luenberger { .. } => &mut self.s,
        };
        if self.x.iter().chain(self.v.iter()).all(|v| v.is_finite()) {
            s.rows_mut(0, nv).copy_from(&self.x);
            s.rows_mut(nv, nv).copy_from(&self.v);
        }
    }

    /// One RK4 step `h` of the design model from `(x, v)` under `tau`, in place.
    fn rk4(&mut self) {
        let nv = self.model.nv();
        let h = self.h;
        let c = [0.0, 0.5, 0.5, 1.0];
        for stage in 0..4 {
            if stage == 0 {
                self.xs.copy_from(&self.x);
                self.vs.copy_from(&self.v);
            } else {
                let a = c[stage] * h;
                let (prev, _) = self.k1.split_at(stage);
                let kp = &prev[stage - 1];
                for i in 0..nv {
                    self.xs[i] = self.x[i] + a * kp[i];
                    self.vs[i] = self.v[i] + a * kp[nv + i];
                }
            }
            let acc = forward_dynamics(&self.model, &mut self.data, &self.xs, &self.vs, &self.tau);
            let kk = &mut self.k1[stage];
            kk.rows_mut(0, nv).copy_from(&self.vs);
            kk.rows_mut(nv, nv).copy_from(acc);
        }
        for i in 0..nv {
            let dx = (self.k1[0][i] + 2.0 * self.k1[1][i] + 2.0 * self.k1[2][i] + self.k1[3][i]) / 6.0;
            let dv =
                (self.k1[0][nv + i] + 2.0 * self.k1[1][nv + i] + 2.0 * self.k1[2][nv + i] + self.k1[3][nv + i]) / 6.0;
            self.x[i] += h * dx;
            self.v[i] += h * dv;
        }
    }

    /// `F = R_4(h A)^(T/h)` at the current `(x, v, tau)`: `A` by one dual forward-dynamics pass per
    /// state direction, `R_4(M) = I + M (I + M/2 (I + M/3 (I + M/4)))`.
    fn transition(&mut self) {
        let (n, nv) = (self.model.n(), self.model.nv());
        let ns = 2 * nv;
        for i in 0..n {
            self.td[i] = Dual::constant(self.tau[i]);
        }
        for dir in 0..ns {
            for i in 0..nv {
                self.xd[i] = if dir == i { Dual::variable(self.x[i]) } else { Dual::constant(self.x[i]) };
                self.vd[i] = if dir == nv + i { Dual::variable(self.v[i]) } else { Dual::constant(self.v[i]) };
            }
            let a = forward_dynamics(&self.model, &mut self.dual, &self.xd, &self.vd, &self.td);
            for i in 0..nv {
                self.A[(i, dir)] = self.vd[i].du;
                self.A[(nv + i, dir)] = a[i].du;
            }
        }
        // Horner: Rh = I + M/4, then Rh = I + M/j Rh for j = 3, 2, 1, with M = h A.
        let h = self.h;
        self.Rh.fill(0.0);
        self.Rh.fill_diagonal(1.0);
        for j in [4.0, 3.0, 2.0, 1.0] {
            mul_to(h / j, &self.A, &self.Rh, &mut self.M);
            for i in 0..ns {
                self.M[(i, i)] += 1.0;
            }
            core::mem::swap(&mut self.M, &mut self.Rh);
        }
        self.F.copy_from(&self.Rh);
        for _ in 1..self.subs {
            mul_to(1.0, &self.Rh, &self.F, &mut self.M);
            core::mem::swap(&mut self.M, &mut self.F);
        }
    }

    /// The sampling period.
    pub fn period(&self) -> f64 {
        self.T
    }
}

/// `out = a X Y` (square), written out: nalgebra's gemm on dynamic matrices packs through an
/// allocated buffer.
fn mul_to(a: f64, X: &DMatrix<f64>, Y: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = X.nrows();
    for j in 0..n {
        for i in 0..n {
            let mut acc = 0.0;
            for l in 0..n {
                acc += X[(i, l)] * Y[(l, j)];
            }
            out[(i, j)] = a * acc;
        }
    }
}

/// `d p / d x` (task dimension x nv) at `x` by one dual end-point pass per coordinate, into `Cp`.
fn end_point_jacobian(
    model: &Model,
    dual: &mut Data<Dual>,
    x: &DVector<f64>,
    xd: &mut DVector<Dual>,
    Cp: &mut DMatrix<f64>,
) {
    let nv = model.nv();
    for dir in 0..nv {
        for i in 0..nv {
            xd[i] = if dir == i { Dual::variable(x[i]) } else { Dual::constant(x[i]) };
        }
        let p = end_point(model, dual, xd);
        for r in 0..Cp.nrows() {
            Cp[(r, dir)] = p[r].du;
        }
    }
}

/// What [`Observed`] wraps: an owned or a borrowed controller.
pub trait Inner {
    /// The controller.
    fn get(&self) -> &dyn Controller;
    /// The controller, mutably.
    fn get_mut(&mut self) -> &mut dyn Controller;
}

impl Inner for Box<dyn Controller> {
    fn get(&self) -> &dyn Controller {
        self.as_ref()
    }
    fn get_mut(&mut self) -> &mut dyn Controller {
        self.as_mut()
    }
}

impl Inner for &mut dyn Controller {
    fn get(&self) -> &dyn Controller {
        &**self
    }
    fn get_mut(&mut self) -> &mut dyn Controller {
        &mut **self
    }
}

/// A controller reading through an observer (see the module docs): each step corrects the
/// estimate with the raw measurement, runs the inner law on the estimate, and predicts over the
/// period with the torque the plant will apply (the command clipped to the scenario's
/// `torque_limits`). The diagnostics are the inner law's, then the estimate `[x; v]`
/// (`xhat.<coordinate>`, `xhat.<coordinate>_dot`). The name, period and needs are the inner law's.
pub struct Observed<C> {
    inner: C,
    observer: Observer,
    y: Measurement<f64>,
    limits: Vec<f64>,
    /// The inner law's command, and the torque the plant applies (clipped).
    cmd: DVector<f64>,
    tau: DVector<f64>,
    diag: Vec<f64>,
}

impl<C: Inner> Observed<C> {
    /// `inner` behind `observer`; `torque_limits` as the scenario's (empty: none); `wrench`: the
    /// measurement carries a wrist sensor's 6 values.
    pub fn new(inner: C, observer: Observer, torque_limits: &[f64], wrench: bool) -> Observed<C> {
        let (n, m, dim) = (observer.model.n(), observer.model.m(), observer.model.task_space().dim());
        let nd = inner.get().diagnostic_names().len() + 2 * observer.model.nv();
        let mut y = Measurement::zeros(n, m, dim);
        if wrench {
            y.wrench = DVector::zeros(6);
        }
        Observed {
            inner,
            observer,
            y,
            cmd: DVector::zeros(n),
            limits: torque_limits.to_vec(),
            tau: DVector::zeros(n),
            diag: Vec::with_capacity(nd),
        }
    }
    /// The observer.
    pub fn observer(&self) -> &Observer {
        &self.observer
    }
    /// The inner law.
    pub fn inner(&self) -> &C {
        &self.inner
    }
}

impl<C: Inner> Law<f64> for Observed<C> {
    fn command(&self) -> Command {
        self.inner.get().command()
    }
    fn needs_force_sensor(&self) -> bool {
        self.inner.get().needs_force_sensor()
    }
    fn needs_environment(&self) -> bool {
        self.inner.get().needs_environment()
    }
    fn reset(&mut self) {
        self.inner.get_mut().reset();
        self.observer.started = false;
    }
    fn wants_joint_reference(&self) -> bool {
        self.inner.get().wants_joint_reference()
    }
    fn freeze_adaptation(&mut self, frozen: bool) {
        self.inner.get_mut().freeze_adaptation(frozen);
    }
    fn step(&mut self, k: usize, y: &Measurement<f64>, desired: &Desired<'_, f64>) -> &DVector<f64> {
        self.y.q.copy_from(&y.q);
        self.y.delta.copy_from(&y.delta);
        self.y.p.copy_from(&y.p);
        self.y.qdot.copy_from(&y.qdot);
        self.y.wrench.copy_from(&y.wrench);
        self.observer.correct(k, &mut self.y);
        self.cmd.copy_from(self.inner.get_mut().step(k, &self.y, desired));
        // The diagnostics: the law's, then the estimate it read (before the prediction moves it on).
        self.diag.clear();
        self.diag.extend_from_slice(self.inner.get().diagnostics());
        self.diag.extend_from_slice(self.observer.estimate().as_slice());
        self.tau.copy_from(&self.cmd);
        crate::closed_loop::saturate(&mut self.tau, &self.limits);
        self.observer.predict(&self.tau);
        &self.cmd
    }
    fn report(&self) -> StepReport {
        self.inner.get().report()
    }
    fn diagnostic_names(&self) -> Vec<String> {
        let mut names = self.inner.get().diagnostic_names();
        let (n, nv) = (self.observer.model.n(), self.observer.model.nv());
        let coord = |i: usize| if i < n { format!("q{}", i + 1) } else { format!("delta{}", i - n + 1) };
        names.extend((0..nv).map(|i| format!("xhat.{}", coord(i))));
        names.extend((0..nv).map(|i| format!("xhat.{}_dot", coord(i))));
        names
    }
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}

impl<C: Inner> Controller for Observed<C> {
    fn name(&self) -> &str {
        self.inner.get().name()
    }
    fn period(&self) -> f64 {
        self.inner.get().period()
    }
}
