#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! Recursive least-squares estimation of a parameter matrix, `y_k = Theta phi_k`, with forgetting.
//!
//! Bodur & Sezer (1993) eqs. (4.5)-(4.6): minimise `J_k = sum_l gamma^(k-l) |y_l - Theta phi_l|^2` by
//! `Theta_k = Theta_(k-1) + alpha_k (y_k - Theta_(k-1) phi_k) phi_k^T P_(k-1)`,
//! `P_k = gamma^-1 (P_(k-1) - alpha_k P_(k-1) phi_k phi_k^T P_(k-1))`, with
//! `alpha_k = (1 + phi_k^T P_(k-1) phi_k)^-1` ([`RlsForm::BodurSezer`]) or, in Goodwin & Sin's
//! exponentially weighted form (Fu et al. eq. 5.8-14), `alpha_k = (gamma + phi^T P phi)^-1`
//! ([`RlsForm::ExponentiallyWeighted`]); the two agree for `gamma = 1`.
//!
//! Cost per update is `O(p^2 + q p)` for `p = dim phi`, `q = dim y`, with no allocation.
//! `P` stays exactly symmetric: the rank-one update `P - alpha u u^T` with `u = P phi` is formed
//! elementwise as `u_i u_j`, the same number for `(i, j)` and `(j, i)`, and only the upper triangle
//! is computed and mirrored. Positive definiteness is protected by rejecting non-finite data and a
//! non-positive `1 + phi^T P phi`, and by the reset rule (the paper: `P <- P_0` whenever a diagonal
//! element exceeds a bound), which each update reports.
//!
//! This crate knows nothing about robots: the regressors of eq. (4.3) are built in `flexarm-control`.
//! [`ArRegressor`] builds Fu's per-joint autoregressive regressor (5.8-12).
//!
//! Without the default `std` feature the crate is `#![no_std]` (with `alloc` for construction).

#![cfg_attr(not(feature = "std"), no_std)]
#![allow(non_snake_case)]

extern crate alloc;

use nalgebra::{DMatrix, DVector, RealField};

pub mod kalman;

/// Which gain normalisation (4.6) uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RlsForm {
    /// `alpha = 1 / (1 + phi^T P phi)`, as printed in Bodur & Sezer (4.6).
    BodurSezer,
    /// `alpha = 1 / (gamma + phi^T P phi)`: exact exponentially weighted least squares (Goodwin & Sin; Fu 5.8-14).
    ExponentiallyWeighted,
    /// Fu (5.8-32)-(5.8-34) as printed: `alpha = 1 / (rho + phi^T P phi)` but
    /// `P <- P - alpha P phi phi^T P`, without the `1/rho` of exponential forgetting (a misprint:
    /// this `P` only shrinks, so old data is never forgotten). Kept to run the seed both ways.
    PrintedNoForgetting,
}

/// When the covariance is reset to `P_0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResetRule {
    /// Never.
    Never,
    /// Whenever a diagonal element of `P` exceeds the bound (Bodur & Sezer §5.3: 50).
    DiagonalAbove(f64),
    /// Whenever the trace of `P` exceeds the bound.
    TraceAbove(f64),
}

/// Recursive least-squares settings, eqs. (4.5)-(4.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RlsConfig {
    /// Forgetting factor `gamma`, `0 < gamma <= 1`.
    pub forgetting: f64,
    /// Initial covariance `P_0 = p0 I`.
    pub p0: f64,
    /// Covariance reset rule.
    pub reset: ResetRule,
    /// Gain normalisation.
    pub form: RlsForm,
}

impl RlsConfig {
    /// The values of Fig. 7 (§5.3): `gamma = 0.8`, `P_0 = 20 I`, reset when a diagonal element exceeds 50, the paper's (4.6).
    pub fn bodur_sezer_1993() -> RlsConfig {
        RlsConfig { forgetting: 0.8, p0: 20.0, reset: ResetRule::DiagonalAbove(50.0), form: RlsForm::BodurSezer }
    }
    /// Ordinary recursive least squares: no forgetting, no reset, `P_0 = p0 I`.
    pub fn plain(p0: f64) -> RlsConfig {
        RlsConfig { forgetting: 1.0, p0, reset: ResetRule::Never, form: RlsForm::ExponentiallyWeighted }
    }
}

/// What one update did. The norm of its prediction error is [`Rls::prediction_error`], formed
/// only when asked for (a diagnostic: `q` multiplications and a square root the update does not need).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RlsStep {
    /// The covariance was reset to `P_0` after this update.
    pub reset: bool,
    /// The data were rejected (non-finite, or `1 + phi^T P phi <= 0`); nothing changed.
    pub rejected: bool,
    /// The prediction error was inside the dead zone ([`Robust::dead_zone`]): nothing changed.
    pub in_dead_zone: bool,
    /// The estimate left the parameter set and was projected back onto it ([`Rls::set_bounds`]).
    pub projected: bool,
    /// The covariance's trace exceeded [`Robust::max_trace`] and `P` was scaled down to it.
    pub trace_scaled: bool,
}

/// The robust modifications of the update (4.6) that robust adaptive control uses against
/// unmodelled noise. All are off by default, and off they leave every number of (4.6) unchanged
/// (the update runs the same operations in the same order).
///
/// - A **dead zone** on the a-priori prediction error (Egardt 1979; Ioannou & Sun, *Robust
///   Adaptive Control*, 1996, §8.5.4; Goodwin & Sin 1984, §3.6): when `|y - Theta phi| <= d0`
///   the sample is skipped, `Theta` and `P` unchanged (so that `P` does not grow by `1/gamma`
///   either). With `d0` above the noise's contribution to the error, noise alone cannot drive the
///   estimate.
/// - A **bounded covariance** (the constant-trace rule of Goodwin & Sin 1984, §3.7, as an upper
///   bound): after the update, when `tr P > c` the covariance is scaled to `P c / tr P`. With
///   forgetting this bounds the gain in directions that the data do not excite (no covariance
///   wind-up) without the jump of a reset. Its price: as the unexcited directions take most of
///   the trace, the gain in the excited ones shrinks, so learning slows.
///
/// Parameter projection (onto a box the user states) is [`Rls::set_bounds`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Robust {
    /// Dead-zone width `d0` on the Euclidean norm of the prediction error (0: off).
    pub dead_zone: f64,
    /// Upper bound `c` on `tr P` (None: off).
    pub max_trace: Option<f64>,
}

/// The estimator: `Theta` (`q x p`) and its covariance `P` (`p x p`).
#[derive(Clone, Debug)]
pub struct Rls<T: RealField + Copy> {
    theta: DMatrix<T>,
    P: DMatrix<T>,
    config: RlsConfig,
    u: DVector<T>,
    w: DVector<T>,
    err: DVector<T>,
    resets: usize,
    updates: usize,
    /// `d0^2` (the test compares squared norms) and `c` of [`Robust`]; zero and `None` when off.
    dead_zone_sq: T,
    max_trace: Option<T>,
    /// The projection box `lo <= Theta <= hi`, entry by entry ([`Rls::set_bounds`]).
    bounds: Option<(DMatrix<T>, DMatrix<T>)>,
}

impl<T: RealField + Copy> Rls<T> {
    /// An estimator for `y` of dimension `q` and `phi` of dimension `p`, from `Theta_0 = 0`.
    /// Panics on an invalid configuration (`gamma` outside (0, 1], `p0 <= 0`): a programmer error.
    #[track_caller]
    pub fn new(q: usize, p: usize, config: RlsConfig) -> Rls<T> {
        Rls::with_prior(DMatrix::zeros(q, p), config)
    }

    /// An estimator starting from the prior `Theta_0`.
    #[track_caller]
    pub fn with_prior(theta0: DMatrix<T>, config: RlsConfig) -> Rls<T> {
        assert!(config.forgetting > 0.0 && config.forgetting <= 1.0, "forgetting factor must be in (0, 1]");
        assert!(config.p0 > 0.0, "P_0 must be positive definite");
        let (q, p) = theta0.shape();
        let mut r = Rls {
            theta: theta0,
            P: DMatrix::zeros(p, p),
            config,
            u: DVector::zeros(p),
            w: DVector::zeros(p),
            err: DVector::zeros(q),
            resets: 0,
            updates: 0,
            dead_zone_sq: T::zero(),
            max_trace: None,
            bounds: None,
        };
        r.reset_covariance();
        r
    }

    /// The robust modifications of [`Robust`]. Panics on a negative or non-finite dead zone or a
    /// non-positive trace bound: a programmer error (the registry checks a scenario's fields first).
    #[track_caller]
    pub fn set_robust(&mut self, robust: Robust) {
        assert!(robust.dead_zone >= 0.0 && robust.dead_zone.is_finite(), "the dead zone must be finite and >= 0");
        assert!(robust.max_trace.is_none_or(|c| c > 0.0 && c.is_finite()), "the trace bound must be positive");
        let d0: T = nalgebra::convert(robust.dead_zone);
        self.dead_zone_sq = d0 * d0;
        self.max_trace = robust.max_trace.map(nalgebra::convert);
    }

    /// Parameter projection onto the box `lo <= Theta <= hi` (entry by entry, the shape of
    /// `Theta`): after each update an entry outside its interval is set to the nearest end. For a
    /// box this is the Euclidean projection onto the set (Ioannou & Sun 1996, §4.4.2; Goodwin &
    /// Sin 1984, §3.6 use the same clipping). The current estimate is projected at once. The
    /// first call allocates the box; later calls copy into it (allocation-free).
    /// Panics when a shape differs or an interval is empty: a programmer error.
    #[track_caller]
    pub fn set_bounds(&mut self, lo: &DMatrix<T>, hi: &DMatrix<T>) {
        assert!(lo.shape() == self.theta.shape() && hi.shape() == self.theta.shape(), "bounds must be shaped as Theta");
        assert!(lo.iter().zip(hi.iter()).all(|(a, b)| a <= b), "every interval lo <= hi must be non-empty");
        match &mut self.bounds {
            Some((l, h)) => {
                l.copy_from(lo);
                h.copy_from(hi);
            }
            None => self.bounds = Some((lo.clone(), hi.clone())),
        }
        self.project();
    }

    /// Clips `Theta` into the box; true if an entry moved.
    fn project(&mut self) -> bool {
        let Some((lo, hi)) = &self.bounds else { return false };
        let mut moved = false;
        for ((t, &l), &h) in self.theta.as_mut_slice().iter_mut().zip(lo.as_slice()).zip(hi.as_slice()) {
            if *t < l {
                *t = l;
                moved = true;
            } else if *t > h {
                *t = h;
                moved = true;
            }
        }
        moved
    }

    /// An estimator initialised by non-recursive least squares over the first samples (the columns of
    /// `Phi`, `p x N`, and `Y`, `q x N`), the paper's `(n+m+1)`-step alternative to a model prior:
    /// `Theta_0 = Y Phi^T (Phi Phi^T)^-1`, then `P = P_0`. `None` when the samples do not excite every
    /// direction of `phi` (`Phi Phi^T` singular).
    pub fn from_batch(Phi: &DMatrix<T>, Y: &DMatrix<T>, config: RlsConfig) -> Option<Rls<T>> {
        let theta0 = batch_least_squares(Phi, Y, T::zero())?;
        if theta0.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Rls::with_prior(theta0, config))
    }

    /// `P <- P_0 = p0 I`.
    pub fn reset_covariance(&mut self) {
        let p0: T = nalgebra::convert(self.config.p0);
        // On the slice (nalgebra's element-wise `fill` costs a few ns more at these sizes).
        let p = self.P.nrows();
        let P = self.P.as_mut_slice();
        P.fill(T::zero());
        for i in 0..p {
            P[i * (p + 1)] = p0;
        }
    }

    /// Back to the state just after [`Rls::with_prior`]`(theta0, ..)`, the robust options and bounds
    /// kept: `Theta = Theta_0`, `P = P_0`, no updates or resets counted. Allocation-free.
    pub fn restart(&mut self, theta0: &DMatrix<T>) {
        self.theta.copy_from(theta0);
        self.reset_covariance();
        self.resets = 0;
        self.updates = 0;
        self.err.fill(T::zero());
    }

    /// Replaces the estimate (e.g. after a batch initialisation); the covariance is left as is.
    pub fn set_theta(&mut self, theta: &DMatrix<T>) {
        self.theta.copy_from(theta);
    }

    /// The current estimate `Theta`.
    pub fn theta(&self) -> &DMatrix<T> {
        &self.theta
    }

    /// The covariance `P`.
    pub fn covariance(&self) -> &DMatrix<T> {
        &self.P
    }

    /// The norm of the last update's a-priori prediction error, `|y - Theta_(k-1) phi|`, formed
    /// on call from the error the update kept (zero after a rejected update, and before the first).
    pub fn prediction_error(&self) -> T {
        dot(self.err.as_slice(), self.err.as_slice()).sqrt()
    }

    /// Number of covariance resets so far.
    pub fn resets(&self) -> usize {
        self.resets
    }

    /// Number of accepted updates so far.
    pub fn updates(&self) -> usize {
        self.updates
    }

    /// One update with regressor `phi` and observation `y`, eq. (4.6). Allocation-free, `O(p^2 + qp)`.
    pub fn update(&mut self, phi: &DVector<T>, y: &DVector<T>) -> RlsStep {
        let (q, p) = self.theta.shape();
        assert!(phi.len() == p && y.len() == q, "phi must have {p} entries and y {q}");
        self.update_with(phi.as_slice(), false, y)
    }

    /// [`Rls::update`] with the regressor `[phi; 1]` (`phi` has `p - 1` entries): an affine model
    /// `y = Theta_1 phi + theta_0`, as the adaptive controller's (4.3). The same numbers as
    /// `update(&[phi; 1], y)` bit for bit, without the multiplications by the constant one
    /// (`p + q + 1` fewer).
    pub fn update_affine(&mut self, phi: &DVector<T>, y: &DVector<T>) -> RlsStep {
        let (q, p) = self.theta.shape();
        assert!(p >= 1 && phi.len() + 1 == p && y.len() == q, "phi must have {} entries and y {q}", p.max(1) - 1);
        self.update_with(phi.as_slice(), true, y)
    }

    /// The update of (4.6) for the regressor `phi`, or `[phi; 1]` when `affine`. The adaptive
    /// controller's shape, affine with `p = q + 1`, is compiled for each small `q`
    /// ([`flexarm_numeric::small_size`]); every other shape runs the same code at run-time sizes.
    fn update_with(&mut self, phi: &[T], affine: bool, y: &DVector<T>) -> RlsStep {
        let (q, p) = self.theta.shape();
        let y = y.as_slice();
        if affine && p == q + 1 {
            flexarm_numeric::small_size!(q, |q| self.update_sized(phi, true, y, q, q + 1))
        } else {
            self.update_sized(phi, affine, y, q, p)
        }
    }

    /// [`Rls::update_with`] for `Theta` of shape `q x p`.
    #[inline(always)]
    fn update_sized(&mut self, phi: &[T], affine: bool, y: &[T], q: usize, p: usize) -> RlsStep {
        let h = if affine { p - 1 } else { p };
        let (phi, y) = (&phi[..h], &y[..q]);
        let mut step = RlsStep::default();
        // Branch-free over the data (one test at the end, not one per value).
        // (Two folds: a chained iterator is not unrolled.)
        let all_finite = |v: &[T]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        let finite = all_finite(phi) & all_finite(y);
        if !finite {
            self.err.fill(T::zero());
            step.rejected = true;
            return step;
        }
        // Written out (nalgebra's generic gemv/ger scale by alpha and beta: about 2.5x the
        // multiplications). u = P phi: P is symmetric, so u_i is column i of P dotted with phi;
        // the constant one of an affine regressor adds P_(p-1, i) (and u_(p-1) to s, Theta_(i, p-1)
        // to the prediction) without a product, in the order of the full sums.
        let Ps = &self.P.as_slice()[..p * p];
        let u = &mut self.u.as_mut_slice()[..p];
        for (i, ui) in u.iter_mut().enumerate() {
            let c = &Ps[i * p..(i + 1) * p];
            *ui = if affine { dot(&c[..h], phi) + c[h] } else { dot(c, phi) };
        }
        let s = if affine { dot(phi, &u[..h]) + u[h] } else { dot(phi, u) };
        let gamma: T = nalgebra::convert(self.config.forgetting);
        let denom = match self.config.form {
            RlsForm::BodurSezer => T::one() + s,
            RlsForm::ExponentiallyWeighted | RlsForm::PrintedNoForgetting => gamma + s,
        };
        if !(denom > T::zero()) || !denom.is_finite() {
            self.err.fill(T::zero());
            step.rejected = true;
            return step;
        }
        let alpha = T::one() / denom;
        // The matrices as their column-major slices: Theta_(i, j) = th[i + j q], P_(i, j) = P[i + j p].
        let th = &mut self.theta.as_mut_slice()[..q * p];
        let err = &mut self.err.as_mut_slice()[..q];
        // e = y - Theta phi: for each row the same subtractions in the same order as a row-by-row
        // sum, taken column by column (contiguous).
        err.copy_from_slice(y);
        for (j, &ph) in phi.iter().enumerate() {
            let col = &th[j * q..(j + 1) * q];
            for (e, &t) in err.iter_mut().zip(col) {
                *e -= t * ph;
            }
        }
        if affine {
            for (e, &t) in err.iter_mut().zip(&th[h * q..(h + 1) * q]) {
                *e -= t;
            }
        }
        // The dead zone (off: `d0^2 = 0`, and a squared norm is never below zero).
        if self.dead_zone_sq > T::zero() && dot(err, err) <= self.dead_zone_sq {
            step.in_dead_zone = true;
            return step;
        }
        // w = alpha u, shared by both updates: Theta += e w^T (alpha phi^T P = w^T).
        let (u, w) = (&self.u.as_slice()[..p], &mut self.w.as_mut_slice()[..p]);
        for (wj, &uj) in w.iter_mut().zip(u) {
            *wj = alpha * uj;
        }
        for (j, &wj) in w.iter().enumerate() {
            for (t, &e) in th[j * q..(j + 1) * q].iter_mut().zip(err.iter()) {
                *t += e * wj;
            }
        }
        // P = (P - w u^T) / gamma, the upper triangle (contiguous in each column) then mirrored:
        // exactly symmetric. Without forgetting (gamma = 1, or the printed form) the
        // multiplication by 1 / gamma is skipped.
        let inv_gamma = match self.config.form {
            RlsForm::PrintedNoForgetting => None,
            _ if self.config.forgetting == 1.0 => None,
            _ => Some(T::one() / gamma),
        };
        let P = &mut self.P.as_mut_slice()[..p * p];
        for (j, &uj) in u.iter().enumerate() {
            let col = &mut P[j * p..j * p + j + 1];
            match inv_gamma {
                Some(g) => {
                    for (v, &wi) in col.iter_mut().zip(w.iter()) {
                        *v = (*v - wi * uj) * g;
                    }
                }
                None => {
                    for (v, &wi) in col.iter_mut().zip(w.iter()) {
                        *v -= wi * uj;
                    }
                }
            }
        }
        for j in 0..p {
            for i in 0..j {
                P[j + i * p] = P[i + j * p];
            }
        }
        self.updates += 1;
        let reset = match self.config.reset {
            ResetRule::Never => false,
            ResetRule::DiagonalAbove(b) => {
                let b: T = nalgebra::convert(b);
                (0..p).any(|i| P[i * (p + 1)] > b || !P[i * (p + 1)].is_finite())
            }
            ResetRule::TraceAbove(b) => {
                let b: T = nalgebra::convert(b);
                let tr = trace(P, p);
                tr > b || !tr.is_finite()
            }
        };
        if reset {
            self.reset_covariance();
            self.resets += 1;
            step.reset = true;
        } else if let Some(c) = self.max_trace {
            let P = &mut self.P.as_mut_slice()[..p * p];
            let tr = trace(P, p);
            if tr > c {
                let scale = c / tr;
                for v in P.iter_mut() {
                    *v *= scale;
                }
                step.trace_scaled = true;
            }
        }
        step.projected = self.project();
        step
    }
}

/// The trace of the `p x p` matrix `P` held column-major in a slice.
#[inline(always)]
fn trace<T: RealField + Copy>(P: &[T], p: usize) -> T {
    (0..p).fold(T::zero(), |t, i| t + P[i * (p + 1)])
}

/// `a . b` written out (the first product starts the sum: no addition of zero); zero when empty.
#[inline(always)]
fn dot<T: RealField + Copy>(a: &[T], b: &[T]) -> T {
    match (a.split_first(), b.split_first()) {
        (Some((a0, ar)), Some((b0, br))) => ar.iter().zip(br).fold(*a0 * *b0, |acc, (x, y)| acc + *x * *y),
        _ => T::zero(),
    }
}

/// Non-recursive least squares over the columns of `Phi` (`p x N`) and `Y` (`q x N`):
/// `Theta = Y Phi^T (Phi Phi^T + lambda I)^-1`. With `N = p` well-posed samples and `lambda = 0` this is
/// the paper's `(n+m+1)`-step initialisation. Returns `None` when `Phi Phi^T + lambda I` is singular.
pub fn batch_least_squares<T: RealField + Copy>(Phi: &DMatrix<T>, Y: &DMatrix<T>, lambda: T) -> Option<DMatrix<T>> {
    let p = Phi.nrows();
    let mut G = Phi * Phi.transpose();
    for i in 0..p {
        G[(i, i)] += lambda;
    }
    let inv = G.try_inverse()?;
    Some(Y * Phi.transpose() * inv)
}

/// Fu et al.'s autoregressive regressor (5.8-12) for one joint:
/// `psi(k-1) = [1, y(k-1), ..., y(k-n), u(k-1), ..., u(k-n)]`, so that (5.8-9) reads
/// `y(k) = alpha^T psi(k-1)` with `alpha = (a^0, a^1..a^n, b^1..b^n)`.
#[derive(Clone, Debug)]
pub struct ArRegressor<T: RealField + Copy> {
    order: usize,
    y: DVector<T>,
    u: DVector<T>,
}

impl<T: RealField + Copy> ArRegressor<T> {
    /// A regressor of order `n` (dimension `2n + 1`), with zero history.
    pub fn new(order: usize) -> ArRegressor<T> {
        ArRegressor { order, y: DVector::zeros(order), u: DVector::zeros(order) }
    }
    /// Dimension `2n + 1`.
    pub fn dim(&self) -> usize {
        2 * self.order + 1
    }
    /// Shifts in the newest output and input sample (they become `y(k-1)`, `u(k-1)`).
    pub fn push(&mut self, y: T, u: T) {
        for i in (1..self.order).rev() {
            self.y[i] = self.y[i - 1];
            self.u[i] = self.u[i - 1];
        }
        if self.order > 0 {
            self.y[0] = y;
            self.u[0] = u;
        }
    }
    /// Writes `psi(k-1)` into `out` (length [`ArRegressor::dim`]).
    pub fn regressor(&self, out: &mut DVector<T>) {
        out[0] = T::one();
        for i in 0..self.order {
            out[1 + i] = self.y[i];
            out[1 + self.order + i] = self.u[i];
        }
    }
}

#[cfg(test)]
mod rls_tests;

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded stream in (-1, 1).
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut s = flexarm_numeric::rng::Lcg64::from_state(seed);
        move || s.unit() * 2.0 - 1.0
    }

    /// `update_affine(phi)` is `update([phi; 1])` bit for bit: every form, with forgetting, resets
    /// and a rejected sample along the way.
    #[test]
    fn affine_update_equals_the_update_with_a_constant_one() {
        let forms = [RlsForm::BodurSezer, RlsForm::ExponentiallyWeighted, RlsForm::PrintedNoForgetting];
        let mut resets = 0;
        for (f, form) in forms.into_iter().enumerate() {
            for &(q, p, gamma) in &[(1usize, 2usize, 1.0), (3, 4, 0.8), (4, 7, 0.95)] {
                let config = RlsConfig { forgetting: gamma, p0: 20.0, reset: ResetRule::DiagonalAbove(50.0), form };
                let (mut full, mut affine) = (Rls::<f64>::new(q, p, config), Rls::<f64>::new(q, p, config));
                let mut next = stream(17 + f as u64 * 101 + p as u64);
                for k in 0..200 {
                    // Steps 100..160 excite nothing: P grows by 1/gamma a step until it is reset.
                    let scale = if (100..160).contains(&k) { 1e-6 } else { 1.0 };
                    let head = DVector::from_fn(p - 1, |_, _| next() * scale);
                    let mut y = DVector::from_fn(q, |_, _| next());
                    if k == 77 {
                        y[0] = f64::NAN;
                    }
                    let with_one = DVector::from_fn(p, |i, _| if i + 1 < p { head[i] } else { 1.0 });
                    let (a, b) = (full.update(&with_one, &y), affine.update_affine(&head, &y));
                    assert_eq!(a, b, "step {k}");
                    assert_eq!(full.theta(), affine.theta(), "{form:?} ({q}, {p}) step {k}");
                    assert_eq!(full.covariance(), affine.covariance(), "{form:?} ({q}, {p}) step {k}");
                }
                assert_eq!(full.updates(), 199, "one rejected sample");
                resets += full.resets();
            }
        }
        assert!(resets > 0, "no covariance reset exercised");
    }
}

#[cfg(test)]
mod robust_tests;

#[cfg(test)]
mod kalman_tests;
