//! The estimator's own tests (moved from the integration crate so that `cargo mutants -p
//! flexarm-estimation` runs them without building the robot crates): exact recovery, tracking with
//! forgetting, resets and rejection, symmetry of P, recursive = batch, the AR regressor of Fu 5.8,
//! the operation count, the batch start, batch exponentially weighted least squares, one step by hand.
#![allow(non_snake_case)]

use crate::{ArRegressor, ResetRule, Rls, RlsConfig, RlsForm, batch_least_squares};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn dv(v: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(v)
}

/// A seeded vector in (-range, range) (splitmix64), the same stream as the integration crate's.
fn pseudo_random(seed: u64, len: usize, range: f64) -> DVector<f64> {
    let mut s = flexarm_numeric::rng::SplitMix64::new(seed);
    DVector::from_fn(len, |_, _| s.signed() * range)
}

fn theta_true() -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 4, &[1.0, -2.0, 0.5, 3.0, 0.2, 0.7, -1.1, -0.4, 2.5, 0.0, 0.3, 1.5])
}

#[test]
fn recovers_a_constant_theta_to_machine_precision() {
    let th = theta_true();
    let mut rls = Rls::<f64>::new(3, 4, RlsConfig::plain(1e8));
    for k in 0..200 {
        let phi = pseudo_random(k, 4, 1.0);
        rls.update(&phi, &(&th * &phi));
    }
    let err = (rls.theta() - &th).abs().max();
    // P_0 = 1e8 I acts as a ridge of 1e-8 on ~200 samples of unit size: bias ~1e-10 relative.
    assert!(err < 1e-9, "error {err:e}");
    // And with a wrong model (y = Theta phi + offset not in the regressor) the estimate is biased: the test can fail.
    let mut bad = Rls::<f64>::new(3, 4, RlsConfig::plain(1e8));
    for k in 0..200 {
        let phi = pseudo_random(k, 4, 1.0);
        bad.update(&phi, &(&th * &phi + DVector::from_element(3, 0.3 * (k as f64).sin().signum())));
    }
    assert!((bad.theta() - &th).abs().max() > 1e-3);
}

#[test]
fn tracks_a_slowly_varying_theta_with_forgetting() {
    let config =
        RlsConfig { forgetting: 0.95, p0: 100.0, reset: ResetRule::Never, form: RlsForm::ExponentiallyWeighted };
    let mut rls = Rls::<f64>::new(1, 2, config);
    let mut plain = Rls::<f64>::new(1, 2, RlsConfig::plain(100.0));
    let (mut worst_forget, mut worst_plain): (f64, f64) = (0.0, 0.0);
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let th = DMatrix::from_row_slice(1, 2, &[1.0 + 0.5 * (0.2 * t).sin(), -0.5 + 0.01 * t]);
        let phi = pseudo_random(k as u64, 2, 1.0);
        let y = &th * &phi;
        rls.update(&phi, &y);
        plain.update(&phi, &y);
        if k > 500 {
            worst_forget = worst_forget.max((rls.theta() - &th).abs().max());
            worst_plain = worst_plain.max((plain.theta() - &th).abs().max());
        }
    }
    // The lag of a forgetting window ~1/(1 - gamma) = 20 samples at a drift of ~1e-3 per sample: ~0.02.
    assert!(worst_forget < 0.05, "forgetting tracks within 0.05: {worst_forget}");
    assert!(worst_plain > 5.0 * worst_forget, "without forgetting it lags: {worst_plain} vs {worst_forget}");
}

#[test]
fn resets_as_configured_and_rejects_non_finite_data() {
    let mut rls = Rls::<f64>::new(1, 2, RlsConfig::bodur_sezer_1993());
    // A regressor that excites one direction only: P grows as gamma^-k along the other, 20 / 0.8^k > 50 at k = 5.
    let mut resets = Vec::new();
    for k in 0..12 {
        let s = rls.update(&dv(&[1.0, 0.0]), &dv(&[2.0]));
        if s.reset {
            resets.push(k);
            assert_eq!(rls.covariance()[(1, 1)], 20.0);
        }
    }
    assert_eq!(resets.first(), Some(&4), "first reset when 20 / 0.8^5 = 61 > 50: {resets:?}");
    assert_eq!(rls.resets(), resets.len());
    let before = rls.theta().clone();
    assert!(rls.prediction_error() > 0.0, "the last accepted update's error, before the rejections");
    let s = rls.update(&dv(&[f64::NAN, 1.0]), &dv(&[1.0]));
    assert!(s.rejected && !s.reset);
    assert_eq!(rls.prediction_error(), 0.0, "a rejected update reports no error");
    let s = rls.update(&dv(&[1.0, 1.0]), &dv(&[f64::INFINITY]));
    assert!(s.rejected);
    assert_eq!(rls.theta(), &before, "a rejected sample changes nothing");
    assert!(rls.theta().iter().all(|v| v.is_finite()));
    // Trace rule and Never rule.
    let mut tr =
        Rls::<f64>::new(1, 2, RlsConfig { reset: ResetRule::TraceAbove(45.0), ..RlsConfig::bodur_sezer_1993() });
    assert!((0..6).any(|_| tr.update(&dv(&[1.0, 0.0]), &dv(&[2.0])).reset));
    let mut never = Rls::<f64>::new(1, 2, RlsConfig { reset: ResetRule::Never, ..RlsConfig::bodur_sezer_1993() });
    assert!(!(0..30).any(|_| never.update(&dv(&[1.0, 0.0]), &dv(&[2.0])).reset));
}

#[test]
fn covariance_stays_symmetric_positive_definite() {
    let mut rls = Rls::<f64>::new(2, 5, RlsConfig { reset: ResetRule::Never, ..RlsConfig::bodur_sezer_1993() });
    for k in 0..300 {
        let phi = pseudo_random(k, 5, 1.0);
        rls.update(&phi, &pseudo_random(k + 1000, 2, 1.0));
        let P = rls.covariance();
        assert_eq!(P, &P.transpose(), "exactly symmetric");
    }
    assert!(rls.covariance().clone().cholesky().is_some());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
    /// With gamma = 1 and Theta_0 = 0, RLS from P_0 = p0 I equals batch least squares with ridge 1/p0.
    #[test]
    fn recursive_equals_batch(seed in 0u64..10_000, p in 2usize..6, q in 1usize..4, extra in 0usize..20, p0 in 0.1f64..100.0) {
        let n_samples = p + extra;
        let Phi = DMatrix::from_fn(p, n_samples, |i, j| pseudo_random(seed + j as u64, p, 1.0)[i] + if i == j % p { 1.0 } else { 0.0 });
        let Y = DMatrix::from_fn(q, n_samples, |i, j| pseudo_random(seed + 5000 + j as u64, q, 2.0)[i]);
        let mut rls = Rls::<f64>::new(q, p, RlsConfig::plain(p0));
        for j in 0..n_samples {
            rls.update(&Phi.column(j).into_owned(), &Y.column(j).into_owned());
        }
        let batch = batch_least_squares(&Phi, &Y, 1.0 / p0).unwrap();
        let d = (rls.theta() - &batch).abs().max();
        prop_assert!(d < 1e-8 * (1.0 + batch.abs().max()), "recursive vs batch differ by {d:e}");
    }
}

#[test]
fn ar_regressor_is_fus_5_8_12() {
    let mut ar = ArRegressor::<f64>::new(2);
    ar.push(1.0, 10.0);
    ar.push(2.0, 20.0);
    ar.push(3.0, 30.0);
    let mut psi = DVector::zeros(ar.dim());
    ar.regressor(&mut psi);
    assert_eq!(psi.as_slice(), &[1.0, 3.0, 2.0, 30.0, 20.0]);
    // An AR(2) process is identified by the same RLS engine.
    let alpha = dv(&[0.1, 1.2, -0.5, 0.3, 0.05]);
    let mut ar = ArRegressor::<f64>::new(2);
    let mut rls = Rls::<f64>::new(1, 5, RlsConfig::plain(1e6));
    let mut y = 0.0;
    for k in 0..300 {
        let u = pseudo_random(k, 1, 1.0)[0];
        ar.regressor(&mut psi);
        let y_new = alpha.dot(&psi);
        rls.update(&psi, &dv(&[y_new]));
        ar.push(y_new, u);
        y = y_new;
    }
    assert!(y.is_finite());
    assert!((rls.theta().row(0).transpose() - &alpha).abs().max() < 1e-6);
}

/// The per-update cost is O(p^2 + qp): counted with the counting scalar, not timed.
#[test]
fn rls_update_cost_is_quadratic() {
    use flexarm_opcount::{Counted, measure};
    let count = |p: usize| {
        let q = p - 1;
        let mut rls = Rls::<Counted>::new(q, p, RlsConfig::bodur_sezer_1993());
        let phi = DVector::from_fn(p, |i, _| Counted(0.1 * i as f64 + 0.3));
        let y = DVector::from_fn(q, |i, _| Counted(0.2 * i as f64));
        rls.update(&phi, &y);
        let (ops, _) = measure(|| rls.update(&phi, &y));
        (ops.add + ops.mul_div()) as f64
    };
    let c: Vec<f64> = [4usize, 8, 16, 32].iter().map(|&p| count(p)).collect();
    for w in c.windows(2) {
        let r = w[1] / w[0];
        // Doubling p (and q = p - 1) multiplies a quadratic cost by about 4 (lower-order terms make it a bit less).
        assert!((3.0..4.5).contains(&r), "cost ratio {r} for doubled p: {c:?}");
    }
    // And an update of the paper's (n, m) = (2, 1) regression (p = 4, q = 3) costs a few hundred operations.
    assert!(c[0] < 400.0, "{c:?}");
}

/// The (n+m+1)-step non-recursive initialisation: with exactly p = n+m+1 exciting samples it gives
/// the exact Theta of noise-free data, and refuses samples that do not excite every direction.
#[test]
fn batch_initialisation_from_p_samples() {
    let th = theta_true();
    let Phi = DMatrix::from_fn(4, 4, |i, j| pseudo_random(j as u64 + 11, 4, 1.0)[i] + if i == j { 2.0 } else { 0.0 });
    let Y = &th * &Phi;
    let rls = Rls::<f64>::from_batch(&Phi, &Y, RlsConfig::bodur_sezer_1993()).unwrap();
    assert!((rls.theta() - &th).abs().max() < 1e-12);
    assert_eq!(rls.covariance()[(0, 0)], 20.0);
    let mut degenerate = Phi.clone();
    degenerate.set_row(3, &Phi.row(2));
    assert!(Rls::<f64>::from_batch(&degenerate, &(&th * &degenerate), RlsConfig::bodur_sezer_1993()).is_none());
}

/// RLS at gamma < 1 against the batch exponentially weighted least squares it is, in both forms.
/// With information `S_N = sum_l gamma^(N-l) phi_l phi_l^T + w P_0^-1` and `b_N = sum_l gamma^(N-l) y_l phi_l^T`,
/// `Theta_N = b_N S_N^-1`: Goodwin & Sin's form (Fu 5.8-14) has prior weight `w = gamma^N` and
/// `P_N = S_N^-1`; the paper's (4.6), `alpha = 1/(1 + phi^T P phi)` with `P` divided by gamma, is the
/// same estimate with `w = gamma^(N-1)` and `P_N = (gamma S_N)^-1`. A misplaced forgetting factor or
/// normalisation fails one of the four comparisons.
#[test]
fn forgetting_rls_is_exponentially_weighted_least_squares() {
    let (p, q, N, gamma, p0) = (3usize, 2usize, 40usize, 0.9f64, 5.0f64);
    let Phi = DMatrix::from_fn(p, N, |i, j| pseudo_random(j as u64, p, 1.0)[i] + if i == j % p { 0.5 } else { 0.0 });
    let Y = DMatrix::from_fn(q, N, |i, j| pseudo_random(900 + j as u64, q, 2.0)[i]);
    for (form, prior_power, p_scale) in
        [(RlsForm::ExponentiallyWeighted, N as i32, 1.0), (RlsForm::BodurSezer, N as i32 - 1, gamma)]
    {
        let config = RlsConfig { forgetting: gamma, p0, reset: ResetRule::Never, form };
        let mut rls = Rls::<f64>::new(q, p, config);
        for j in 0..N {
            rls.update(&Phi.column(j).into_owned(), &Y.column(j).into_owned());
        }
        let mut S = DMatrix::<f64>::identity(p, p) * (gamma.powi(prior_power) / p0);
        let mut b = DMatrix::<f64>::zeros(q, p);
        for l in 0..N {
            let w = gamma.powi((N - 1 - l) as i32);
            let phi = Phi.column(l);
            S += phi * phi.transpose() * w;
            b += Y.column(l) * phi.transpose() * w;
        }
        let Sinv = S.clone().try_inverse().unwrap();
        let theta = &b * &Sinv;
        let d = (rls.theta() - &theta).amax();
        assert!(d < 1e-10 * (1.0 + theta.amax()), "{form:?}: Theta differs from batch EWLS by {d:e}");
        let P = Sinv / p_scale;
        let dP = (rls.covariance() - &P).amax();
        assert!(dP < 1e-10 * (1.0 + P.amax()), "{form:?}: P differs from batch EWLS by {dP:e}");
    }
}

/// One update by hand: P_0 = 2 I, phi = (1, 2), y = 3, Theta_0 = 0, gamma = 0.5 (u = P_0 phi = (2, 4), s = 10).
#[test]
fn one_rls_step_by_hand() {
    let phi = DVector::from_column_slice(&[1.0, 2.0]);
    let y = DVector::from_column_slice(&[3.0]);
    for (form, denom) in [(RlsForm::BodurSezer, 11.0), (RlsForm::ExponentiallyWeighted, 10.5)] {
        let mut rls = Rls::<f64>::new(1, 2, RlsConfig { forgetting: 0.5, p0: 2.0, reset: ResetRule::Never, form });
        let step = rls.update(&phi, &y);
        assert!(!step.rejected);
        assert_eq!(rls.prediction_error(), 3.0);
        let theta = [3.0 * 2.0 / denom, 3.0 * 4.0 / denom];
        let P = [[(2.0 - 4.0 / denom) / 0.5, (-8.0 / denom) / 0.5], [(-8.0 / denom) / 0.5, (2.0 - 16.0 / denom) / 0.5]];
        for c in 0..2 {
            assert!((rls.theta()[(0, c)] - theta[c]).abs() < 1e-15, "{form:?} theta");
            for r in 0..2 {
                assert!((rls.covariance()[(r, c)] - P[r][c]).abs() < 1e-14, "{form:?} P");
            }
        }
    }
}

/// The exact operation count of one update, derived by hand for `q` outputs and `p` regressors
/// (no reset rule, so the count is the update's alone): `u = P phi` p^2 mul, p(p-1) add; `s`
/// p mul, p-1 add; the denominator 1 add; alpha 1 div; `e = y - Theta phi` qp mul, qp add;
/// `w = alpha u` p mul; `Theta += e w^T` qp mul, qp add; one triangle of
/// `P - w u^T` p(p+1)/2 mul and add; and with forgetting (gamma != 1, not the printed form) one
/// reciprocal and p(p+1)/2 more mul. This pins the RLSE row of Table 2 and the skipped `1/gamma`.
/// The norm `|e|` is not part of the update: [`Rls::prediction_error`] forms it on call, q mul,
/// q-1 add and 1 sqrt, from the error the update kept.
#[test]
fn one_update_costs_the_hand_count() {
    use flexarm_opcount::{Counted, measure};
    for (q, p) in [(3usize, 4usize), (2, 5), (6, 13)] {
        for (form, gamma, forgets) in [
            (RlsForm::BodurSezer, 1.0, false),
            (RlsForm::BodurSezer, 0.8, true),
            (RlsForm::ExponentiallyWeighted, 0.8, true),
            (RlsForm::ExponentiallyWeighted, 1.0, false),
            (RlsForm::PrintedNoForgetting, 0.8, false),
        ] {
            let config = RlsConfig { forgetting: gamma, p0: 20.0, reset: ResetRule::Never, form };
            let mut rls = Rls::<Counted>::new(q, p, config);
            let phi = DVector::from_fn(p, |i, _| Counted(0.1 * i as f64 + 0.3));
            let y = DVector::from_fn(q, |i, _| Counted(0.2 * i as f64 - 0.1));
            let (ops, step) = measure(|| rls.update(&phi, &y));
            assert!(!step.rejected);
            let tri = p * (p + 1) / 2;
            let mul = p * p + 2 * p + 2 * q * p + tri + if forgets { tri } else { 0 };
            let add = p * p + 2 * q * p + tri;
            let div = 1 + usize::from(forgets);
            let got = (ops.add as usize, ops.mul as usize, ops.div as usize, ops.sqrt);
            assert_eq!(got, (add, mul, div, 0), "{form:?} gamma {gamma} at (q, p) = ({q}, {p})");
            let (ops, e) = measure(|| rls.prediction_error());
            assert_eq!((ops.add as usize, ops.mul as usize, ops.div, ops.sqrt), (q - 1, q, 0, 1), "|e| at q = {q}");
            // Theta_0 = 0: the a-priori error is y itself.
            let by_hand = y.iter().map(|v| v.0 * v.0).sum::<f64>().sqrt();
            assert!((e.0 - by_hand).abs() < 1e-15, "|e| = |y| for Theta_0 = 0");
        }
    }
}

/// The printed form (4.6) without forgetting never divides P by gamma, whatever gamma is; the
/// exponentially weighted form with the same gamma does.
#[test]
fn the_printed_form_ignores_forgetting_in_the_covariance() {
    let phi = dv(&[1.0, 2.0]);
    let y = dv(&[3.0]);
    let make = |form| Rls::<f64>::new(1, 2, RlsConfig { forgetting: 0.5, p0: 2.0, reset: ResetRule::Never, form });
    let mut printed = make(RlsForm::PrintedNoForgetting);
    let mut weighted = make(RlsForm::ExponentiallyWeighted);
    printed.update(&phi, &y);
    weighted.update(&phi, &y);
    // Both use alpha = 1 / (gamma + s) = 1 / 10.5; P_00 = 2 - 4 / 10.5 in the printed form.
    assert!((printed.covariance()[(0, 0)] - (2.0 - 4.0 / 10.5)).abs() < 1e-15);
    assert!((weighted.covariance()[(0, 0)] - (2.0 - 4.0 / 10.5) / 0.5).abs() < 1e-15);
    assert_eq!(printed.theta(), weighted.theta(), "the same gain");
}

/// A denominator that is not a finite number is refused: a regressor so large that `phi^T P phi`
/// overflows. (A denominator <= 0 needs an indefinite P, which `Rls::new` refuses.)
#[test]
fn a_non_positive_or_infinite_denominator_is_rejected() {
    let mut rls = Rls::<f64>::new(1, 2, RlsConfig::plain(1.0));
    let before = (rls.theta().clone(), rls.covariance().clone());
    let step = rls.update(&dv(&[1e200, 0.0]), &dv(&[1.0]));
    assert!(step.rejected, "s = 1e400 overflows: rejected");
    assert_eq!(rls.prediction_error(), 0.0, "a rejected update reports no error");
    assert_eq!((rls.theta().clone(), rls.covariance().clone()), before, "and nothing changed");
}

/// The reset bounds are strict, and each rule resets at the first update past its bound, not before:
/// with p0 = 25, gamma = 0.5 and a regressor along e_0, P_11 = 25 / 0.5^k.
#[test]
fn reset_bounds_are_strict_and_fire_at_the_first_crossing() {
    let cfg = |reset| RlsConfig { forgetting: 0.5, p0: 25.0, reset, form: RlsForm::BodurSezer };
    let phi = dv(&[1.0, 0.0]);
    let y = dv(&[1.0]);
    // Diagonal: P_11 = 50 after one update (= bound: no reset), 100 after two (reset).
    let mut diag = Rls::<f64>::new(1, 2, cfg(ResetRule::DiagonalAbove(50.0)));
    assert!(!diag.update(&phi, &y).reset);
    assert_eq!(diag.covariance()[(1, 1)], 50.0);
    assert!(diag.update(&phi, &y).reset);
    assert_eq!(diag.covariance()[(1, 1)], 25.0, "reset to p0");
    // Trace: P_00 = (25 - 25^2/26) / 0.5 = 25/13 after one update, so the trace is 50 + 25/13.
    let t1 = 50.0 + 50.0 / 26.0;
    let mut at = Rls::<f64>::new(1, 2, cfg(ResetRule::TraceAbove(t1)));
    assert!(!at.update(&phi, &y).reset, "trace = bound: no reset");
    assert!((at.covariance().trace() - t1).abs() == 0.0);
    assert!(at.update(&phi, &y).reset);
    let mut above = Rls::<f64>::new(1, 2, cfg(ResetRule::TraceAbove(1000.0)));
    let first = (0..10).position(|_| above.update(&phi, &y).reset);
    // P_11 = 25 * 2^k passes 1000 at k = 6 (1600); the trace is P_11 plus less than 2.
    assert_eq!(first, Some(5), "first reset at the sixth update");
    assert_eq!(above.resets(), 1);
}

/// `set_theta` replaces the estimate and leaves the covariance; the next prediction uses it.
#[test]
fn set_theta_replaces_the_estimate() {
    let mut rls = Rls::<f64>::new(2, 3, RlsConfig::bodur_sezer_1993());
    let th = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, -1.0, 0.5, 0.0]);
    let P = rls.covariance().clone();
    rls.set_theta(&th);
    assert_eq!(rls.theta(), &th);
    assert_eq!(rls.covariance(), &P);
    // y = Theta phi exactly: zero prediction error.
    let phi = dv(&[0.3, -0.2, 1.0]);
    assert!(!rls.update(&phi, &(&th * &phi)).rejected);
    assert!(rls.prediction_error() < 1e-15);
}

/// Orders other than 2: dimension 2n + 1, and order 0 is the constant regressor alone.
#[test]
fn ar_regressor_orders() {
    let mut ar = ArRegressor::<f64>::new(3);
    assert_eq!(ar.dim(), 7);
    for k in 1..=4 {
        ar.push(k as f64, -(k as f64));
    }
    let mut psi = DVector::zeros(7);
    ar.regressor(&mut psi);
    assert_eq!(psi.as_slice(), &[1.0, 4.0, 3.0, 2.0, -4.0, -3.0, -2.0]);
    let mut none = ArRegressor::<f64>::new(0);
    assert_eq!(none.dim(), 1);
    none.push(5.0, 6.0);
    let mut psi = DVector::zeros(1);
    none.regressor(&mut psi);
    assert_eq!(psi.as_slice(), &[1.0]);
}

/// The adaptive controller's affine shape (`p = q + 1`) is compiled for each `q` up to 6
/// (`flexarm_numeric::small_size`): its updates equal, bit for bit, those of the same code at
/// run-time sizes (`update_sized` with the sizes hidden from the compiler), over 40 seeded updates
/// with forgetting and the diagonal and trace reset rules, at every compiled size and one above.
#[test]
fn size_compiled_updates_equal_the_run_time_size_code_bit_for_bit() {
    use core::hint::black_box;
    for q in 1..=7usize {
        let p = q + 1;
        for reset in [ResetRule::DiagonalAbove(40.0), ResetRule::TraceAbove(20.0 * p as f64 + 10.0)] {
            let config = RlsConfig { forgetting: 0.9, p0: 20.0, reset, form: RlsForm::BodurSezer };
            let (mut fast, mut general) = (Rls::<f64>::new(q, p, config), Rls::<f64>::new(q, p, config));
            for k in 0..40u64 {
                // Weakly exciting (P grows by forgetting until the rule resets it).
                let phi = pseudo_random(100 + k, p - 1, 0.02);
                let y = pseudo_random(500 + k, q, 1.0);
                let a = fast.update_affine(&phi, &y);
                let b = general.update_sized(phi.as_slice(), true, y.as_slice(), black_box(q), black_box(p));
                assert_eq!((a.reset, a.rejected), (b.reset, b.rejected), "q = {q}, update {k}");
                let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(fast.theta()), bits(general.theta()), "Theta at q = {q}, update {k}");
                assert_eq!(bits(fast.covariance()), bits(general.covariance()), "P at q = {q}, update {k}");
                assert_eq!(fast.prediction_error().to_bits(), general.prediction_error().to_bits());
            }
            assert!(fast.resets() > 0, "the reset rule must fire in this test (q = {q}, {reset:?})");
        }
    }
}
