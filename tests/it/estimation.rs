//! Pins the adaptive self-tuning control (§4, Fig. 7) on the paper's arm: the regression pairing,
//! the closed loop, f32, and allocation-free steps. The estimator's own tests (4.5)-(4.6) are in
//! `crates/flexarm-estimation/src/rls_tests.rs`.

use crate::alloc::allocations;
use crate::common::*;
use crate::sim::{load, max_err_pct};
use flexarm_control::adaptive::{Adaptive, AdaptiveConfig, Excitation, Pairing, model_theta};
use flexarm_control::{Desired, Law, Measurement};
use flexarm_estimation::{Rls, RlsConfig};
use flexarm_sim as sim;
use nalgebra::DVector;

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

/// The paper's arm measured at `q = (-0.8, 1.6)` with its end point at `(0.7, 0)`, and the desired
/// points now and next (1 mm on in y): `(y, p_now, p_next)`.
fn paper_arm_at_rest() -> (Measurement<f64>, DVector<f64>, DVector<f64>) {
    let mut y = Measurement::zeros(2, 1, 2);
    y.q.copy_from(&dv(&[-0.8, 1.6]));
    y.p.copy_from(&dv(&[0.7, 0.0]));
    (y, dv(&[0.7, 0.0]), dv(&[0.7, 0.001]))
}

#[test]
fn adaptive_step_and_estimator_update_allocate_nothing() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut c = Adaptive::<f64>::new(&model, &AdaptiveConfig::bodur_sezer_1993(), 0.005, None).unwrap();
    let (mut y, p0, p1) = paper_arm_at_rest();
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

/// The adaptive controller's diagnostics are its estimate `Theta` row by row (named
/// `theta_r_c`), then the last prediction error and the reset count, read from its core.
#[test]
fn adaptive_diagnostics_are_the_estimate_row_by_row() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut c = Adaptive::<f64>::new(&model, &AdaptiveConfig::bodur_sezer_1993(), 0.005, None).unwrap();
    let (mut y, p0, p1) = paper_arm_at_rest();
    let d = Desired::task(&p1, &p0, &p0);
    for k in 0..20 {
        y.p[1] += 1e-4;
        y.delta[0] = 1e-3 * (k as f64).sin();
        let _ = c.step(k, &y, &d);
    }
    let names = c.diagnostic_names();
    let diag = c.diagnostics().to_vec();
    let theta = c.core().rls.theta().clone();
    let (rows, cols) = theta.shape();
    assert_eq!((rows, cols), (3, 4));
    assert_eq!(diag.len(), rows * cols + 2);
    for r in 0..rows {
        for col in 0..cols {
            assert_eq!(names[r * cols + col], format!("theta_{}_{}", r + 1, col + 1));
            assert_eq!(diag[r * cols + col], theta[(r, col)], "theta ({r}, {col})");
        }
    }
    assert!(theta.iter().any(|v| *v != 0.0), "the estimate was updated");
    assert_eq!(diag[rows * cols], c.core().rls.prediction_error());
    assert_eq!(diag[rows * cols + 1], c.core().rls.resets() as f64);
}

/// The §5.3 excitation is a zero-mean triangle of period 2i + 3 for joint i, within its amplitude.
#[test]
fn the_excitation_is_a_zero_mean_triangle_per_joint() {
    let e = flexarm_control::adaptive::Excitation::bodur_sezer_1993();
    for joint in 0..3 {
        let period = 2 * joint + 3;
        let one: Vec<f64> = (0..period).map(|k| e.value(joint, k)).collect();
        assert!(one.iter().sum::<f64>().abs() < 1e-12, "joint {joint}: zero mean {one:?}");
        assert!(one.iter().all(|v| v.abs() <= 2.0 * e.amplitude));
        assert!(one.iter().any(|v| *v != 0.0));
        for k in 0..3 * period {
            assert_eq!(e.value(joint, k), e.value(joint, k + period), "periodic");
        }
    }
}
