//! Resolved motion control, Fu, Gonzalez & Lee §5.7: rate (Whitney, 5.7.1) and acceleration
//! (Luh, Walker & Paul, 5.7.2) control of the hand, on the rigid design model.
//!
//! **RMRC** ([`Rmrc`]). The hand rate `x_dot^d` of the path (central differences of the sampled
//! `p^d`, in task coordinates) is resolved into joint rates: `q_dot = N^-1 x_dot` (5.7-18) for a
//! square task, `q_dot = A^-1 N^T (N A^-1 N^T)^-1 x_dot` (5.7-23) for a redundant one (the
//! minimum of `q_dot^T A q_dot`; with `A = I` it reduces to (5.7-18) only when `N` is square),
//! optionally damped (`(N A^-1 N^T + lambda^2 I)^-1`). `N` is the task Jacobian of the commanded
//! posture `q^d`; the rates are integrated to `q^d` (Euler, one sample), and the joint servo is
//! computed torque in N-E form (5.3-69) on `(q^d, q_dot^d, q_ddot^d)`, with `q_ddot^d` the
//! backward difference of the resolved rates. Whitney's scheme is open loop in `x`; the
//! correction `x_dot^d + K_x (x^d - x)` ([`HandFeedback`]) is an extension. The null-space term
//! `q_dot += (I - N^+ N) z`, `z = -k grad H` ([`NullSpace`]: rest posture or joint limits) is
//! beyond the seed. The condition number of `N A^-1 N^T` (1-norm) is a diagnostic; above
//! `max_condition` (or singular) the step is degraded and keeps the last rates.
//!
//! **RMAC** ([`Rmac`]). The commanded hand acceleration (5.7-36):
//! `a = x_ddot^d + k_1 (x_dot^d - x_dot) + k_2 e`, with the position error `e_p = p^d - p` (5.7-27)
//! and, for yaw-pitch-roll tasks, the orientation error `e_o = (n x n^d + s x s^d + a x a^d)/2`
//! (5.7-28) with the desired angular velocity and acceleration converted from the path's
//! yaw-pitch-roll rates by (5.7-6) and its derivative; then `q_ddot = N^-1 (a - N_dot q_dot)` and the
//! torque by one Newton-Euler pass at the measured `(q, q_dot)`. On the exact model the errors obey
//! (5.7-32), `e_ddot + k_1 e_dot + k_2 e = 0`. Square tasks only.

use crate::joint_target::rnea_with_damping;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad, per_joint};
use crate::{Controller, Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{Model, TaskSpace};
use flexarm_numeric::{Lu, Real, lit};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The hand-position feedback of RMRC.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum HandFeedback {
    /// Whitney's scheme: open loop in `x` (the seed).
    #[default]
    Open,
    /// `x_dot^d + K_x (x^d - f(q^d))`: the commanded posture's hand (drift-free integration; an extension).
    Commanded {
        /// `K_x` (1/s).
        gain: f64,
    },
    /// `x_dot^d + K_x (x^d - p)` with the measured end point `p` (non-collocated on a flexible arm; an extension).
    Measured {
        /// `K_x` (1/s).
        gain: f64,
    },
}

/// The secondary task of a redundant RMRC, projected into the null space of `N` (beyond the seed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum NullSpace {
    /// None.
    #[default]
    None,
    /// `H = |q - q_rest|^2 / 2`, `z = -k (q - q_rest)`.
    RestPosture {
        /// `q_rest` (n).
        rest: Vec<f64>,
        /// `k` (1/s).
        gain: f64,
    },
    /// `H = sum ((q_i - mid_i) / (upper_i - lower_i))^2`, `z = -k grad H` (Liegeois).
    JointLimits {
        /// Lower limits (n).
        lower: Vec<f64>,
        /// Upper limits (n).
        upper: Vec<f64>,
        /// `k` (rad^2/s).
        gain: f64,
    },
}

/// Settings of [`Rmrc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RmrcConfig {
    /// The weighting `A` of (5.7-23), rows of an n x n symmetric positive definite matrix; empty: identity.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weighting: Vec<Vec<f64>>,
    /// Damping `lambda >= 0` of the resolution (0: none).
    #[serde(default)]
    pub damping: f64,
    /// Hand feedback (an extension; default open loop, as Whitney).
    #[serde(default)]
    pub feedback: HandFeedback,
    /// Null-space task (beyond the seed).
    #[serde(default)]
    pub null_space: NullSpace,
    /// The joint servo's double pole `s < 0` (computed torque, N-E form), 1/s.
    #[serde(default = "default_servo_pole")]
    pub servo_pole: f64,
    /// Condition number of `N A^-1 N^T` above which the step is degraded.
    #[serde(default = "default_max_condition")]
    pub max_condition: f64,
}

fn default_servo_pole() -> f64 {
    -20.0
}

fn default_max_condition() -> f64 {
    1e8
}

/// `controller.max_condition` must exceed 1.
fn condition_bound(c: f64) -> Result<(), ControlError> {
    if c > 1.0 { Ok(()) } else { Err(bad("controller.max_condition", format!("{c} must exceed 1"))) }
}

/// `controller.<name>` a finite gain `>= 0`.
fn gain(field: &str, g: f64) -> Result<(), ControlError> {
    if g >= 0.0 && g.is_finite() { Ok(()) } else { Err(bad(field, format!("gain {g} must be finite and >= 0"))) }
}

impl RmrcConfig {
    /// The weighting `A` as a matrix (`None`: identity); the rows must be `n x n` ([`ControllerConfig::validate`]).
    pub fn weighting_matrix(&self) -> Option<DMatrix<f64>> {
        let n = self.weighting.len();
        (n > 0).then(|| DMatrix::from_fn(n, n, |r, c| self.weighting[r][c]))
    }
}

impl ControllerConfig for RmrcConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
        let (n, dim) = (model.n(), model.task_space().dim());
        if dim > n {
            return Err(bad(
                "controller",
                format!(
                    "resolved motion needs at least as many joints as task coordinates: the task has {dim}, the arm {n}"
                ),
            ));
        }
        if !self.weighting.is_empty() {
            if self.weighting.len() != n || self.weighting.iter().any(|r| r.len() != n) {
                return Err(bad("controller.weighting", format!("needs {n} rows of {n} entries")));
            }
            let A = self.weighting_matrix().unwrap_or_else(|| DMatrix::identity(n, n));
            let sym = (0..n).all(|r| (0..n).all(|c| (A[(r, c)] - A[(c, r)]).abs() <= 1e-12 * (1.0 + A[(r, c)].abs())));
            if !sym || A.iter().any(|v| !v.is_finite()) || A.clone().cholesky().is_none() {
                return Err(bad("controller.weighting", "must be symmetric positive definite (5.7-23)".into()));
            }
        }
        if !(self.damping >= 0.0 && self.damping.is_finite()) {
            return Err(bad("controller.damping", format!("{} must be finite and >= 0", self.damping)));
        }
        match self.feedback {
            HandFeedback::Open => {}
            HandFeedback::Commanded { gain: g } | HandFeedback::Measured { gain: g } => gain("controller.feedback", g)?,
        }
        match &self.null_space {
            NullSpace::None => {}
            NullSpace::RestPosture { rest, gain: g } => {
                per_joint("controller.null_space", rest, n, |_| true, "finite")?;
                gain("controller.null_space", *g)?;
            }
            NullSpace::JointLimits { lower, upper, gain: g } => {
                per_joint("controller.null_space", lower, n, |_| true, "finite")?;
                per_joint("controller.null_space", upper, n, |_| true, "finite")?;
                if let Some(i) = (0..n).find(|&i| !(upper[i] > lower[i])) {
                    return Err(bad("controller.null_space", format!("joint {i}: upper limit must exceed the lower")));
                }
                gain("controller.null_space", *g)?;
            }
        }
        if !(self.servo_pole < 0.0 && self.servo_pole.is_finite()) {
            return Err(bad("controller.servo_pole", format!("{} must be negative (a stable pole)", self.servo_pole)));
        }
        condition_bound(self.max_condition)?;
        spec::start_rank(model, ik_seed, self.max_condition)
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Controller>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Rmrc::<S>::new(model, self, T)))
    }
}

impl RmrcConfig {
    /// Unweighted, undamped, open loop, servo pole -20, condition bound 1e8.
    pub fn whitney() -> RmrcConfig {
        RmrcConfig {
            weighting: Vec::new(),
            damping: 0.0,
            feedback: HandFeedback::Open,
            null_space: NullSpace::None,
            servo_pole: -20.0,
            max_condition: 1e8,
        }
    }
}

/// Allocation-free weighted resolution of task rates, shared by RMRC and its tests.
#[derive(Clone, Debug)]
pub struct Resolver<T: Real> {
    A_inv: DMatrix<T>,
    identity: bool,
    square: bool,
    lambda2: T,
    W: DMatrix<T>,
    M: DMatrix<T>,
    lu: Lu<T>,
    y: DVector<T>,
    Jz: DVector<T>,
    /// The conditioning of the last resolution: the 1-norm condition number of `N A^-1 N^T
    /// (+ lambda^2 I)`, or, when `N` is square and the resolution unweighted and undamped (then
    /// (5.7-23) is `N^-1`, solved without forming `N N^T`), `kappa_1(N)^2`, the same order.
    pub condition: T,
}

impl<T: Real> Resolver<T> {
    /// For tasks of dimension `d` on `n` joints, weighting `A^-1` (n x n), damping `lambda`.
    pub fn new(d: usize, n: usize, A_inv: DMatrix<T>, lambda: T) -> Resolver<T> {
        let identity = (0..n).all(|r| (0..n).all(|c| A_inv[(r, c)] == if r == c { T::one() } else { T::zero() }));
        Resolver {
            identity,
            square: d == n && identity && lambda == T::zero(),
            A_inv,
            lambda2: lambda * lambda,
            W: DMatrix::zeros(d, n),
            M: DMatrix::zeros(d, d),
            lu: Lu::new(d),
            y: DVector::zeros(d),
            Jz: DVector::zeros(d),
            condition: T::zero(),
        }
    }

    /// Factors `N A^-1 N^T (+ lambda^2 I)` for the Jacobian `N` (d x n, its first n columns used);
    /// false if singular.
    pub fn factor<S: nalgebra::RawStorage<T, nalgebra::Dyn, nalgebra::Dyn>>(
        &mut self,
        N: &nalgebra::Matrix<T, nalgebra::Dyn, nalgebra::Dyn, S>,
    ) -> bool {
        let (d, n) = (self.W.nrows(), self.W.ncols());
        if self.square {
            // (5.7-18): factor N itself.
            let norm = flexarm_numeric::one_norm(&N.view((0, 0), (d, n)));
            if !self.lu.factor(&N.view((0, 0), (d, n))) {
                self.condition = T::max_value().unwrap_or_else(T::one);
                return false;
            }
            let k = norm * self.lu.inverse_one_norm();
            self.condition = k * k;
            return true;
        }
        // W = N A^-1, M = W N^T.
        for r in 0..d {
            for c in 0..n {
                if self.identity {
                    self.W[(r, c)] = N[(r, c)];
                    continue;
                }
                let mut acc = T::zero();
                for k in 0..n {
                    acc += N[(r, k)] * self.A_inv[(k, c)];
                }
                self.W[(r, c)] = acc;
            }
        }
        for r in 0..d {
            for c in 0..d {
                let mut acc = T::zero();
                for k in 0..n {
                    acc += self.W[(r, k)] * N[(c, k)];
                }
                self.M[(r, c)] = acc + if r == c { self.lambda2 } else { T::zero() };
            }
        }
        let norm = flexarm_numeric::one_norm(&self.M);
        if !self.lu.factor(&self.M) {
            self.condition = T::max_value().unwrap_or_else(T::one);
            return false;
        }
        self.condition = norm * self.lu.inverse_one_norm();
        true
    }

    /// `q_dot = A^-1 N^T M^-1 x_dot` (5.7-23), plus `(I - N^+ N) z` if `z` is given, into `q_dot`.
    pub fn resolve<S: nalgebra::RawStorage<T, nalgebra::Dyn, nalgebra::Dyn>>(
        &mut self,
        N: &nalgebra::Matrix<T, nalgebra::Dyn, nalgebra::Dyn, S>,
        x_dot: &DVector<T>,
        z: Option<&DVector<T>>,
        q_dot: &mut DVector<T>,
    ) {
        let (d, n) = (self.W.nrows(), self.W.ncols());
        if self.square {
            // N^-1 x_dot; the null space of a square N is {0}.
            self.y.copy_from(x_dot);
            self.lu.solve_in_place(&mut self.y);
            q_dot.copy_from(&self.y);
            return;
        }
        self.y.copy_from(x_dot);
        if let Some(z) = z {
            // y = M^-1 (x_dot - N z); q_dot = z + W^T y.
            for r in 0..d {
                let mut acc = T::zero();
                for k in 0..n {
                    acc += N[(r, k)] * z[k];
                }
                self.Jz[r] = acc;
                self.y[r] -= acc;
            }
        }
        self.lu.solve_in_place(&mut self.y);
        for c in 0..n {
            let mut acc = z.map_or(T::zero(), |z| z[c]);
            for r in 0..d {
                acc += self.W[(r, c)] * self.y[r];
            }
            q_dot[c] = acc;
        }
    }
}

/// Whitney's resolved motion rate control with a computed-torque joint servo, generic over the scalar.
#[derive(Clone, Debug)]
pub struct Rmrc<T: Real = f64> {
    model: Model,
    period: f64,
    config: RmrcConfig,
    data: Data<T>,
    resolver: Resolver<T>,
    Tp: T,
    kp: T,
    kv: T,
    kx: T,
    damping: DVector<T>,
    started: bool,
    report: StepReport,
    q_d: DVector<T>,
    qd_d: DVector<T>,
    qd_prev: DVector<T>,
    x_dot: DVector<T>,
    z: DVector<T>,
    ns: [DVector<T>; 3],
    x: DVector<T>,
    v: DVector<T>,
    a: DVector<T>,
    tau: DVector<T>,
    diag: [f64; 1],
}

impl<T: Real> Rmrc<T> {
    /// A controller for `model` at period `T`. Panics on sizes the registry checks (weighting n x n).
    pub fn new(model: &Model, config: &RmrcConfig, T: f64) -> Rmrc<T> {
        let (n, nv, d) = (model.n(), model.nv(), model.task_space().dim());
        let A_inv = match &config.weighting_matrix() {
            None => DMatrix::identity(n, n),
            Some(A) => A.clone().try_inverse().expect("the registry checks A is positive definite"),
        };
        let vec = |v: &[f64]| DVector::from_iterator(v.len(), v.iter().map(|&x| lit::<T>(x)));
        let ns = match &config.null_space {
            NullSpace::None => [DVector::zeros(0), DVector::zeros(0), DVector::zeros(0)],
            NullSpace::RestPosture { rest, gain } => {
                [vec(rest), DVector::zeros(0), DVector::from_element(1, lit(*gain))]
            }
            NullSpace::JointLimits { lower, upper, gain } => {
                [vec(lower), vec(upper), DVector::from_element(1, lit(*gain))]
            }
        };
        let kx = match config.feedback {
            HandFeedback::Open => 0.0,
            HandFeedback::Commanded { gain } | HandFeedback::Measured { gain } => gain,
        };
        Rmrc {
            model: model.clone(),
            period: T,
            config: config.clone(),
            data: Data::new(model),
            resolver: Resolver::new(d, n, A_inv.map(lit), lit(config.damping)),
            Tp: lit(T),
            kp: lit(config.servo_pole * config.servo_pole),
            kv: lit(-2.0 * config.servo_pole),
            kx: lit(kx),
            damping: DVector::from_iterator(n, model.damping().iter().map(|&b| lit(b))),
            started: false,
            report: StepReport::default(),
            q_d: DVector::zeros(n),
            qd_d: DVector::zeros(n),
            qd_prev: DVector::zeros(n),
            x_dot: DVector::zeros(d),
            z: DVector::zeros(n),
            ns,
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            tau: DVector::zeros(n),
            diag: [0.0],
        }
    }

    /// The commanded posture `q^d` (the integral of the resolved rates).
    pub fn commanded(&self) -> &DVector<T> {
        &self.q_d
    }
}

impl<T: Real> Law<T> for Rmrc<T> {
    fn name(&self) -> &str {
        if self.model.task_space().dim() < self.model.n() { "rmrc_redundant" } else { "rmrc" }
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn reset(&mut self) {
        self.started = false;
        self.report = StepReport::default();
        self.diag = [0.0];
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let dim = self.x_dot.len();
        self.report = StepReport::default();
        let measured_ok = y.q.iter().chain(y.qdot.iter()).all(|v| v.is_finite())
            && (!matches!(self.config.feedback, HandFeedback::Measured { .. }) || y.p.iter().all(|v| v.is_finite()));
        let path_ok = d.next.iter().chain(d.prev.iter()).chain(d.now.iter()).all(|v| v.is_finite());
        if !measured_ok || !path_ok {
            self.report.degraded = true;
            return &self.tau;
        }
        if !self.started {
            self.q_d.copy_from(&y.q);
            self.qd_d.fill(T::zero());
            self.qd_prev.fill(T::zero());
            self.started = true;
        }
        let Tp = self.Tp;
        // The path's hand rate (central difference), and the hand feedback (an extension).
        for r in 0..dim {
            self.x_dot[r] = (d.next[r] - d.prev[r]) / (Tp + Tp);
        }
        self.x.fill(T::zero());
        for i in 0..n {
            self.x[i] = self.q_d[i];
        }
        match self.config.feedback {
            HandFeedback::Open => {}
            HandFeedback::Commanded { .. } => {
                let p = dy::end_point(&self.model, &mut self.data, &self.x);
                for r in 0..dim {
                    self.x_dot[r] += self.kx * (d.now[r] - p[r]);
                }
            }
            HandFeedback::Measured { .. } => {
                for r in 0..dim {
                    self.x_dot[r] += self.kx * (d.now[r] - y.p[r]);
                }
            }
        }
        // N at the commanded posture; resolve (5.7-18) / (5.7-23).
        let J = dy::jacobian(&self.model, &mut self.data, &self.x);
        let Nq = J.view((0, 0), (dim, n));
        let ok = self.resolver.factor(&Nq);
        self.diag[0] = flexarm_numeric::to_f64(self.resolver.condition);
        let cond_ok = ok && self.resolver.condition <= lit(self.config.max_condition);
        if ok {
            let z = match &self.config.null_space {
                NullSpace::None => None,
                NullSpace::RestPosture { .. } => {
                    let k = self.ns[2][0];
                    for i in 0..n {
                        self.z[i] = -k * (self.q_d[i] - self.ns[0][i]);
                    }
                    Some(&self.z)
                }
                NullSpace::JointLimits { .. } => {
                    let k = self.ns[2][0];
                    let two = T::one() + T::one();
                    for i in 0..n {
                        let (lo, hi) = (self.ns[0][i], self.ns[1][i]);
                        let range = hi - lo;
                        self.z[i] = -k * two * (self.q_d[i] - (lo + hi) / two) / (range * range);
                    }
                    Some(&self.z)
                }
            };
            if cond_ok {
                self.resolver.resolve(&Nq, &self.x_dot, z, &mut self.qd_d);
            }
        }
        if !cond_ok {
            // Near a singularity: keep the last rates, say so.
            self.report.degraded = true;
        }
        // The joint servo: computed torque, N-E form, on (q^d, q_dot^d, q_ddot^d).
        for i in 0..n {
            let qdd = (self.qd_d[i] - self.qd_prev[i]) / Tp;
            self.a[i] = qdd + self.kv * (self.qd_d[i] - y.qdot[i]) + self.kp * (self.q_d[i] - y.q[i]);
            self.x[i] = y.q[i];
            self.v[i] = y.qdot[i];
        }
        for j in 0..m {
            self.x[n + j] = T::zero();
        }
        rnea_with_damping(&self.model, &mut self.data, &self.x, &self.v, &self.a, &self.damping, &mut self.tau);
        // Integrate the resolved rates for the next sample.
        for i in 0..n {
            self.q_d[i] += Tp * self.qd_d[i];
        }
        self.qd_prev.copy_from(&self.qd_d);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        alloc::vec!["condition".into()]
    }
    /// The 1-norm condition number of `N A^-1 N^T` at the commanded posture.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}

/// Hand-frame rates to base axes, (5.7-24): `x_dot = diag(0R_h, 0R_h) h_x_dot` with `0R_h` the
/// hand's rotation `[n s a]`; resolving them by (5.7-25), `q_dot = N^-1 diag(0R_h, 0R_h) h_x_dot`,
/// is (5.7-18) of the rotated rates.
pub fn hand_to_base<T: Real>(R_h: &Matrix3<T>, hand: &nalgebra::Vector6<T>) -> nalgebra::Vector6<T> {
    let v = R_h * Vector3::new(hand[0], hand[1], hand[2]);
    let w = R_h * Vector3::new(hand[3], hand[4], hand[5]);
    nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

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
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Controller>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Rmac::<S>::new(model, self, T)))
    }
}

impl RmacConfig {
    /// Critically damped at `omega` rad/s: `k_1 = 2 omega`, `k_2 = omega^2`.
    pub fn critically_damped(omega: f64) -> RmacConfig {
        RmacConfig { k1: 2.0 * omega, k2: omega * omega, max_condition: 1e8 }
    }
}

/// The orientation error (5.7-28): `e_o = (n x n^d + s x s^d + a x a^d) / 2` of the columns of `R`, `R^d`.
pub fn orientation_error<T: Real>(R: &Matrix3<T>, Rd: &Matrix3<T>) -> Vector3<T> {
    let half = lit::<T>(0.5);
    let mut e = Vector3::zeros();
    for c in 0..3 {
        let (r, rd): (Vector3<T>, Vector3<T>) = (R.column(c).into_owned(), Rd.column(c).into_owned());
        e += r.cross(&rd);
    }
    e * half
}

/// `R = Rz(gamma) Ry(beta) Rx(alpha)` of the yaw-pitch-roll angles (5.7-2).
pub fn ypr_rotation<T: Real>(phi: &Vector3<T>) -> Matrix3<T> {
    let (sa, ca) = phi.x.sin_cos();
    let (sb, cb) = phi.y.sin_cos();
    let (sg, cg) = phi.z.sin_cos();
    Matrix3::new(
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    )
}

/// `B(Phi)` of (5.7-6), `Omega = B Phi_dot`, and its time derivative at `Phi_dot`.
fn ypr_omega_map<T: Real>(phi: &Vector3<T>, phid: &Vector3<T>) -> (Matrix3<T>, Matrix3<T>) {
    let (sb, cb) = phi.y.sin_cos();
    let (sg, cg) = phi.z.sin_cos();
    let (bd, gd) = (phid.y, phid.z);
    let z = T::zero();
    let B = Matrix3::new(cg * cb, -sg, z, sg * cb, cg, z, -sb, z, T::one());
    let Bdot = Matrix3::new(
        -cg * sb * bd - sg * cb * gd,
        -cg * gd,
        z,
        -sg * sb * bd + cg * cb * gd,
        -sg * gd,
        z,
        -cb * bd,
        z,
        z,
    );
    (B, Bdot)
}

/// Luh, Walker & Paul's resolved motion acceleration control, generic over the scalar.
#[derive(Clone, Debug)]
pub struct Rmac<T: Real = f64> {
    model: Model,
    period: f64,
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
            period: T,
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
    fn name(&self) -> &str {
        "rmac"
    }
    fn period(&self) -> f64 {
        self.period
    }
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

/// A commanded contact force of RMFC (an extension: the seed controls position only): along the
/// environment's normal the hand pushes with `force`; the position control acts tangentially.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactCommand {
    /// The surface normal towards the free side (normalised here).
    pub normal: (f64, f64, f64),
    /// The force pressed into the surface (N), > 0.
    pub force: f64,
}

/// Settings of [`Rmfc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RmfcConfig {
    /// `K_v > 0` of (5.7-41) (1/s).
    pub kv: f64,
    /// `K_p > 0` of (5.7-41) (1/s^2; the seed's second `K_v`).
    pub kp: f64,
    /// The load's mass `m` of (5.7-43) (kg), > 0.
    pub mass: f64,
    /// The load's principal moments `(I_xx, I_yy, I_zz)` (kg m^2), > 0.
    pub inertia: [f64; 3],
    /// Force convergence (5.7-45): `None` is plain (5.7-44).
    #[serde(default)]
    pub convergence: Option<ForceConvergence>,
    /// A commanded contact force along a surface normal (an extension).
    #[serde(default)]
    pub contact: Option<ContactCommand>,
}

impl ControllerConfig for RmfcConfig {
    fn needs(&self) -> Needs {
        Needs {
            ik_seed: true,
            force_sensor: self.convergence.is_some(),
            environment: self.contact.is_some(),
            ..Needs::default()
        }
    }
    fn validate(&self, _: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        spec::positive("kv", self.kv, " (5.7-42)")?;
        spec::positive("kp", self.kp, " (5.7-42)")?;
        spec::positive("mass", self.mass, " (5.7-43)")?;
        if self.inertia.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(bad(
                "controller.inertia",
                format!("{:?}: each moment must be positive (5.7-43)", self.inertia),
            ));
        }
        if let Some(fc) = self.convergence {
            if !(fc.threshold >= 0.0 && fc.threshold.is_finite()) {
                return Err(bad(
                    "controller.convergence.threshold",
                    format!("{} must be finite and >= 0", fc.threshold),
                ));
            }
            if fc.iterations == 0 {
                return Err(bad("controller.convergence.iterations", "N must be at least 1 (5.7-45)".into()));
            }
        }
        if let Some(c) = self.contact {
            let nn = [c.normal.0, c.normal.1, c.normal.2];
            if !(nn.iter().all(|v| v.is_finite()) && nn.iter().any(|v| *v != 0.0)) {
                return Err(bad("controller.contact.normal", format!("{:?} must be finite and non-zero", c.normal)));
            }
            spec::positive("contact.force", c.force, "")?;
            if self.convergence.is_none() {
                return Err(bad(
                    "controller.convergence",
                    "a contact force needs force convergence (the sensor closes the force loop)".into(),
                ));
            }
        }
        Ok(())
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Controller>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Rmfc::<S>::new(model, self, T)))
    }
}

/// Wu & Paul's force convergence (5.7-45): `F_a(k+1) = F_a(k) + Delta F / (j + 1)` while
/// `|Delta F| > threshold`, `j = 0..N-1` counting the iterations of a set point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceConvergence {
    /// `|Delta F|` (max over components, N or N m) below which `F_a` is left alone, >= 0.
    pub threshold: f64,
    /// `N >= 1` iterations per set point.
    pub iterations: usize,
}

/// Resolved motion force control (Wu & Paul, Fu §5.7.3), generic over the scalar.
///
/// Each sample: the desired hand twist from the homogeneous transforms of consecutive path
/// samples (5.7-39) (`Delta t` multiplying only the skew and `v` part of (5.7-38)), rotated to base
/// axes, and its backward difference as `x_ddot^d` ((5.7-40) is a forward difference; the
/// reference window holds one sample ahead, so the difference is taken one sample back); the
/// commanded hand acceleration (5.7-41) `x_ddot = x_ddot^d + K_v (x_dot^d - x_dot) + K_p x_e` with
/// `x_e = [e_p; e_o]` ((5.7-27), (5.7-28)); the desired wrench (5.7-43) `F^d = M x_ddot` plus the
/// load's weight held up (the sensor sees it: `F^d = M x_ddot - [m g; 0]`); then `tau = N^T F_a`
/// (5.7-44) with `F_a = F^d` (plain) or converged on the measured wrench by (5.7-45), one
/// iteration per sample (each needs a new sensor reading), `gamma = 1/(j+1)` with `j` counting
/// the samples since the last of every `N` (a set point every `N` samples).
///
/// Position-only and planar tasks use the force rows only. The sensor reads hand axes; the law
/// works in base axes (`diag(R, R)`).
#[derive(Clone, Debug)]
pub struct Rmfc<T: Real = f64> {
    model: Model,
    period: f64,
    config: RmfcConfig,
    data: Data<T>,
    Tp: T,
    kv: T,
    kp: T,
    Mdiag: [T; 6],
    weight: Vector3<T>,
    started: bool,
    count: usize,
    report: StepReport,
    x: DVector<T>,
    J6: DMatrix<T>,
    F_a: nalgebra::Vector6<T>,
    tau: DVector<T>,
    diag: [f64; 6],
}

/// The hand twist `[v; omega]` (hand axes) between two poses `Delta t` apart, by (5.7-39).
pub fn transform_twist<T: Real>(
    p0: &Vector3<T>,
    R0: &Matrix3<T>,
    p1: &Vector3<T>,
    R1: &Matrix3<T>,
    dt: T,
) -> nalgebra::Vector6<T> {
    // 0A6(t)^-1 0A6(t + dt) = [R0^T R1, R0^T (p1 - p0)].
    let Rr = R0.transpose() * R1;
    let v = R0.transpose() * (p1 - p0) / dt;
    let half = lit::<T>(0.5);
    let w = Vector3::new(Rr[(2, 1)] - Rr[(1, 2)], Rr[(0, 2)] - Rr[(2, 0)], Rr[(1, 0)] - Rr[(0, 1)]) * (half / dt);
    nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

impl<T: Real> Rmfc<T> {
    /// A controller for `model` at period `T` (the registry checks the parameters).
    pub fn new(model: &Model, config: &RmfcConfig, T: f64) -> Rmfc<T> {
        let (n, nv) = (model.n(), model.nv());
        let g = model.gravity();
        let m = config.mass;
        Rmfc {
            model: model.clone(),
            period: T,
            config: config.clone(),
            data: Data::new(model),
            Tp: lit(T),
            kv: lit(config.kv),
            kp: lit(config.kp),
            Mdiag: [m, m, m, config.inertia[0], config.inertia[1], config.inertia[2]].map(lit),
            weight: Vector3::new(lit(-m * g.x), lit(-m * g.y), lit(-m * g.z)),
            started: false,
            count: 0,
            report: StepReport::default(),
            x: DVector::zeros(nv),
            J6: DMatrix::zeros(6, n),
            F_a: nalgebra::Vector6::zeros(),
            tau: DVector::zeros(n),
            diag: [0.0; 6],
        }
    }

    /// The desired pose of a task sample: position and rotation (yaw-pitch-roll tasks), else the
    /// planar or spatial position with the measured rotation.
    fn pose(ts: TaskSpace, p: &DVector<T>, R_meas: &Matrix3<T>) -> (Vector3<T>, Matrix3<T>) {
        match ts {
            TaskSpace::PositionYawPitchRoll => {
                (Vector3::new(p[0], p[1], p[2]), ypr_rotation(&Vector3::new(p[3], p[4], p[5])))
            }
            TaskSpace::PlanarXY | TaskSpace::PlanarXYTheta => (Vector3::new(p[0], p[1], T::zero()), *R_meas),
            _ => (Vector3::new(p[0], p[1], p[2]), *R_meas),
        }
    }
}

impl<T: Real> Law<T> for Rmfc<T> {
    fn name(&self) -> &str {
        "rmfc"
    }
    fn period(&self) -> f64 {
        self.period
    }
    fn needs_force_sensor(&self) -> bool {
        self.config.convergence.is_some()
    }
    fn needs_environment(&self) -> bool {
        self.config.contact.is_some()
    }
    fn reset(&mut self) {
        self.started = false;
        self.count = 0;
        self.report = StepReport::default();
        self.diag = [0.0; 6];
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let ts = self.model.task_space();
        self.report = StepReport::default();
        let reads_wrench = self.config.convergence.is_some();
        let finite =
            y.q.iter()
                .chain(y.qdot.iter())
                .chain(d.next.iter())
                .chain(d.now.iter())
                .chain(d.prev.iter())
                .all(|v| v.is_finite())
                && (!reads_wrench || (y.wrench.len() == 6 && y.wrench.iter().all(|v| v.is_finite())));
        if !finite {
            self.report.degraded = true;
            return &self.tau;
        }
        let Tp = self.Tp;
        for i in 0..n {
            self.x[i] = y.q[i];
        }
        for j in 0..m {
            self.x[n + j] = T::zero();
        }
        let J = dy::frame_jacobian(&self.model, &mut self.data, &self.x);
        self.J6.copy_from(&J.view((0, 0), (6, n)));
        let (p, R) = (self.data.end_pos, self.data.end_rot_world);
        // Measured hand twist (base axes).
        let mut xd = nalgebra::Vector6::zeros();
        for r in 0..6 {
            for c in 0..n {
                xd[r] += self.J6[(r, c)] * y.qdot[c];
            }
        }
        // Desired poses and twist (5.7-39), in base axes.
        let (p0, R0) = Self::pose(ts, d.now, &R);
        let (p1, R1) = Self::pose(ts, d.next, &R);
        let (pm, Rm) = Self::pose(ts, d.prev, &R);
        let tw = transform_twist(&p0, &R0, &p1, &R1, Tp);
        let tw_prev = transform_twist(&pm, &Rm, &p0, &R0, Tp);
        let to_base = |t: &nalgebra::Vector6<T>, Rb: &Matrix3<T>| {
            let v = Rb * Vector3::new(t[0], t[1], t[2]);
            let w = Rb * Vector3::new(t[3], t[4], t[5]);
            nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
        };
        let xd_d = to_base(&tw, &R0);
        let xd_d_prev = to_base(&tw_prev, &Rm);
        // (5.7-40), one sample back.
        let xdd_d = (xd_d - xd_d_prev) / Tp;
        let e_p = p0 - p;
        let e_o = if ts == TaskSpace::PositionYawPitchRoll { orientation_error(&R, &R0) } else { Vector3::zeros() };
        let x_e = nalgebra::Vector6::new(e_p.x, e_p.y, e_p.z, e_o.x, e_o.y, e_o.z);
        // (5.7-41), (5.7-43): F^d = M x_ddot, plus the load's weight held up.
        let acc = xdd_d + (xd_d - xd) * self.kv + x_e * self.kp;
        let mut F_d = nalgebra::Vector6::zeros();
        for r in 0..6 {
            F_d[r] = self.Mdiag[r] * acc[r];
        }
        if let Some(c) = &self.config.contact {
            // Along the normal the hand presses with the commanded force instead of accelerating
            // the load (the sensor then reads the weight held up minus the push, -f_env).
            let nn = Vector3::new(lit::<T>(c.normal.0), lit(c.normal.1), lit(c.normal.2)).normalize();
            let f = F_d.fixed_rows::<3>(0).into_owned();
            let pushed = f - nn * (nn.dot(&f) + lit::<T>(c.force));
            F_d.fixed_rows_mut::<3>(0).copy_from(&pushed);
        }
        for r in 0..3 {
            F_d[r] += self.weight[r];
        }
        if ts != TaskSpace::PositionYawPitchRoll {
            // No orientation control on position-only tasks.
            for r in 3..6 {
                F_d[r] = T::zero();
            }
        }
        // (5.7-45): force convergence on the measured wrench (hand axes -> base).
        match &self.config.convergence {
            None => self.F_a = F_d,
            Some(fc) => {
                if !self.started {
                    self.F_a = F_d;
                } else {
                    let f0 = R * Vector3::new(y.wrench[0], y.wrench[1], y.wrench[2]);
                    let m0 = R * Vector3::new(y.wrench[3], y.wrench[4], y.wrench[5]);
                    let F_0 = nalgebra::Vector6::new(f0.x, f0.y, f0.z, m0.x, m0.y, m0.z);
                    let dF = F_d - F_0;
                    let big = dF.iter().fold(T::zero(), |a, v| if v.abs() > a { v.abs() } else { a });
                    if big > lit(fc.threshold) {
                        let j = self.count % fc.iterations.max(1);
                        let gamma = T::one() / lit::<T>((j + 1) as f64);
                        self.F_a += dF * gamma;
                    }
                    for r in 0..6 {
                        self.diag[r] = flexarm_numeric::to_f64(dF[r]);
                    }
                }
            }
        }
        self.started = true;
        self.count += 1;
        // (5.7-44): tau = N^T F_a (the force rows only for position tasks).
        let rows = if ts == TaskSpace::PositionYawPitchRoll { 6 } else { 3 };
        for c in 0..n {
            let mut t = T::zero();
            for r in 0..rows {
                t += self.J6[(r, c)] * self.F_a[r];
            }
            self.tau[c] = t;
        }
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        ["dF_x", "dF_y", "dF_z", "dM_x", "dM_y", "dM_z"].iter().map(|s| String::from(*s)).collect()
    }
    /// The force-convergence error `Delta F = F^d - F_0` (base axes) of the last step.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
