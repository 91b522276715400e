//! The discrete Kalman filter (Kalman 1960; in the form of Anderson & Moore, *Optimal Filtering*,
//! 1979, ch. 3) for `s_(k+1) = F s_k + w_k`, `z_k = H s_k + v_k`, `w ~ N(0, Q)`, `v ~ N(0, R)`,
//! and the steady covariance of its Riccati equation, solved independently of the filter by the
//! structured doubling algorithm ([`dare_filter`]).
//!
//! The filter keeps the estimate `s` and its covariance `P`. [`Kalman::predict`] propagates `P`
//! (`P <- F P F^T + Q`); the state is propagated by the caller (by `F`, [`Kalman::propagate`], or by
//! a nonlinear model in an extended filter). Measurements are processed one scalar at a time
//! ([`Kalman::update_scalar`]), which for a diagonal `R` is the batch update exactly (Bierman 1977,
//! §V.2) and needs neither a matrix inverse nor a buffer whose size depends on which channels
//! delivered a sample. After [`Kalman::new`] nothing allocates.
//!
//! This crate knows nothing about robots: the arm's observer (the model, its Jacobians, the sensor
//! channels) is `flexarm_sim::observer`.

use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector, RealField};

/// The estimate `s` and covariance `P` of a discrete Kalman filter, with its work buffers.
#[derive(Clone, Debug)]
pub struct Kalman<T: RealField + Copy> {
    s: DVector<T>,
    P: DMatrix<T>,
    /// `F P`, then `F P F^T`.
    FP: DMatrix<T>,
    FPFt: DMatrix<T>,
    /// `P h` of a scalar update, and the gain `K = P h / (h^T P h + r)`.
    ph: DVector<T>,
    K: DVector<T>,
}

/// What one scalar update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarUpdate<T> {
    /// The innovation's variance `h^T P h + r` before the update.
    pub variance: T,
    /// The innovation normalised by its standard deviation, `e / sqrt(variance)`: N(0, 1) and white
    /// when the filter's model is right.
    pub normalised: T,
}

impl<T: RealField + Copy> Kalman<T> {
    /// A filter at the estimate `s0` with covariance `P0` (square, of `s0`'s size).
    pub fn new(s0: DVector<T>, P0: DMatrix<T>) -> Kalman<T> {
        let n = s0.len();
        assert!(P0.nrows() == n && P0.ncols() == n, "P0 must be {n} x {n}");
        Kalman {
            s: s0,
            P: P0,
            FP: DMatrix::zeros(n, n),
            FPFt: DMatrix::zeros(n, n),
            ph: DVector::zeros(n),
            K: DVector::zeros(n),
        }
    }

    /// The estimate.
    pub fn state(&self) -> &DVector<T> {
        &self.s
    }
    /// The estimate, to be propagated by the caller's model.
    pub fn state_mut(&mut self) -> &mut DVector<T> {
        &mut self.s
    }
    /// The covariance of the estimate.
    pub fn covariance(&self) -> &DMatrix<T> {
        &self.P
    }
    /// Restarts at `s0`, `P0` (same sizes).
    pub fn restart(&mut self, s0: &DVector<T>, P0: &DMatrix<T>) {
        self.s.copy_from(s0);
        self.P.copy_from(P0);
    }

    /// The time update of the covariance, `P <- F P F^T + Q` (the state is the caller's), kept
    /// exactly symmetric. Allocation-free.
    pub fn predict(&mut self, F: &DMatrix<T>, Q: &DMatrix<T>) {
        let n = self.s.len();
        // Written out: nalgebra's gemm on dynamic matrices packs through an allocated buffer.
        for i in 0..n {
            for j in 0..n {
                let mut acc = T::zero();
                for l in 0..n {
                    acc += F[(i, l)] * self.P[(l, j)];
                }
                self.FP[(i, j)] = acc;
            }
        }
        // F P F^T: entry (i, j) is row i of F P dotted with row j of F; the upper triangle, mirrored.
        for j in 0..n {
            for i in 0..=j {
                let mut acc = T::zero();
                for l in 0..n {
                    acc += self.FP[(i, l)] * F[(j, l)];
                }
                let v = acc + (Q[(i, j)] + Q[(j, i)]) * nalgebra::convert::<f64, T>(0.5);
                self.FPFt[(i, j)] = v;
                self.FPFt[(j, i)] = v;
            }
        }
        core::mem::swap(&mut self.P, &mut self.FPFt);
    }

    /// `s <- F s`, through a buffer (allocation-free): the state time update of a linear model
    /// without input (add `G u` through [`Kalman::state_mut`]).
    pub fn propagate(&mut self, F: &DMatrix<T>) {
        for i in 0..self.s.len() {
            let mut acc = T::zero();
            for (l, sl) in self.s.iter().enumerate() {
                acc += F[(i, l)] * *sl;
            }
            self.ph[i] = acc;
        }
        self.s.copy_from(&self.ph);
    }

    /// The measurement update by one scalar channel `z = h^T s + v`, `v ~ N(0, r)`, with the
    /// innovation `e = z - h^T s` (the caller forms it: an extended filter uses its nonlinear
    /// prediction). `s <- s + K e`, `P <- P - K (P h)^T` with `K = P h / (h^T P h + r)`, kept exactly
    /// symmetric. None (and nothing changed) for non-finite data or a variance that is not positive.
    pub fn update_scalar(&mut self, h: &[T], r: T, e: T) -> Option<ScalarUpdate<T>> {
        let n = self.s.len();
        assert_eq!(h.len(), n, "h must have {n} entries");
        if !(e.is_finite() && r.is_finite() && r >= T::zero() && h.iter().all(|v| v.is_finite())) {
            return None;
        }
        for i in 0..n {
            let mut acc = T::zero();
            for (l, hl) in h.iter().enumerate() {
                acc += self.P[(i, l)] * *hl;
            }
            self.ph[i] = acc;
        }
        let mut variance = r;
        for (hi, phi) in h.iter().zip(self.ph.iter()) {
            variance += *hi * *phi;
        }
        if !(variance > T::zero() && variance.is_finite()) {
            return None;
        }
        for i in 0..n {
            self.K[i] = self.ph[i] / variance;
            self.s[i] += self.K[i] * e;
        }
        for j in 0..n {
            for i in 0..=j {
                // K_i ph_j = ph_i ph_j / variance: the same number for (i, j) and (j, i).
                let v = self.P[(i, j)] - self.ph[i] * self.ph[j] / variance;
                self.P[(i, j)] = v;
                self.P[(j, i)] = v;
            }
        }
        Some(ScalarUpdate { variance, normalised: e / variance.sqrt() })
    }

    /// The gain of the last [`Kalman::update_scalar`].
    pub fn last_gain(&self) -> &DVector<T> {
        &self.K
    }
}

/// The steady a-priori covariance `P` of the filter's Riccati equation
/// `P = F P F^T - F P H^T (H P H^T + R)^-1 H P F^T + Q`, by the structured doubling algorithm
/// (Chu, Fan & Lin 2005, for the dual control-form equation `X = A^T X (I + G X)^-1 A + Q` with
/// `A = F^T`, `G = H^T R^-1 H`), independent of the filter's own recursion. Converges
/// quadratically; None when `R` is singular or the iteration does not converge within
/// `max_iter` doublings (an unobservable unstable mode). Allocates: a design-time solver.
pub fn dare_filter(
    F: &DMatrix<f64>,
    H: &DMatrix<f64>,
    Q: &DMatrix<f64>,
    R: &DMatrix<f64>,
    max_iter: usize,
) -> Option<DMatrix<f64>> {
    let n = F.nrows();
    let Rinv = R.clone().try_inverse()?;
    let mut A = F.transpose();
    let mut G = H.transpose() * Rinv * H;
    let mut X = Q.clone();
    let I = DMatrix::<f64>::identity(n, n);
    for _ in 0..max_iter {
        let W = (&I + &G * &X).try_inverse()?;
        let A_next = &A * &W * &A;
        let G_next = &G + &A * &W * &G * A.transpose();
        let X_next = &X + A.transpose() * &X * &W * &A;
        let change = (&X_next - &X).norm();
        let scale = X_next.norm().max(1e-300);
        A = A_next;
        G = (&G_next + G_next.transpose()) * 0.5;
        X = (&X_next + X_next.transpose()) * 0.5;
        if !X.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change <= 1e-15 * scale {
            return Some(X);
        }
    }
    None
}

/// The steady gain `K = P H^T (H P H^T + R)^-1` of the filter's update for the steady a-priori
/// covariance `P` ([`dare_filter`]).
pub fn steady_gain(P: &DMatrix<f64>, H: &DMatrix<f64>, R: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let S = H * P * H.transpose() + R;
    Some(P * H.transpose() * S.try_inverse()?)
}

/// The sample autocorrelation of a scalar sequence at lags `1..=max_lag`, each normalised by the
/// lag-0 value: for a white sequence of length `N` each lies within `+-1.96 / sqrt(N)` with
/// probability 0.95 (Box & Jenkins; the whiteness test of Mehra 1970 on a filter's innovations).
pub fn autocorrelation(e: &[f64], max_lag: usize) -> Vec<f64> {
    let n = e.len();
    let mean = e.iter().sum::<f64>() / n.max(1) as f64;
    let c0: f64 = e.iter().map(|v| (v - mean) * (v - mean)).sum();
    (1..=max_lag)
        .map(|lag| {
            let c: f64 = (lag..n).map(|k| (e[k] - mean) * (e[k - lag] - mean)).sum();
            c / c0
        })
        .collect()
}
