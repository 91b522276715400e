//! Whitney's resolved motion rate control (Fu §5.7.1); see [the module](super).

use super::{condition_bound, default_max_condition, default_servo_pole, gain};
use crate::joint_target::rnea_with_damping;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad, per_joint};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Lu, Real, lit};
use nalgebra::{DMatrix, DVector};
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

impl RmrcConfig {
    /// The weighting `A` as a matrix (`None`: identity); the rows must be `n x n` ([`ControllerConfig::validate`]).
    pub fn weighting_matrix(&self) -> Option<DMatrix<f64>> {
        let n = self.weighting.len();
        (n > 0).then(|| DMatrix::from_fn(n, n, |r, c| self.weighting[r][c]))
    }
}

impl ControllerConfig for RmrcConfig {
    /// `rmrc_redundant` on a task with fewer coordinates than joints (5.7-23).
    fn variant_name(&self, model: &Model) -> Option<&'static str> {
        (model.task_space().dim() < model.n()).then_some("rmrc_redundant")
    }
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
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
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
