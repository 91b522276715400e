//! Lee & Chung's adaptive perturbation control (Fu, Gonzalez & Lee §5.8.3, (5.8-18)-(5.8-39)).
//!
//! **Feedforward.** `u_n = N-E(q^d, q_dot^d, q_ddot^d)` plus the design model's joint damping:
//! one Newton-Euler pass on the nominal trajectory (5.8-18).
//!
//! **Perturbation model.** `dx(k+1) = F dx(k) + G du(k)` (5.8-20), `dx = [q - q^d; q_dot - q_dot^d]`
//! (2n), `du = u - u_n` (n). Its rows are identified by one recursive least-squares estimator
//! with a shared covariance (5.8-32)-(5.8-34) on `z = [dx (2n); du (n)]`: the printed (5.8-26)
//! stops at `x_n`; it runs to `x_2n` here, as (5.8-24) and (5.8-27) need. `P(0) = alpha I`
//! (5.8-35). The covariance update is (5.8-33) with the `1/rho` of exponential forgetting
//! ([`CovarianceUpdate::Exponential`], default) or as printed ([`CovarianceUpdate::Printed`]).
//!
//! **Initial estimates.** `F(0)`, `G(0)` from `A = df/dx`, `B = df/du` of the state equation
//! `x_dot = [q_dot; D^-1 (u - h - c - B q_dot)]` at `x_n(0) = [q_seed; 0]`, `u_n(0) = c(q_seed)`
//! (the move starts at rest at the IK seed), computed exactly by the forward-mode dual scalar
//! `flexarm_opcount::Dual` through `forward_dynamics` (`flexarm_dynamics::linear::linearise`). Discretised as printed (5.8-36)/(5.8-37)
//! (which lack `T^2/2` and `T^3/6` in `G`), as the series `I + AT + A^2T^2/2`,
//! `BT + ABT^2/2 + A^2BT^3/6`, or by the exact zero-order hold ([`Discretisation`]).
//!
//! **Feedback.** The one-step optimal law (5.8-39):
//! `du = -(R + G^T Q G)^-1 G^T Q F dx`, with `Q >= 0` (2n) and `R > 0` (n) diagonal. A singular
//! `R + G^T Q G` degrades the step (`du = 0`, reported). An optional declared dither (a seeded
//! `+-amplitude` sequence added to `du`) keeps the identification excited; it is off by default.

use crate::joint_target::{JointTarget, Rates, rnea_with_damping};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad, per_joint};
use crate::{Desired, Law, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data};
use flexarm_estimation::{ResetRule, Rls, RlsConfig, RlsForm};
use flexarm_model::{Model, TaskSpace};
use flexarm_numeric::{Lu, to_f64};
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// How `F(0)`, `G(0)` are obtained from `A = df/dx`, `B = df/du` over the period `T`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Discretisation {
    /// (5.8-36)/(5.8-37) as printed: `F = I + AT + A^2 T^2/2`, `G = BT + AB T^2 + A^2 B T^3`.
    Printed,
    /// The truncated series: `F = I + AT + A^2 T^2/2`, `G = BT + AB T^2/2 + A^2 B T^3/6`.
    Series,
    /// The exact zero-order hold: `[F G; 0 I] = exp([A B; 0 0] T)`.
    #[default]
    Exact,
}

/// The coordinates of the perturbation state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Space {
    /// `dx = [q - q^d; q_dot - q_dot^d]`: adaptive perturbation control (§5.8.3).
    #[default]
    Joint,
    /// The hand state (5.8-46), `x = (p, Phi, v, Omega)` (orientation tasks) or `(p, v)`
    /// (position tasks) of a square task (`dim = n`): resolved motion adaptive control (§5.8.4).
    Hand,
}

/// Which covariance update (5.8-33) runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum CovarianceUpdate {
    /// `P <- (P - gamma P z z^T P) / rho`: exponential forgetting, as (5.8-30) implies.
    #[default]
    Exponential,
    /// `P <- P - gamma P z z^T P`, as printed (no forgetting of the covariance).
    Printed,
}

/// The hand state of (5.8-46) at `(q, q_dot)` into `out` (2 dim): the task coordinates
/// `p` (and `Phi`, yaw-pitch-roll (5.7-2)), then the hand's linear and angular velocity
/// `(v, Omega) = J_frame q_dot` (5.7-4), (5.7-9) for `PositionYawPitchRoll`, `J q_dot`
/// otherwise (for `PlanarXYTheta` its last row is `theta_dot = omega_z`). Not for
/// `PositionYawPitch` (five task rows, six velocities; the registry refuses it).
/// `q` is the full coordinate vector of a rigid model.
pub fn hand_state<T: Real>(model: &Model, data: &mut Data<T>, q: &DVector<T>, qd: &DVector<T>, out: &mut DVector<T>) {
    let dim = model.task_space().dim();
    let p = dy::end_point(model, data, q);
    for i in 0..dim {
        out[i] = p[i];
    }
    let orient = model.task_space() == TaskSpace::PositionYawPitchRoll;
    let J = if orient { dy::frame_jacobian(model, data, q) } else { dy::jacobian(model, data, q) };
    for r in 0..dim {
        let mut s = T::zero();
        for c in 0..qd.len() {
            s += J[(r, c)] * qd[c];
        }
        out[dim + r] = s;
    }
}

/// `H = d h / d (q, q_dot)` of [`hand_state`] at rest (`q_dot = 0`, where `d v / d q = 0`):
/// `[[J_task, 0], [0, J_vel]]`, with `J_task` the task Jacobian (`S(Phi)` in the orientation
/// rows, (5.7-8)) and `J_vel` the frame Jacobian (or `J_task` for position tasks).
pub fn hand_map_at_rest(model: &Model, q: &[f64]) -> DMatrix<f64> {
    let n = model.n();
    let dim = model.task_space().dim();
    let mut d = Data::<f64>::new(model);
    let x = DVector::from_column_slice(q);
    let Jt = dy::jacobian(model, &mut d, &x).clone_owned();
    let orient = model.task_space() == TaskSpace::PositionYawPitchRoll;
    let Jv = if orient { dy::frame_jacobian(model, &mut d, &x).clone_owned() } else { Jt.clone() };
    let mut H = DMatrix::zeros(2 * dim, 2 * n);
    H.view_mut((0, 0), (dim, n)).copy_from(&Jt.view((0, 0), (dim, n)));
    H.view_mut((dim, n), (dim, n)).copy_from(&Jv.view((0, 0), (dim, n)));
    H
}

/// Settings of [`AdaptivePerturbation`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptivePerturbationConfig {
    /// Weighting factor `rho` in (0, 1) (5.8-30), (5.8-34).
    pub forgetting: f64,
    /// `P(0) = alpha I`, `alpha > 0` (5.8-35).
    pub alpha: f64,
    /// Diagonal of `Q` (2n entries, `>= 0`, not all zero) (5.8-38).
    pub q: Vec<f64>,
    /// Diagonal of `R` (n entries, `> 0`) (5.8-38).
    pub r: Vec<f64>,
    /// How `F(0)`, `G(0)` are discretised ((5.8-36)/(5.8-37) printed, series, exact).
    #[serde(default)]
    pub discretisation: Discretisation,
    /// Which covariance update (5.8-33): with the `1/rho` of forgetting, or as printed.
    #[serde(default)]
    pub covariance: CovarianceUpdate,
    /// Declared dither amplitude added to `du` (N m), or none.
    #[serde(default)]
    pub dither: Option<f64>,
    /// An extension: identify an affine model `dx(k+1) = F dx + G du + b` (a constant regressor
    /// appended to `z`), so that the torque the feedforward's model error leaves, which (5.8-20)
    /// has no term for, is estimated in `b` instead of bending `F` and `G`; (5.8-39) then uses
    /// `F dx + b`. Off: the seed's model.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub affine: bool,
    /// Joint or hand coordinates of the perturbation state (not in a scenario: the variant,
    /// `AdaptivePerturbation` or `ResolvedMotionAdaptive`, chooses).
    #[serde(skip)]
    pub space: Space,
}

/// Lee & Chung's resolved motion adaptive control (§5.8.4): the adaptive perturbation law's
/// fields, the hand state (5.8-46) of a square task as its state ([`Space::Hand`]), the N-E
/// feedforward on the joint reference resolved from the hand set points (5.7-11), (5.7-14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ResolvedMotionAdaptiveConfig(pub AdaptivePerturbationConfig);

impl AdaptivePerturbationConfig {
    fn check(&self, model: &Model, ik_seed: &[f64]) -> Result<(), ControlError> {
        let n = model.n();
        if self.space == Space::Hand {
            let ts = model.task_space();
            if ts.dim() != n || ts == TaskSpace::PositionYawPitch {
                return Err(bad(
                    "controller",
                    format!(
                        "resolved motion adaptive control needs a square task (dim = n = {n}) with the hand state (5.8-46); the task {ts:?} has dim {}",
                        ts.dim()
                    ),
                ));
            }
            spec::start_rank(model, ik_seed, 1e8)?;
        }
        if model.m() != 0 {
            return Err(bad(
                "controller_model",
                format!(
                    "adaptive perturbation identifies the [q; q_dot] map of a rigid design model; this one has {} fictitious joints",
                    model.m()
                ),
            ));
        }
        let rho = self.forgetting;
        if !(rho > 0.0 && rho < 1.0) {
            return Err(bad("controller.forgetting", format!("rho = {rho} must be in (0, 1) (5.8-34)")));
        }
        let alpha = self.alpha;
        if !(alpha > 0.0 && alpha.is_finite()) {
            return Err(bad("controller.alpha", format!("P(0) = alpha I needs alpha > 0, not {alpha} (5.8-35)")));
        }
        per_joint("controller.q", &self.q, 2 * n, |v| v >= 0.0, ">= 0 (Q positive semidefinite, 5.8-38)").map_err(
            |e| match e {
                ControlError::BadField { field, reason } => ControlError::BadField {
                    field,
                    reason: reason.replace("one per actual joint", "2n: positions then rates"),
                },
                e => e,
            },
        )?;
        if self.q.iter().all(|v| *v == 0.0) {
            return Err(bad("controller.q", "Q = 0 asks for no feedback at all (5.8-38)".into()));
        }
        per_joint("controller.r", &self.r, n, |v| v > 0.0, "> 0 (R positive definite, 5.8-38)")?;
        spec::amplitude("dither", self.dither)
    }
}

impl ControllerConfig for AdaptivePerturbationConfig {
    /// `resolved_motion_adaptive` on the hand state.
    fn variant_name(&self, _: &Model) -> Option<&'static str> {
        (self.space == Space::Hand).then_some("resolved_motion_adaptive")
    }
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
        AdaptivePerturbationConfig { space: Space::Joint, ..self.clone() }.check(model, ik_seed)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        let config = AdaptivePerturbationConfig { space: Space::Joint, ..self.clone() };
        Ok(spec::in_precision!(p, model, |S| AdaptivePerturbation::<S>::new(model, &config, T, seed)))
    }
}

impl ControllerConfig for ResolvedMotionAdaptiveConfig {
    fn needs(&self) -> Needs {
        self.0.needs()
    }
    fn validate(&self, model: &Model, _: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
        AdaptivePerturbationConfig { space: Space::Hand, ..self.0.clone() }.check(model, ik_seed)
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        let config = AdaptivePerturbationConfig { space: Space::Hand, ..self.0.clone() };
        Ok(spec::in_precision!(p, model, |S| AdaptivePerturbation::<S>::new(model, &config, T, seed)))
    }
}

/// `A = df/dx` (2n x 2n) and `B = df/du` (2n x n) of `x_dot = [q_dot; q_ddot(q, q_dot, u)]` on a
/// rigid model (`m = 0`) at `x = [q; q_dot]`, `u`: exact, by one dual-number forward-dynamics
/// pass per input direction (3n passes).
pub fn linearise(model: &Model, q: &[f64], qd: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.n();
    assert!(model.m() == 0 && q.len() == n && qd.len() == n && u.len() == n, "a rigid model and n-vectors");
    let v = |s: &[f64]| DVector::from_column_slice(s);
    let lin = dy::linear::linearise(model, &v(q), &v(qd), &v(u));
    (lin.A, lin.B)
}

/// `exp(M)` by scaling and squaring with a degree-16 Taylor polynomial (f64, at construction).
pub fn expm(M: &DMatrix<f64>) -> DMatrix<f64> {
    let norm = M.iter().map(|v| v.abs()).fold(0.0, f64::max) * M.nrows() as f64;
    let s = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let X = M / 2f64.powi(s);
    let mut E = DMatrix::identity(M.nrows(), M.ncols());
    let mut term = E.clone();
    for k in 1..=16 {
        term = &term * &X / k as f64;
        E += &term;
    }
    for _ in 0..s {
        E = &E * &E;
    }
    E
}

/// `F`, `G` of `x(k+1) = F x(k) + G u(k)` from `A`, `B` over `T` by `how`.
pub fn discretise(A: &DMatrix<f64>, B: &DMatrix<f64>, T: f64, how: Discretisation) -> (DMatrix<f64>, DMatrix<f64>) {
    let p = A.nrows();
    let n = B.ncols();
    let I = DMatrix::<f64>::identity(p, p);
    let A2 = A * A;
    match how {
        Discretisation::Printed => (&I + A * T + &A2 * (T * T / 2.0), B * T + A * B * (T * T) + &A2 * B * (T * T * T)),
        Discretisation::Series => {
            (&I + A * T + &A2 * (T * T / 2.0), B * T + A * B * (T * T / 2.0) + &A2 * B * (T * T * T / 6.0))
        }
        Discretisation::Exact => {
            let mut M = DMatrix::zeros(p + n, p + n);
            M.view_mut((0, 0), (p, p)).copy_from(&(A * T));
            M.view_mut((0, p), (p, n)).copy_from(&(B * T));
            let E = expm(&M);
            (E.view((0, 0), (p, p)).into_owned(), E.view((0, p), (p, n)).into_owned())
        }
    }
}

/// Lee & Chung's adaptive perturbation controller, generic over the scalar.
#[derive(Clone, Debug)]
pub struct AdaptivePerturbation<T: Real = f64> {
    /// While set, the estimator is not updated ([`Law::freeze_adaptation`]).
    frozen: bool,
    model: Model,
    config: AdaptivePerturbationConfig,
    data: Data<T>,
    target: JointTarget<T>,
    rls: Rls<T>,
    prior: DMatrix<T>,
    q_w: DVector<T>,
    r_w: DVector<T>,
    damping: DVector<T>,
    started: bool,
    z: DVector<T>,
    dx: DVector<T>,
    Fdx: DVector<T>,
    QG: DMatrix<T>,
    H: DMatrix<T>,
    du: DVector<T>,
    lu: Lu<T>,
    x: DVector<T>,
    v: DVector<T>,
    tau: DVector<T>,
    hand: DVector<T>,
    hand_d: DVector<T>,
    rng: flexarm_numeric::rng::XorShift64,
    report: StepReport,
    diag: alloc::vec::Vec<f64>,
}

impl<T: Real> AdaptivePerturbation<T> {
    /// A controller for the rigid `model` at period `T`; `F(0)`, `G(0)` at rest at `ik_seed`
    /// (the registry checks the parameters).
    pub fn new(model: &Model, config: &AdaptivePerturbationConfig, T: f64, ik_seed: &[f64]) -> AdaptivePerturbation<T> {
        let n = model.n();
        let (F0, G0) = initial_estimates_in(model, ik_seed, T, config.discretisation, config.space);
        // Theta: row i = theta_i^T = [f_i1..f_ip, g_i1..g_in] (5.8-24).
        let extra = usize::from(config.affine);
        let mut theta = DMatrix::<f64>::zeros(2 * n, 3 * n + extra);
        theta.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&F0);
        theta.view_mut((0, 2 * n), (2 * n, n)).copy_from(&G0);
        let prior: DMatrix<T> = theta.map(lit);
        let form = match config.covariance {
            CovarianceUpdate::Exponential => RlsForm::ExponentiallyWeighted,
            CovarianceUpdate::Printed => RlsForm::PrintedNoForgetting,
        };
        let rls_config = RlsConfig { forgetting: config.forgetting, p0: config.alpha, reset: ResetRule::Never, form };
        AdaptivePerturbation {
            frozen: false,
            model: model.clone(),
            config: config.clone(),
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, Rates::Tachometer),
            rls: Rls::with_prior(prior.clone(), rls_config),
            prior,
            q_w: DVector::from_iterator(2 * n, config.q.iter().map(|&v| lit(v))),
            r_w: DVector::from_iterator(n, config.r.iter().map(|&v| lit(v))),
            damping: DVector::from_iterator(n, model.damping().iter().map(|&v| lit(v))),
            started: false,
            z: DVector::zeros(3 * n + extra),
            dx: DVector::zeros(2 * n),
            Fdx: DVector::zeros(2 * n),
            QG: DMatrix::zeros(2 * n, n),
            H: DMatrix::zeros(n, n),
            du: DVector::zeros(n),
            lu: Lu::new(n),
            x: DVector::zeros(n),
            v: DVector::zeros(n),
            tau: DVector::zeros(n),
            hand: DVector::zeros(2 * n),
            hand_d: DVector::zeros(2 * n),
            rng: flexarm_numeric::rng::XorShift64::from_state(0x2545_F491_4F6C_DD1D),
            report: StepReport::default(),
            diag: alloc::vec![0.0; 2 * n * (3 * n + extra) + 2],
        }
    }

    /// The current estimates `[F | G]` (2n x 3n), `[F | G | b]` with the affine extension.
    pub fn estimates(&self) -> &DMatrix<T> {
        self.rls.theta()
    }

    /// Overwrites the estimates `[F | G]` (for studies and tests).
    pub fn set_estimates(&mut self, theta: &DMatrix<T>) {
        self.rls.set_theta(theta);
    }

    fn dither(&mut self) -> f64 {
        if self.rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 }
    }
}

/// `F(0)`, `G(0)`: the linearisation at rest at `q0` under `u = c(q0)`, discretised by `how`.
pub fn initial_estimates(model: &Model, q0: &[f64], T: f64, how: Discretisation) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.n();
    let mut d = Data::<f64>::new(model);
    let x = DVector::from_column_slice(q0);
    let g = dy::gravity(model, &mut d, &x).clone_owned();
    let (A, B) = linearise(model, q0, &alloc::vec![0.0; n], g.as_slice());
    discretise(&A, &B, T, how)
}

/// [`initial_estimates`] in the coordinates of `space`: for the hand state, at rest the hand
/// map's rate of change vanishes, so `F_h = H F H^-1`, `G_h = H G` with `H` of
/// [`hand_map_at_rest`] (a singular `H` leaves the joint-space estimates).
pub fn initial_estimates_in(
    model: &Model,
    q0: &[f64],
    T: f64,
    how: Discretisation,
    space: Space,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (F, G) = initial_estimates(model, q0, T, how);
    match space {
        Space::Joint => (F, G),
        Space::Hand => {
            let H = hand_map_at_rest(model, q0);
            match H.clone().try_inverse() {
                Some(Hi) => (&H * F * Hi, &H * G),
                None => (F, G),
            }
        }
    }
}

impl<T: Real> Law<T> for AdaptivePerturbation<T> {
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
        self.rls.set_theta(&self.prior);
        self.rls.reset_covariance();
        self.rng = flexarm_numeric::rng::XorShift64::from_state(0x2545_F491_4F6C_DD1D);
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.tau;
        }
        // dx(k) = x(k) - x_n(k).
        match self.config.space {
            Space::Joint => {
                for i in 0..n {
                    self.dx[i] = y.q[i] - self.target.q_d[i];
                    self.dx[n + i] = self.target.qd[i] - self.target.qd_d[i];
                }
            }
            Space::Hand => {
                // The hand state from the measured joints, the desired one from the hand set
                // point p^d and the resolved rates (v^d, Omega^d) = J(q^d) q_dot^d.
                for i in 0..n {
                    self.x[i] = y.q[i];
                    self.v[i] = self.target.qd[i];
                }
                hand_state(&self.model, &mut self.data, &self.x, &self.v, &mut self.hand);
                for i in 0..n {
                    self.x[i] = self.target.q_d[i];
                    self.v[i] = self.target.qd_d[i];
                }
                hand_state(&self.model, &mut self.data, &self.x, &self.v, &mut self.hand_d);
                if d.now.len() == n {
                    for i in 0..n {
                        self.hand_d[i] = d.now[i];
                    }
                }
                let npos = match self.model.task_space() {
                    TaskSpace::PlanarXY | TaskSpace::PlanarXYTheta => 2,
                    _ => 3,
                };
                let (pi, two_pi) = (T::pi(), T::two_pi());
                for i in 0..2 * n {
                    let mut e = self.hand[i] - self.hand_d[i];
                    if i >= npos && i < n {
                        // Angles: the difference on (-pi, pi].
                        while e > pi {
                            e -= two_pi;
                        }
                        while e <= -pi {
                            e += two_pi;
                        }
                    }
                    self.dx[i] = e;
                }
            }
        }
        // Identify with z(k-1) and dx(k) (5.8-32)-(5.8-34); the residual (5.8-29) is the one-step
        // prediction error of the estimates held before this update.
        if self.started && !self.frozen {
            let step = self.rls.update(&self.z, &self.dx);
            if step.rejected {
                self.report.estimator_rejected = true;
            }
            let at = self.diag.len() - 2;
            self.diag[at] = to_f64(self.rls.prediction_error());
        } else {
            let at = self.diag.len() - 2;
            self.diag[at] = 0.0;
        }
        let at = self.diag.len() - 1;
        self.diag[at] = to_f64(self.dx.norm());
        // (5.8-39): du = -(R + G^T Q G)^-1 G^T Q F dx.
        let ok = one_step_optimal(
            self.rls.theta(),
            &self.q_w,
            &self.r_w,
            &self.dx,
            &mut self.Fdx,
            &mut self.QG,
            &mut self.H,
            &mut self.lu,
            &mut self.du,
        );
        if !ok {
            self.report.degraded = true;
        }
        if let Some(amp) = self.config.dither {
            for i in 0..n {
                let s = self.dither();
                self.du[i] += lit::<T>(amp * s);
            }
        }
        // Feedforward: u_n = N-E(q^d, q_dot^d, q_ddot^d) + B q_dot^d.
        for i in 0..n {
            self.x[i] = self.target.q_d[i];
            self.v[i] = self.target.qd_d[i];
        }
        rnea_with_damping(
            &self.model,
            &mut self.data,
            &self.x,
            &self.v,
            &self.target.qdd_d,
            &self.damping,
            &mut self.tau,
        );
        for i in 0..n {
            self.tau[i] += self.du[i];
        }
        // z(k) = [dx(k); du(k)] for the next identification.
        for i in 0..2 * n {
            self.z[i] = self.dx[i];
        }
        for i in 0..n {
            self.z[2 * n + i] = self.du[i];
        }
        if self.config.affine {
            self.z[3 * n] = T::one();
        }
        let th = self.rls.theta();
        for (k, v) in th.iter().enumerate() {
            self.diag[k] = to_f64(*v);
        }
        self.started = true;
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> alloc::vec::Vec<alloc::string::String> {
        let n = self.model.n();
        let mut v = alloc::vec::Vec::new();
        // Column-major over [F | G] (2n x 3n).
        for c in 0..3 * n + usize::from(self.config.affine) {
            for r in 0..2 * n {
                if c < 2 * n {
                    v.push(alloc::format!("F_{}_{}", r + 1, c + 1));
                } else if c < 3 * n {
                    v.push(alloc::format!("G_{}_{}", r + 1, c - 2 * n + 1));
                } else {
                    v.push(alloc::format!("b_{}", r + 1));
                }
            }
        }
        v.push("prediction_error".into());
        v.push("dx_norm".into());
        v
    }
    /// The estimates `[F | G]` column by column, then the one-step prediction error `|e(k)|`
    /// (5.8-29) and `|dx(k)|`.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}

/// The one-step optimal feedback (5.8-39) from the estimates `theta = [F | G]` (2n x 3n):
/// `du = -(R + G^T Q G)^-1 G^T Q F dx` (`F dx + b` when `theta = [F | G | b]`, 2n x (3n + 1)) with `Q = diag(q_w)`, `R = diag(r_w)`, into `du`, using the
/// scratch `Fdx` (2n), `QG` (2n x n), `H` (n x n) and `lu` (n). Allocation-free. Returns false
/// (and `du = 0`) when `R + G^T Q G` is singular or the result is not finite.
#[allow(clippy::too_many_arguments)]
pub fn one_step_optimal<T: Real>(
    theta: &DMatrix<T>,
    q_w: &DVector<T>,
    r_w: &DVector<T>,
    dx: &DVector<T>,
    Fdx: &mut DVector<T>,
    QG: &mut DMatrix<T>,
    H: &mut DMatrix<T>,
    lu: &mut Lu<T>,
    du: &mut DVector<T>,
) -> bool {
    let n = du.len();
    let p = 2 * n;
    // Q F dx (2n) and Q G (2n x n).
    for i in 0..p {
        // F dx, plus b when theta carries the affine column.
        let mut s = if theta.ncols() > p + n { theta[(i, p + n)] } else { T::zero() };
        for j in 0..p {
            s += theta[(i, j)] * dx[j];
        }
        Fdx[i] = s * q_w[i];
        for j in 0..n {
            QG[(i, j)] = q_w[i] * theta[(i, p + j)];
        }
    }
    // H = R + G^T (Q G) (symmetric: one triangle), du = -G^T (Q F dx).
    for a in 0..n {
        for b in a..n {
            let mut s = if a == b { r_w[a] } else { T::zero() };
            for i in 0..p {
                s += theta[(i, p + a)] * QG[(i, b)];
            }
            H[(a, b)] = s;
            H[(b, a)] = s;
        }
        let mut s = T::zero();
        for i in 0..p {
            s += theta[(i, p + a)] * Fdx[i];
        }
        du[a] = -s;
    }
    if lu.factor(H) {
        lu.solve_in_place(du);
        if du.iter().all(|v| v.is_finite()) {
            return true;
        }
    }
    du.fill(T::zero());
    false
}
