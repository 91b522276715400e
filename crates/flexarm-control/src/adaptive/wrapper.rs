//! The `std` wrapper of the adaptive controller: the prior `Theta_0` from the model, and the
//! controller on the simulator's f64 interface.

use super::{AdaptiveConfig, AdaptiveCore, Pairing, RobustEstimation};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::{format, string::String, vec, vec::Vec};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use flexarm_opcount::Counted;
use flexarm_timescale::TimescaleError;
use nalgebra::{DMatrix, DVector};

impl ControllerConfig for AdaptiveConfig {
    /// The pairing (4.7) and the robust options in the name: `adaptive`, `adaptive_literal`,
    /// `adaptive_robust`, `adaptive_literal_robust`.
    fn variant_name(&self, _: &Model) -> Option<&'static str> {
        match (self.pairing, self.robust.is_active()) {
            (Pairing::Centred, false) => None,
            (Pairing::Literal, false) => Some("adaptive_literal"),
            (Pairing::Centred, true) => Some("adaptive_robust"),
            (Pairing::Literal, true) => Some("adaptive_literal_robust"),
        }
    }
    const LEGACY_IK_SEED: bool = true;
    fn needs(&self) -> Needs {
        // The prior comes from the measured start, not from inverse kinematics.
        Needs::default()
    }
    fn validate(&self, _: &Model, T: f64, _: &[f64]) -> Result<(), ControlError> {
        check_robust(&self.robust, T)?;
        spec::pole("controller.slow", self.slow, T)?;
        spec::pole("controller.fast", self.fast, T)?;
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(bad("controller.forgetting", format!("{} must be in (0, 1]", self.forgetting)));
        }
        spec::positive("p0", self.p0, "")?;
        if !(self.reset_above > 0.0) {
            return Err(bad("controller.reset_above", format!("{} must be positive", self.reset_above)));
        }
        let w = self.washout;
        if !(w.is_finite() && w >= 0.0) {
            return Err(bad("controller.washout", format!("{w} must be finite and >= 0 (rad/s; 0: none)")));
        }
        spec::amplitude("excitation", self.excitation)
    }
    fn slow_fast_poles(&self) -> Option<(crate::poles::Pole, crate::poles::Pole)> {
        Some((self.slow, self.fast))
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(match p {
            Precision::F64 => Box::new(Adaptive::<f64>::new(model, self, T, None)?),
            Precision::F32 => Box::new(Adaptive::<f32>::new(model, self, T, None)?),
            Precision::Counted => Box::new(Adaptive::<Counted>::new(model, self, T, None)?),
        })
    }
}

/// The robust estimator's fields, each refusal naming `controller.robust.<field>`.
fn check_robust(r: &RobustEstimation, T: f64) -> Result<(), ControlError> {
    if let Some(f) = &r.filter {
        f.pole_at(T).map_err(|reason| bad("controller.robust.filter", format!("{f:?}: {reason}")))?;
    }
    if !(r.noise_std >= 0.0 && r.noise_std.is_finite()) {
        return Err(bad("controller.robust.noise_std", format!("{} must be a finite std >= 0", r.noise_std)));
    }
    if !(r.dead_zone >= 0.0 && r.dead_zone.is_finite()) {
        return Err(bad("controller.robust.dead_zone", format!("{} must be a finite multiple >= 0", r.dead_zone)));
    }
    if r.dead_zone > 0.0 && r.noise_std == 0.0 {
        return Err(bad(
            "controller.robust.dead_zone",
            "a dead zone needs the declared noise level `noise_std` > 0".into(),
        ));
    }
    if let Some(p) = r.projection
        && !(p > 0.0 && p.is_finite())
    {
        return Err(bad(
            "controller.robust.projection",
            format!("{p}: the box must have a positive finite half-width (an empty set otherwise)"),
        ));
    }
    if let Some(c) = r.max_trace
        && !(c > 0.0 && c.is_finite())
    {
        return Err(bad("controller.robust.max_trace", format!("{c} must be positive and finite")));
    }
    Ok(())
}

/// `Theta = [E, -T E c]` of the model at the state `(x, v)`: the prior, and the true value in tests.
pub fn model_theta(model: &Model, x: &DVector<f64>, v: &DVector<f64>, T: f64) -> Option<DMatrix<f64>> {
    let N = model.nv();
    let mut data = Data::<f64>::new(model);
    let cm = dy::cartesian_model(model, &mut data, x, v, 1e8).ok()?;
    let (mut A, mut cvec) = (DMatrix::zeros(N, N), DVector::zeros(N));
    assemble(model.n(), cm, &mut A, &mut cvec);
    let E = A.try_inverse()?;
    let mut theta = DMatrix::zeros(N, N + 1);
    theta.view_mut((0, 0), (N, N)).copy_from(&E);
    theta.set_column(N, &(-(&E * cvec) * T));
    Some(theta)
}

/// `A = [A_pp A_pe; A_ep A_ee]` and `c = [c_p; c_eps]` of the cartesian model (2.5), for `n`
/// actual joints.
fn assemble(n: usize, cm: &dy::CartesianModel<f64>, A: &mut DMatrix<f64>, c: &mut DVector<f64>) {
    let N = A.nrows();
    A.view_mut((0, 0), (n, n)).copy_from(&cm.A_pp);
    A.view_mut((0, n), (n, N - n)).copy_from(&cm.A_pe);
    A.view_mut((n, 0), (N - n, n)).copy_from(&cm.A_ep);
    A.view_mut((n, n), (N - n, N - n)).copy_from(&cm.A_ee);
    c.rows_mut(0, n).copy_from(&cm.c_p);
    c.rows_mut(n, N - n).copy_from(&cm.c_e);
}

/// The workspace of [`model_theta_into`]: the dynamics' `Data`, the assembled `A` and its LU.
#[derive(Clone, Debug)]
pub struct ModelThetaWorkspace {
    data: Data<f64>,
    A: DMatrix<f64>,
    E: DMatrix<f64>,
    c: DVector<f64>,
    lu: flexarm_numeric::Lu<f64>,
    v: DVector<f64>,
}

impl ModelThetaWorkspace {
    /// A workspace sized for `model` (allocates; [`model_theta_into`] does not).
    pub fn new(model: &Model) -> ModelThetaWorkspace {
        let N = model.nv();
        ModelThetaWorkspace {
            data: Data::new(model),
            A: DMatrix::zeros(N, N),
            E: DMatrix::zeros(N, N),
            c: DVector::zeros(N),
            lu: flexarm_numeric::Lu::new(N),
            v: DVector::zeros(N),
        }
    }
}

/// [`model_theta`] at rest (`v = 0`) into `out` (`N x (N + 1)`), allocation-free: the model's
/// `Theta_m` of model-referenced estimation. False when `J_q` or `A` is singular (`out` unchanged).
pub fn model_theta_into(
    model: &Model,
    ws: &mut ModelThetaWorkspace,
    x: &DVector<f64>,
    T: f64,
    out: &mut DMatrix<f64>,
) -> bool {
    let (N, n) = (model.nv(), model.n());
    let ModelThetaWorkspace { data, A, E, c, lu, v } = ws;
    let Ok(cm) = dy::cartesian_model(model, data, x, v, 1e8) else { return false };
    assemble(n, cm, A, c);
    if !lu.factor(&A.view((0, 0), (N, N))) {
        return false;
    }
    lu.inverse_to(E);
    out.view_mut((0, 0), (N, N)).copy_from(E);
    // -T E c, entry by entry.
    for i in 0..N {
        let mut s = 0.0;
        for j in 0..N {
            s += E[(i, j)] * c[j];
        }
        out[(i, N)] = -T * s;
    }
    out.iter().all(|v| v.is_finite())
}

/// The adaptive controller on the simulator's f64 interface, with the core in scalar `T`
/// (f64, or f32 as on an embedded target: measurements are rounded to `T`, torques widened back).
///
/// With a given prior nothing but the core runs in a step. Without one, the first step after
/// construction or [`Law::reset`] computes the prior from the model at the measured start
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
    /// Model-referenced estimation: the workspace, `Theta_m` in f64 and in `T`, and `x`.
    reference: Option<(ModelThetaWorkspace, DMatrix<f64>, DMatrix<T>, DVector<f64>)>,
    /// Diagnostics: `Theta` row-major, then the a-priori prediction error and the reset count.
    diag: Vec<f64>,
}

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
            diag: vec![0.0; (n + m) * (n + m + 1) + 2],
            reference: config.robust.model_reference.then(|| {
                (
                    ModelThetaWorkspace::new(model),
                    DMatrix::zeros(n + m, n + m + 1),
                    DMatrix::zeros(n + m, n + m + 1),
                    DVector::zeros(n + m),
                )
            }),
        })
    }

    /// The model-free core.
    pub fn core(&self) -> &AdaptiveCore<T> {
        &self.core
    }
}

impl<T: Real> Law<f64> for Adaptive<T> {
    fn reset(&mut self) {
        match &self.given_prior {
            Some(t0) => {
                self.core.restart(t0);
                self.prior_ready = true;
            }
            None => self.prior_ready = false,
        }
        self.core.frozen = false;
        self.report = StepReport::default();
    }

    fn freeze_adaptation(&mut self, frozen: bool) {
        self.core.frozen = frozen;
    }

    fn step(&mut self, k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> &DVector<f64> {
        let (n, m) = (self.model.n(), self.model.m());
        if !self.prior_ready {
            // Initialisation: the prior from the model at the measured start, at rest.
            let x = DVector::from_iterator(n + m, y.q.iter().chain(y.delta.iter()).copied());
            // Model-referenced: the estimate is a correction to the model's Theta, zero at first.
            let prior = match self.reference {
                Some(_) => Some(DMatrix::zeros(n + m, n + m + 1)),
                None => model_theta(&self.model, &x, &DVector::zeros(n + m), self.period),
            };
            match prior {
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
        let mut reference_failed = false;
        if let Some((ws, theta_m, theta_t, x)) = &mut self.reference {
            for (xi, v) in x.iter_mut().zip(y.q.iter().chain(y.delta.iter())) {
                *xi = *v;
            }
            // A singular model keeps the last Theta_m (the step is flagged degraded).
            if model_theta_into(&self.model, ws, x, self.period, theta_m) {
                for (t, &v) in theta_t.iter_mut().zip(theta_m.iter()) {
                    *t = lit(v);
                }
            } else {
                reference_failed = true;
            }
            self.core.set_reference(theta_t);
        }
        let tau = self.core.step(k, &self.p, &self.eps, &self.pd[0], &self.pd[1], &self.pd[2]);
        for i in 0..n {
            self.tau[i] = flexarm_numeric::to_f64(tau[i]);
        }
        self.report = self.core.report;
        self.report.degraded |= reference_failed;
        let theta = self.core.theta();
        let (rows, cols) = theta.shape();
        for r in 0..rows {
            for c_ in 0..cols {
                self.diag[r * cols + c_] = flexarm_numeric::to_f64(theta[(r, c_)]);
            }
        }
        self.diag[rows * cols] = flexarm_numeric::to_f64(self.core.rls.prediction_error());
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
