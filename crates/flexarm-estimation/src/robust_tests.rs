//! The robust modifications ([`Robust`], [`Rls::set_bounds`]) against cases with known answers.
#![allow(non_snake_case)]

use crate::{ResetRule, Rls, RlsConfig, RlsForm, Robust, batch_least_squares};
use nalgebra::{DMatrix, DVector};

/// A seeded stream in [-1, 1) (`flexarm_numeric::rng::Lcg64`).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut s = flexarm_numeric::rng::Lcg64::new(seed);
    move || s.unit() * 2.0 - 1.0
}

fn forgetting(gamma: f64) -> RlsConfig {
    RlsConfig { forgetting: gamma, p0: 100.0, reset: ResetRule::Never, form: RlsForm::ExponentiallyWeighted }
}

/// Off, the robust options change nothing, bit for bit: a zero dead zone, no trace bound, and a box
/// that contains every estimate.
#[test]
fn robust_options_off_change_nothing() {
    let config = RlsConfig::bodur_sezer_1993();
    let (mut plain, mut off) = (Rls::<f64>::new(2, 4, config), Rls::<f64>::new(2, 4, config));
    off.set_robust(Robust::default());
    off.set_bounds(&DMatrix::from_element(2, 4, -1e300), &DMatrix::from_element(2, 4, 1e300));
    let mut next = stream(3);
    for k in 0..300 {
        // Steps 100..160 excite nothing: P grows by 1/gamma a step until it is reset.
        let scale = if (100..160).contains(&k) { 1e-6 } else { 1.0 };
        let phi = DVector::from_fn(3, |_, _| next() * scale);
        let y = DVector::from_fn(2, |_, _| next());
        let (a, b) = (plain.update_affine(&phi, &y), off.update_affine(&phi, &y));
        assert_eq!(a, b);
        assert_eq!(plain.theta(), off.theta());
        assert_eq!(plain.covariance(), off.covariance());
    }
    assert!(plain.resets() > 0, "the reset path was exercised");
}

/// Dead zone: with the estimate at the truth and noise bounded by `d0`, no update ever runs
/// (Theta and P stay exactly as they are); from a wrong estimate with noise-free data the estimate
/// moves until the prediction error is inside the zone, and no further (Egardt's result: the
/// error ends at most `d0` on the data).
#[test]
fn the_dead_zone_ignores_bounded_noise_and_stops_at_its_width() {
    let th = DMatrix::from_row_slice(2, 3, &[1.0, -0.5, 0.2, 0.3, 2.0, -1.0]);
    let d0 = 0.05;
    let robust = Robust { dead_zone: d0, max_trace: None };
    // (a) At the truth, noise of norm < d0: nothing moves.
    let mut at_truth = Rls::<f64>::with_prior(th.clone(), forgetting(0.9));
    at_truth.set_robust(robust);
    let P0 = at_truth.covariance().clone();
    let mut next = stream(5);
    for _ in 0..500 {
        let phi = DVector::from_fn(3, |_, _| next());
        let noise = DVector::from_fn(2, |_, _| next() * d0 / 2.0); // norm < d0 / sqrt(2)
        let step = at_truth.update(&phi, &(&th * &phi + noise));
        assert!(step.in_dead_zone && !step.rejected);
    }
    assert_eq!(at_truth.theta(), &th);
    assert_eq!(at_truth.covariance(), &P0, "no 1/gamma growth while nothing is learnt");
    // The same data without the dead zone moves the estimate (the test can fail).
    let mut without = Rls::<f64>::with_prior(th.clone(), forgetting(0.9));
    let mut next = stream(5);
    for _ in 0..500 {
        let phi = DVector::from_fn(3, |_, _| next());
        let noise = DVector::from_fn(2, |_, _| next() * d0 / 2.0);
        without.update(&phi, &(&th * &phi + noise));
    }
    assert!((without.theta() - &th).abs().max() > 1e-3);
    // (b) From zero, exact data: learns, and the last updates' errors are above d0 only when it moved.
    let mut learner = Rls::<f64>::new(2, 3, forgetting(1.0));
    learner.set_robust(robust);
    let mut next = stream(9);
    let (mut moved, mut skipped) = (0, 0);
    for _ in 0..400 {
        let phi = DVector::from_fn(3, |_, _| next());
        let before = learner.theta().clone();
        let e = (&th * &phi - &before * &phi).norm();
        let step = learner.update(&phi, &(&th * &phi));
        assert_eq!(step.in_dead_zone, e <= d0, "the zone is decided on |y - Theta phi| = {e}");
        if step.in_dead_zone {
            skipped += 1;
            assert_eq!(learner.theta(), &before);
        } else {
            moved += 1;
        }
    }
    assert!(moved > 0 && skipped > 0, "moved {moved}, skipped {skipped}");
    // Converged to within the zone: on fresh data the prediction error stays at about d0 or below.
    let mut next = stream(77);
    for _ in 0..100 {
        let phi = DVector::from_fn(3, |_, _| next());
        let e = (&th * &phi - learner.theta() * &phi).norm();
        assert!(e < 3.0 * d0, "prediction error {e} after learning, zone {d0}");
    }
}

/// Bounded covariance: with forgetting and data that excite one direction only, `P` grows by
/// `1/gamma` a step in the others without bound; with the trace bound its trace never exceeds `c`,
/// and with a bound above every trace reached the numbers are those of the plain update.
#[test]
fn the_trace_bound_holds_and_is_inactive_below_it() {
    let c = 500.0;
    let mut bounded = Rls::<f64>::new(1, 3, forgetting(0.9));
    bounded.set_robust(Robust { dead_zone: 0.0, max_trace: Some(c) });
    let mut free = Rls::<f64>::new(1, 3, forgetting(0.9));
    let mut next = stream(11);
    let mut scaled = 0;
    for _ in 0..200 {
        let phi = DVector::from_column_slice(&[next(), 0.0, 0.0]);
        let y = DVector::from_element(1, 2.0 * phi[0]);
        scaled += bounded.update(&phi, &y).trace_scaled as usize;
        free.update(&phi, &y);
        assert!(bounded.covariance().trace() <= c * (1.0 + 1e-12), "trace {}", bounded.covariance().trace());
    }
    assert!(free.covariance().trace() > 1e6, "without the bound P winds up: {}", free.covariance().trace());
    assert!(scaled > 0);
    // The bound keeps P symmetric and positive definite.
    let P = bounded.covariance();
    assert_eq!(P, &P.transpose());
    assert!(P.clone().cholesky().is_some());
    // The excited entry is still learnt, more slowly than without the bound (the unexcited
    // directions take most of the trace, so the excited one's gain shrinks: the rule's price).
    let (b_err, f_err) = ((bounded.theta()[(0, 0)] - 2.0).abs(), (free.theta()[(0, 0)] - 2.0).abs());
    assert!(b_err < 1e-3 && f_err < b_err, "bounded {b_err:e}, free {f_err:e}");
    // A bound never reached: bit for bit the plain update.
    let (mut a, mut b) = (Rls::<f64>::new(2, 3, forgetting(0.95)), Rls::<f64>::new(2, 3, forgetting(0.95)));
    b.set_robust(Robust { dead_zone: 0.0, max_trace: Some(1e12) });
    let mut next = stream(13);
    for _ in 0..100 {
        let phi = DVector::from_fn(3, |_, _| next());
        let y = DVector::from_fn(2, |_, _| next());
        a.update(&phi, &y);
        b.update(&phi, &y);
    }
    assert_eq!(a.theta(), b.theta());
    assert_eq!(a.covariance(), b.covariance());
}

/// Projection onto a box: every estimate stays in the box; with orthogonal regressors (one entry
/// excited at a time, so the least-squares problem separates by entry) and no forgetting, the
/// projected estimate ends at the least-squares solution clipped into the box, the known answer
/// of a separable problem.
#[test]
fn projection_keeps_the_estimate_in_the_box_and_ends_at_the_clipped_solution() {
    let truth = DMatrix::from_row_slice(1, 3, &[0.5, 3.0, -2.0]);
    let (lo, hi) =
        (DMatrix::from_row_slice(1, 3, &[-1.0, -1.0, -1.0]), DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 1.0]));
    let mut rls = Rls::<f64>::new(1, 3, RlsConfig::plain(1e6));
    rls.set_bounds(&lo, &hi);
    let mut projected = 0;
    let mut next = stream(21);
    for k in 0..600 {
        let mut phi = DVector::zeros(3);
        phi[k % 3] = 1.0 + 0.5 * next();
        let step = rls.update(&phi, &(&truth * &phi));
        projected += step.projected as usize;
        for (j, &v) in rls.theta().iter().enumerate() {
            assert!(v >= lo[j] && v <= hi[j], "entry {j} = {v} outside the box at step {k}");
        }
    }
    assert!(projected > 0);
    let want = [0.5, 1.0, -1.0];
    for (j, w) in want.iter().enumerate() {
        assert!((rls.theta()[j] - w).abs() < 1e-5, "entry {j}: {} against {w}", rls.theta()[j]);
    }
    // Setting the box projects the current estimate at once.
    rls.set_bounds(&DMatrix::from_element(1, 3, 0.0), &DMatrix::from_element(1, 3, 0.25));
    assert_eq!(rls.theta().as_slice(), &[0.25, 0.25, 0.0]);
}

/// The estimate of a scalar regression `y = theta phi + n`, white noise of std `sigma`: RLS
/// without forgetting from a wide prior is the batch least-squares solution, whose bias is zero and
/// whose variance is `sigma^2 / sum phi^2`. Over 400 seeded repetitions the sample mean and
/// variance of the estimate match (a check of the estimator the robust options wrap, on the
/// statistic they are meant to protect).
#[test]
fn unbiased_with_the_least_squares_variance_under_white_noise() {
    let (theta, sigma, n) = (1.7, 0.3, 50);
    let phis: Vec<f64> = (0..n).map(|k| 0.5 + (k as f64 * 0.37).sin()).collect();
    let sum_sq: f64 = phis.iter().map(|p| p * p).sum();
    let reps = 400;
    let mut estimates = Vec::with_capacity(reps);
    for r in 0..reps {
        let mut next = stream(1000 + r as u64);
        let mut rls = Rls::<f64>::new(1, 1, RlsConfig::plain(1e9));
        let mut Phi = DMatrix::zeros(1, n);
        let mut Y = DMatrix::zeros(1, n);
        for (k, &p) in phis.iter().enumerate() {
            // A sum of 12 uniforms minus 6 (Irwin-Hall), scaled to std sigma.
            let g: f64 = (0..12).map(|_| (next() + 1.0) / 2.0).sum::<f64>() - 6.0;
            let y = theta * p + sigma * g;
            rls.update(&DVector::from_element(1, p), &DVector::from_element(1, y));
            Phi[(0, k)] = p;
            Y[(0, k)] = y;
        }
        let batch = batch_least_squares(&Phi, &Y, 0.0).unwrap()[(0, 0)];
        assert!((rls.theta()[(0, 0)] - batch).abs() < 1e-6, "recursive {} batch {batch}", rls.theta()[(0, 0)]);
        estimates.push(batch);
    }
    let mean = estimates.iter().sum::<f64>() / reps as f64;
    let var = estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (reps - 1) as f64;
    let want_var = sigma * sigma / sum_sq;
    // Standard error of the mean: sqrt(want_var / reps); of the variance: want_var sqrt(2 / reps).
    assert!((mean - theta).abs() < 4.0 * (want_var / reps as f64).sqrt(), "bias {}", mean - theta);
    assert!((var / want_var - 1.0).abs() < 4.0 * (2.0 / reps as f64).sqrt(), "variance {var} against {want_var}");
}
