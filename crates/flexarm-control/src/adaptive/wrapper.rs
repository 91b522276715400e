//! The `std` wrapper of the adaptive controller: the prior `Theta_0` from the model, and the
//! controller on the simulator's f64 interface.

use super::{AdaptiveConfig, AdaptiveCore, Pairing};
use crate::{Controller, Desired, Measurement, StepReport};
use alloc::{format, string::String, vec, vec::Vec};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use flexarm_timescale::TimescaleError;
use nalgebra::{DMatrix, DVector};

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
            self.tau[i] = flexarm_numeric::to_f64(tau[i]);
        }
        self.report = self.core.report;
        let theta = self.core.rls.theta();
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
