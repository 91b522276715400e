//! Pins the estimator (4.5)-(4.6) and the adaptive self-tuning control (§4, Fig. 7): exact recovery,
//! tracking with forgetting, resets, rejection, recursive = batch, the regression pairing on the
//! paper's arm, the closed loop, f32, and allocation-free steps.

use crate::alloc::allocations;
use crate::common::*;
use crate::sim::{load, max_err_pct};
use flexarm_control::adaptive::{Adaptive, AdaptiveConfig, Excitation, Pairing, model_theta};
use flexarm_control::{Controller, Desired, Measurement};
use flexarm_estimation::{ArRegressor, ResetRule, Rls, RlsConfig, RlsForm, batch_least_squares};
use flexarm_sim as sim;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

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
    let s = rls.update(&dv(&[f64::NAN, 1.0]), &dv(&[1.0]));
    assert!(s.rejected && !s.reset);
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

/// Open loop on the paper's arm: a joint PD holds the start pose, the §5.3 excitation is added,
/// and the regression (4.1)-(4.4) is fed with each pairing. The centred pairing recovers the model's
/// E; the literal one does not.
#[test]
fn open_loop_estimate_of_E_matches_the_model() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let (T, h) = (0.005, 0.001);
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let mut x0 = dv(&[0.0, 1.0, 0.0]);
    let mut ws = flexarm_dynamics::IkWorkspace::new(&model);
    flexarm_dynamics::inverse_kinematics(
        &model,
        &mut data,
        &mut ws,
        &dv(&[0.6, 0.1]),
        &mut x0,
        &flexarm_dynamics::IkOptions::standard(),
    )
    .unwrap();
    let ex = Excitation::bodur_sezer_1993();
    let mut errs = Vec::new();
    for pairing in [Pairing::Centred, Pairing::Literal] {
        let mut plant = sim::Plant::new(&model);
        plant.x.copy_from(&x0);
        let g0 = flexarm_dynamics::gravity(&model, &mut data, &x0).clone();
        let mut rls = Rls::<f64>::new(3, 4, RlsConfig::plain(1e3));
        let (mut X1, mut X2) = (DVector::<f64>::zeros(3), DVector::<f64>::zeros(3));
        let (mut t1, mut t2) = (DVector::<f64>::zeros(2), DVector::<f64>::zeros(2));
        for k in 0..800 {
            let p = plant.end_point().clone();
            let X = dv(&[p[0], p[1], plant.x[2]]);
            if k >= 2 {
                let y = (&X - &X1 * 2.0 + &X2) / T;
                let ks = model.stiffness()[0];
                let u: Vec<f64> = match pairing {
                    Pairing::Centred => {
                        vec![T * 0.5 * (t1[0] + t2[0]), T * 0.5 * (t1[1] + t2[1]), -T * ks * X1[2], 1.0]
                    }
                    Pairing::Literal => vec![T * t1[0], T * t1[1], -T * ks * X[2], 1.0],
                };
                rls.update(&DVector::from_vec(u), &y);
            }
            // Joint PD about the start pose (plus gravity at the start) and the excitation.
            let tau = dv(&[
                g0[0] + 300.0 * (x0[0] - plant.x[0]) - 60.0 * plant.v[0] + ex.value(0, k),
                g0[1] + 200.0 * (x0[1] - plant.x[1]) - 30.0 * plant.v[1] + ex.value(1, k),
            ]);
            plant.hold(&tau, h, 5);
            X2 = X1.clone();
            X1 = X;
            t2 = t1.clone();
            t1 = tau;
        }
        let truth = model_theta(&model, &plant.x, &plant.v, T).unwrap();
        let E_est = rls.theta().view((0, 0), (3, 3)).into_owned();
        let E_true = truth.view((0, 0), (3, 3)).into_owned();
        errs.push((&E_est - &E_true).abs().max() / E_true.abs().max());
    }
    assert!(errs[0] < 0.05, "centred pairing: relative error of E {:.3}", errs[0]);
    assert!(errs[1] > 4.0 * errs[0], "literal pairing is biased: {errs:?}");
}

#[test]
fn adaptive_closed_loop_tracks() {
    let (sc, model) = load("adaptive");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none(), "{:?}", tr.divergence);
    let (ex, ey) = (max_err_pct(&tr, 0, 0.0, 4.0, 0.2), max_err_pct(&tr, 1, 0.0, 4.0, 0.2));
    assert!(ex < 2.0 && ey < 2.0, "adaptive tracks within 2 % of the radius: {ex:.2}, {ey:.2}");
    // The literal pairing diverges on the same scenario.
    let (scl, _) = load("adaptive_literal");
    assert!(sim::run_scenario(&model, &scl).unwrap().divergence.is_some());
    // The f32 controller tracks within 0.05 % of the radius of the f64 one.
    let (scf, _) = load("adaptive_f32");
    let trf = sim::run_scenario(&model, &scf).unwrap();
    assert!(trf.divergence.is_none());
    let d = (0..tr.len())
        .map(|k| (tr.error(k, 0) - trf.error(k, 0)).abs().max((tr.error(k, 1) - trf.error(k, 1)).abs()))
        .fold(0.0, f64::max);
    assert!(d / 0.2 * 100.0 < 0.05, "f32 vs f64 differ by {:.4} % of the radius", d / 0.2 * 100.0);
    assert!(d > 0.0, "the f32 run really is another computation");
}

#[test]
fn adaptive_step_and_estimator_update_allocate_nothing() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut c = Adaptive::<f64>::new(&model, &AdaptiveConfig::bodur_sezer_1993(), 0.005, None).unwrap();
    let mut y = Measurement::zeros(2, 1, 2);
    y.q.copy_from(&dv(&[-0.8, 1.6]));
    y.p.copy_from(&dv(&[0.7, 0.0]));
    let (p0, p1) = (dv(&[0.7, 0.0]), dv(&[0.7, 0.001]));
    let d = Desired::task(&p1, &p0, &p0);
    let _ = c.step(0, &y, &d);
    let (count, _) = allocations(|| {
        for k in 1..1000 {
            y.p[1] += 1e-5;
            y.delta[0] = 1e-3 * (k as f64).sin();
            let _ = c.step(k, &y, &d);
        }
    });
    assert_eq!(count, 0, "adaptive step allocated {count} times");
    let mut rls = Rls::<f64>::new(3, 4, RlsConfig::bodur_sezer_1993());
    let (phi, yv) = (dv(&[1.0, 0.5, -0.2, 1.0]), dv(&[0.1, 0.2, 0.3]));
    let (count, _) = allocations(|| {
        for _ in 0..1000 {
            rls.update(&phi, &yv);
        }
    });
    assert_eq!(count, 0);
    let mut c32 = Adaptive::<f32>::new(&model, &AdaptiveConfig::bodur_sezer_1993(), 0.005, None).unwrap();
    let _ = c32.step(0, &y, &d);
    let (count, _) = allocations(|| {
        for k in 1..100 {
            let _ = c32.step(k, &y, &d);
        }
    });
    assert_eq!(count, 0);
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
        assert_eq!(step.prediction_error, 3.0);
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
