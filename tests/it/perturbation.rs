//! Lee & Chung's adaptive perturbation control (Fu §5.8.3): the dual-number linearisation
//! against central differences, the discretisations against the simulated one-sample map, both
//! covariance updates against their closed forms, the refusals and the degraded step.

use crate::common::*;
use crate::sim::load;
use flexarm_control::perturbation::{self as ap, CovarianceUpdate, Discretisation};
use flexarm_control::{ControllerSpec, Desired, JointDesired, Measurement};
use flexarm_dynamics::{self as dy, Data};
use flexarm_estimation::{ResetRule, Rls, RlsConfig, RlsForm};
use flexarm_model::{Model, sample};
use flexarm_sim::plant::Plant;
use nalgebra::{DMatrix, DVector};

/// `A = df/dx`, `B = df/du` from the dual scalar against central differences of the f64 forward
/// dynamics (step 1e-6), at moving states of the three- and six-joint PUMA: agreement to 1e-6.
#[test]
fn the_dual_linearisation_matches_central_differences() {
    for model in [sample::puma560_3j(), sample::puma560()] {
        let n = model.n();
        let mut data = Data::<f64>::new(&model);
        for seed in 0..3 {
            let q = pseudo_random(seed, n, 1.2);
            let qd = pseudo_random(seed + 10, n, 1.0);
            let u = pseudo_random(seed + 20, n, 20.0);
            let (A, B) = ap::linearise(&model, q.as_slice(), qd.as_slice(), u.as_slice());
            let mut f = |q: &DVector<f64>, qd: &DVector<f64>, u: &DVector<f64>| {
                let a = dy::forward_dynamics(&model, &mut data, q, qd, u).clone();
                DVector::from_iterator(2 * n, qd.iter().copied().chain(a.iter().copied()))
            };
            let h = 1e-6;
            let mut worst: f64 = 0.0;
            for dir in 0..3 * n {
                let (mut qp, mut qm, mut vp, mut vm, mut up, mut um) =
                    (q.clone(), q.clone(), qd.clone(), qd.clone(), u.clone(), u.clone());
                match dir {
                    d if d < n => {
                        qp[d] += h;
                        qm[d] -= h;
                    }
                    d if d < 2 * n => {
                        vp[d - n] += h;
                        vm[d - n] -= h;
                    }
                    d => {
                        up[d - 2 * n] += h;
                        um[d - 2 * n] -= h;
                    }
                }
                let fd = (f(&qp, &vp, &up) - f(&qm, &vm, &um)) / (2.0 * h);
                let col = if dir < 2 * n { A.column(dir).into_owned() } else { B.column(dir - 2 * n).into_owned() };
                worst = worst.max((&col - &fd).amax() / (1.0 + fd.amax()));
            }
            assert!(worst < 1e-6, "n = {n}, seed {seed}: dual vs central differences {worst:e}");
        }
    }
}

/// At rest under the gravity torque the arm is at an equilibrium, where the Jacobian of the
/// one-sample map of the nonlinear plant is exactly `[F G] = exp([A B; 0 0] T)`. Central
/// differences of the simulated map (RK4, h = T/64) agree with the exact zero-order hold to 1e-6;
/// the printed (5.8-36)/(5.8-37) and the truncated series are further off, the printed G most.
#[test]
fn the_exact_discretisation_is_the_simulated_one_sample_map() {
    let model = sample::puma560_3j();
    let n = model.n();
    let T = 0.01;
    let q0 = [0.3, 0.9, 2.6];
    let mut d = Data::<f64>::new(&model);
    let g = dy::gravity(&model, &mut d, &DVector::from_column_slice(&q0)).clone();
    let map = |x: &DVector<f64>, u: &DVector<f64>| {
        let mut p = Plant::new(&model);
        p.x.copy_from(&x.rows(0, n));
        p.v.copy_from(&x.rows(n, n));
        p.hold(u, T / 64.0, 64);
        DVector::from_iterator(2 * n, p.x.iter().copied().chain(p.v.iter().copied()))
    };
    let x0 = DVector::from_iterator(2 * n, q0.iter().copied().chain([0.0; 3]));
    let h = 1e-6;
    let mut J = DMatrix::zeros(2 * n, 3 * n);
    for dir in 0..3 * n {
        let (mut xp, mut xm, mut up, mut um) = (x0.clone(), x0.clone(), g.clone(), g.clone());
        if dir < 2 * n {
            xp[dir] += h;
            xm[dir] -= h;
        } else {
            up[dir - 2 * n] += h;
            um[dir - 2 * n] -= h;
        }
        J.set_column(dir, &((map(&xp, &up) - map(&xm, &um)) / (2.0 * h)));
    }
    let (Fs, Gs) = (J.columns(0, 2 * n).into_owned(), J.columns(2 * n, n).into_owned());
    let err = |how| {
        let (F, G) = ap::initial_estimates(&model, &q0, T, how);
        ((&F - &Fs).amax() / Fs.amax(), (&G - &Gs).amax() / Gs.amax())
    };
    let (ex, se, pr) = (err(Discretisation::Exact), err(Discretisation::Series), err(Discretisation::Printed));
    println!("relative error against the simulated map (F, G): exact {ex:?}, series {se:?}, printed {pr:?}");
    assert!(ex.0 < 1e-6 && ex.1 < 1e-6, "exact: {ex:?}");
    assert!(se.1 > ex.1 && pr.1 > 10.0 * se.1, "G: the printed form lacks T^2/2 and T^3/6: {se:?} {pr:?}");
}

/// The two covariance updates against their closed forms in information form, on random
/// regressors: exponential forgetting `P^-1(k+1) = rho P^-1(k) + z z^T`; the printed (5.8-33)
/// `P^-1(k+1) = P^-1(k) + z z^T / rho`, which never forgets.
#[test]
fn both_covariance_updates_match_their_information_forms() {
    let (p, rho, p0) = (6, 0.9, 10.0);
    for (form, forgets) in [(RlsForm::ExponentiallyWeighted, true), (RlsForm::PrintedNoForgetting, false)] {
        let mut rls = Rls::<f64>::new(2, p, RlsConfig { forgetting: rho, p0, reset: ResetRule::Never, form });
        let mut info = DMatrix::<f64>::identity(p, p) / p0;
        for k in 0..40 {
            let z = pseudo_random(k, p, 1.0);
            let y = pseudo_random(k + 500, 2, 1.0);
            rls.update(&z, &y);
            info = if forgets { &info * rho + &z * z.transpose() } else { &info + &z * z.transpose() / rho };
        }
        let expect = info.try_inverse().unwrap();
        let d = (rls.covariance() - &expect).amax() / expect.amax();
        assert!(d < 1e-9, "{form:?}: P differs from the closed form by {d:e}");
    }
}

fn spec(q: Vec<f64>, r: Vec<f64>) -> ControllerSpec {
    ControllerSpec::from(flexarm_control::perturbation::AdaptivePerturbationConfig {
        forgetting: 0.98,
        alpha: 1000.0,
        q,
        r,
        discretisation: Discretisation::Exact,
        covariance: CovarianceUpdate::Exponential,
        dither: None,
        affine: false,
        space: flexarm_control::perturbation::Space::Joint,
    })
}

/// Each bad parameter is refused naming its field; a flexible design model is refused.
#[test]
fn bad_adaptive_perturbation_parameters_are_refused() {
    let model = sample::puma560_3j();
    let seed = [0.0, 0.8, 3.1];
    let good = spec(vec![1e6, 1e6, 1e6, 1.0, 1.0, 1.0], vec![1e-4; 3]);
    assert!(good.build(&model, 0.002, &seed).is_ok());
    let field = |s: ControllerSpec, m: &Model| match s.build(m, 0.002, &seed[..m.n()]) {
        Err(flexarm_control::ControlError::BadField { field, reason }) => format!("{field}: {reason}"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    };
    let with = |f: &dyn Fn(&mut ControllerSpec)| {
        let mut s = good.clone();
        f(&mut s);
        s
    };
    type Edit = Box<dyn Fn(&mut ControllerSpec)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("controller.forgetting", Box::new(|s| set(s, |f, _, _, _| *f = 1.0))),
        ("controller.forgetting", Box::new(|s| set(s, |f, _, _, _| *f = 0.0))),
        ("controller.alpha", Box::new(|s| set(s, |_, a, _, _| *a = 0.0))),
        ("controller.q", Box::new(|s| set(s, |_, _, q, _| q[4] = -1.0))),
        ("controller.q", Box::new(|s| set(s, |_, _, q, _| q.fill(0.0)))),
        ("controller.q", Box::new(|s| set(s, |_, _, q, _| q.truncate(3)))),
        ("controller.r", Box::new(|s| set(s, |_, _, _, r| r[1] = 0.0))),
        ("controller.r", Box::new(|s| set(s, |_, _, _, r| r.push(1.0)))),
    ];
    for (want, edit) in cases {
        let msg = field(with(&*edit), &model);
        assert!(msg.starts_with(want), "{msg}");
    }
    let msg = field(good.clone(), &sample::bodur_sezer_2link());
    assert!(msg.starts_with("controller_model"), "{msg}");
}

fn set(s: &mut ControllerSpec, f: impl Fn(&mut f64, &mut f64, &mut Vec<f64>, &mut Vec<f64>)) {
    if let flexarm_control::spec::LawConfig::AdaptivePerturbation(
        flexarm_control::perturbation::AdaptivePerturbationConfig { forgetting, alpha, q, r, .. },
    ) = &mut s.law
    {
        f(forgetting, alpha, q, r);
    }
}

/// Estimates that make `R + G^T Q G` overflow degrade the step: reported, the feedback dropped,
/// the torque the finite Newton-Euler feedforward.
#[test]
fn a_singular_feedback_matrix_degrades_the_step() {
    let model = sample::puma560_3j();
    let cfg = ap::AdaptivePerturbationConfig {
        forgetting: 0.98,
        alpha: 1000.0,
        q: vec![1e6, 1e6, 1e6, 1.0, 1.0, 1.0],
        r: vec![1e-4; 3],
        discretisation: Discretisation::Exact,
        covariance: CovarianceUpdate::Exponential,
        dither: None,
        affine: false,
        space: ap::Space::Joint,
    };
    let seed = [0.0, 0.8, 3.1];
    let mut c = ap::AdaptivePerturbation::<f64>::new(&model, &cfg, 0.002, &seed);
    let mut th = c.estimates().clone();
    th.column_mut(6).fill(1e200);
    c.set_estimates(&th);
    let mut y = Measurement::zeros(3, 0, 3);
    y.q.copy_from_slice(&[0.01, 0.81, 3.1]);
    let mut j = JointDesired::zeros(3);
    for v in [&mut j.now, &mut j.next, &mut j.prev] {
        v.copy_from_slice(&seed);
    }
    let pd = DVector::zeros(3);
    use flexarm_control::Law;
    let tau = c.step(0, &y, &Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) }).clone();
    assert!(c.report().degraded);
    let mut d = Data::<f64>::new(&model);
    let g = dy::gravity(&model, &mut d, &DVector::from_column_slice(&seed)).clone();
    assert!((tau - g).amax() < 1e-9, "the feedforward alone");
}

/// The scenario runs: the N-E feedforward on the exact design model leaves the one-step law only
/// the integration's residue, under 0.01 deg.
#[test]
fn adaptive_perturbation_tracks_the_quintic_move() {
    let (sc, model) = load("puma560_3j_adaptive_perturbation");
    let tr = flexarm_sim::run_scenario(&model, &sc).unwrap();
    let m = flexarm_sim::metrics::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
    println!("{m:?}");
    assert!(!m.diverged && m.degraded_steps == 0);
    assert!(m.max_joint_err_rad.to_degrees() < 0.01, "{}", m.max_joint_err_rad.to_degrees());
}

/// Table 5.2's maximum-load case (2.27 kg at the end point, the controllers' models scaled by
/// 1.1, 0.9, 1.1): the seed's model (5.8-20) ends the move far off; the affine extension tracks,
/// and on joint 3 better than PD (5.3-65), as report.md's table shows.
#[test]
fn under_model_error_the_affine_model_tracks_where_the_seeds_does_not() {
    use flexarm_sim::scenario::{ModelVariation, Payload};
    let (ap_sc, model) = load("puma560_3j_adaptive_perturbation");
    let (pd_sc, _) = load("puma560_3j_computed_torque");
    let case = |base: &flexarm_sim::Scenario, affine_on: bool| {
        let mut sc = base.clone();
        sc.plant = ModelVariation {
            payload: Some(Payload { mass: 2.27, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) }),
            ..Default::default()
        };
        sc.controller_model = ModelVariation { inertia_scales: Some(vec![1.1, 0.9, 1.1]), ..Default::default() };
        if let flexarm_control::spec::LawConfig::AdaptivePerturbation(
            flexarm_control::perturbation::AdaptivePerturbationConfig { affine, .. },
        ) = &mut sc.controller.law
        {
            *affine = affine_on;
        }
        let tr = flexarm_sim::run_scenario(&model, &sc).unwrap();
        assert!(tr.divergence.is_none());
        let path: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] <= tr.trajectory_duration).collect();
        (0..3)
            .map(|i| path.iter().map(|&k| tr.joint_error(k, i).unwrap().abs()).fold(0.0, f64::max).to_degrees())
            .collect::<Vec<f64>>()
    };
    let (pd, seed, affine) = (case(&pd_sc, false), case(&ap_sc, false), case(&ap_sc, true));
    println!("max joint errors (deg): PD {pd:.4?}, seed's model {seed:.4?}, affine {affine:.4?}");
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    assert!(worst(&seed) > 1.0, "the seed's model loses the move");
    assert!(worst(&affine) < 0.3 && worst(&affine) < worst(&pd));
    assert!(affine[2] < pd[2] / 5.0);
}

/// Rows 4-6 of (5.8-49) derived from (5.7-7): `Phi_dot = S(Phi) Omega`, checked against central
/// differences of the yaw-pitch-roll angles of the PUMA's hand along a motion; the printed rows
/// (`x_dot_4 = -sec x_5 (x_10 cos x_6 + x_11 sin x_6)`, ...) have the opposite sign.
#[test]
fn the_orientation_rows_of_the_hand_state_equation_follow_5_7_7() {
    let model = sample::puma560();
    let mut d = Data::<f64>::new(&model);
    let (q0, qd) = (pseudo_random(3, 6, 1.0), pseudo_random(4, 6, 0.8));
    let phi = |q: &DVector<f64>, d: &mut Data<f64>| dy::end_point(&model, d, q).rows(3, 3).into_owned();
    let h = 1e-6;
    let fd = (phi(&(&q0 + &qd * h), &mut d) - phi(&(&q0 - &qd * h), &mut d)) / (2.0 * h);
    let Phi = phi(&q0, &mut d);
    let J6 = dy::frame_jacobian(&model, &mut d, &q0).clone();
    let Omega = J6.rows(3, 3) * &qd;
    let derived = dy::orientation::ypr_rate_map(&nalgebra::Vector3::new(Phi[0], Phi[1], Phi[2])) * &Omega;
    assert!((derived - &fd).amax() < 1e-8, "S(Phi) Omega vs d Phi/dt {fd}");
    let (b, g) = (Phi[1], Phi[2]);
    let (wx, wy, wz) = (Omega[0], Omega[1], Omega[2]);
    let printed = nalgebra::Vector3::new(
        -(wx * g.cos() + wy * g.sin()) / b.cos(),
        (wx * b.cos() * g.sin() - wy * b.cos() * g.cos()) / b.cos(),
        -(wx * b.sin() * g.cos() + wy * b.sin() * g.sin() + wz * b.cos()) / b.cos(),
    );
    assert!((printed + &fd).amax() < 1e-8, "the printed rows are the negative of {fd}");
    assert!(fd.amax() > 0.1, "a real motion");
}

/// In hand coordinates: F(0), G(0) (the dual-number linearisation, exact ZOH, mapped by the hand
/// map H) against central differences of the simulated one-sample map of the nonlinear PUMA,
/// taken in joint coordinates and mapped by H from finite differences of the hand state.
#[test]
fn hand_space_initial_estimates_match_the_simulated_one_sample_map() {
    let model = sample::puma560();
    let n = 6;
    let T = 0.005;
    let q0 = [0.1, 0.8, 3.0, 0.3, 0.5, 0.2];
    let (F, G) = ap::initial_estimates_in(&model, &q0, T, Discretisation::Exact, ap::Space::Hand);
    let mut d = Data::<f64>::new(&model);
    let g = dy::gravity(&model, &mut d, &DVector::from_column_slice(&q0)).clone();
    let hand = |s: &DVector<f64>, d: &mut Data<f64>| {
        let mut out = DVector::zeros(2 * n);
        ap::hand_state(&model, d, &s.rows(0, n).into_owned(), &s.rows(n, n).into_owned(), &mut out);
        out
    };
    let step = |s: &DVector<f64>, u: &DVector<f64>| {
        let mut p = Plant::new(&model);
        p.x.copy_from(&s.rows(0, n));
        p.v.copy_from(&s.rows(n, n));
        p.hold(u, T / 64.0, 64);
        DVector::from_iterator(2 * n, p.x.iter().copied().chain(p.v.iter().copied()))
    };
    let s0 = DVector::from_iterator(2 * n, q0.iter().copied().chain([0.0; 6]));
    let h = 1e-6;
    let (mut Hm, mut Ms, mut Mu) =
        (DMatrix::zeros(2 * n, 2 * n), DMatrix::zeros(2 * n, 2 * n), DMatrix::zeros(2 * n, n));
    for j in 0..2 * n {
        let (mut sp, mut sm) = (s0.clone(), s0.clone());
        sp[j] += h;
        sm[j] -= h;
        Hm.set_column(j, &((hand(&sp, &mut d) - hand(&sm, &mut d)) / (2.0 * h)));
        Ms.set_column(j, &((hand(&step(&sp, &g), &mut d) - hand(&step(&sm, &g), &mut d)) / (2.0 * h)));
    }
    for j in 0..n {
        let (mut up, mut um) = (g.clone(), g.clone());
        up[j] += h;
        um[j] -= h;
        Mu.set_column(j, &((hand(&step(&s0, &up), &mut d) - hand(&step(&s0, &um), &mut d)) / (2.0 * h)));
    }
    let Ffd = &Ms * Hm.try_inverse().unwrap();
    let (eF, eG) = ((&F - &Ffd).amax() / Ffd.amax(), (&G - &Mu).amax() / Mu.amax());
    println!("hand space: F(0) vs simulated map {eF:.1e}, G(0) {eG:.1e}");
    assert!(eF < 1e-6 && eG < 1e-5, "F {eF:e}, G {eG:e}");
}

/// Resolved motion adaptive control on the exact model follows the hand path; the registry
/// refuses a non-square task and a five-row orientation task, naming the controller.
#[test]
fn resolved_motion_adaptive_tracks_and_refuses_non_square_tasks() {
    let (sc, model) = load("puma560_resolved_motion_adaptive");
    let tr = flexarm_sim::run_scenario(&model, &sc).unwrap();
    let m = flexarm_sim::metrics::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
    println!("{m:?}");
    assert!(!m.diverged && m.degraded_steps == 0);
    assert!(m.max_pos_err_m < 2e-3 && m.max_orient_err_rad < 1e-3, "{m:?}");
    let (_, position) = load("puma560_position_rmrc_redundant");
    let e = sc.controller.build(&position, sc.T, &sc.seed(&model)).err().expect("refused").to_string();
    assert!(e.contains("square task"), "{e}");
}

/// One sample of resolved motion adaptive control on the PUMA at a pose of its move, the joint
/// reference at the measured joints, the hand set point given: `(torque, diagnostics)`.
fn rma_first_step(dither: Option<f64>, shift: &[(usize, f64)]) -> (DVector<f64>, Vec<f64>) {
    let (mut sc, model) = crate::sim::load("puma560_resolved_motion_adaptive");
    if let flexarm_control::spec::LawConfig::ResolvedMotionAdaptive(
        flexarm_control::perturbation::ResolvedMotionAdaptiveConfig(
            flexarm_control::perturbation::AdaptivePerturbationConfig { dither: d, .. },
        ),
    ) = &mut sc.controller.law
    {
        *d = dither;
    } else {
        panic!("not resolved motion adaptive");
    }
    let n = model.n();
    let q = [0.1, 0.9, 2.9, 0.3, 0.5, 0.2];
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let mut p = flexarm_dynamics::end_point(&model, &mut data, &DVector::from_column_slice(&q)).clone();
    for &(i, s) in shift {
        p[i] += s;
    }
    let mut y = flexarm_control::Measurement::zeros(n, 0, 6);
    y.q.copy_from_slice(&q);
    let mut j = flexarm_control::JointDesired::zeros(n);
    j.now.copy_from_slice(&q);
    j.next.copy_from_slice(&q);
    j.prev.copy_from_slice(&q);
    let mut c = sc.controller.build(&model, sc.T, &sc.seed(&model)).unwrap();
    c.reset();
    let d = flexarm_control::Desired { next: &p, now: &p, prev: &p, joint: Some(&j) };
    let tau = c.step(0, &y, &d).clone_owned();
    (tau, c.diagnostics().to_vec())
}

/// The declared dither adds `+-amplitude` to each joint's feedback torque, with both signs (a
/// seeded +-1 sequence: on the first sample of the six joints), and nothing else.
#[test]
fn the_dither_adds_plus_or_minus_its_amplitude() {
    let (plain, _) = rma_first_step(None, &[]);
    let (dithered, _) = rma_first_step(Some(0.5), &[]);
    let d = &dithered - &plain;
    for (i, v) in d.iter().enumerate() {
        assert!((v.abs() - 0.5).abs() < 1e-9, "joint {i}: the dither added {v}");
    }
    let plus = d.iter().filter(|v| **v > 0.0).count();
    assert!(plus > 0 && plus < 6, "both signs among the first six draws: {d:?}");
}

/// The hand's orientation error is taken on (-pi, pi]: a set point whose roll angle is the
/// measured one plus 2 pi - 0.05 gives the same `|dx|` and torque as one at -0.05.
#[test]
fn the_hand_orientation_error_wraps_to_the_short_way_round() {
    use std::f64::consts::PI;
    for i in 3..6 {
        let (tau_a, diag_a) = rma_first_step(None, &[(i, -0.05)]);
        let (tau_b, diag_b) = rma_first_step(None, &[(i, 2.0 * PI - 0.05)]);
        let (na, nb) = (diag_a[diag_a.len() - 1], diag_b[diag_b.len() - 1]);
        assert!((na - nb).abs() < 1e-12 && na > 0.04, "angle {i}: |dx| {na} vs {nb}");
        assert!((&tau_a - &tau_b).abs().max() < 1e-6 * tau_a.abs().max(), "angle {i}: {tau_a:?} vs {tau_b:?}");
        let (_, diag_c) = rma_first_step(None, &[(i, -2.0 * PI + 0.05)]);
        let (_, diag_d) = rma_first_step(None, &[(i, 0.05)]);
        assert!((diag_c[diag_c.len() - 1] - diag_d[diag_d.len() - 1]).abs() < 1e-12, "angle {i}, the other way");
    }
}
