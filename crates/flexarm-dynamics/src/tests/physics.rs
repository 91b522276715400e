//! Pins the kinematics and dynamics of flexarm-dynamics against independent oracles:
//! the hand-derived closed form of a planar 2R arm (Fu et al. Problem 5.5 form), finite
//! differences, RNEA columns vs CRBA vs a world-frame spatial sum, energy, and the cartesian
//! model (2.5)-(2.6) against the joint-space model (2.1).

use crate as dy;
use flexarm_model::Model;
use flexarm_model::fixtures::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

const G: f64 = 9.81;

/// Closed form of the planar 2R arm with uniform rods (angles from +x, gravity -y):
/// A = [[m1 l1^2/3 + m2 (l1^2 + l2^2/3 + l1 l2 c2), m2 (l2^2/3 + l1 l2 c2 / 2)], [., m2 l2^2/3]],
/// h = m2 l1 l2 s2 / 2, Christoffel C = [[-h q2d, -h (q1d + q2d)], [h q1d, 0]],
/// g = [(m1/2 + m2) G l1 c1 + m2 G l2/2 c12, m2 G l2/2 c12].
fn closed_form(
    l1: f64,
    l2: f64,
    m1: f64,
    m2: f64,
    q: [f64; 2],
    qd: [f64; 2],
) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let (c1, c2, s2, c12) = (q[0].cos(), q[1].cos(), q[1].sin(), (q[0] + q[1]).cos());
    let a11 = m1 * l1 * l1 / 3.0 + m2 * (l1 * l1 + l2 * l2 / 3.0 + l1 * l2 * c2);
    let a12 = m2 * (l2 * l2 / 3.0 + l1 * l2 * c2 / 2.0);
    let a22 = m2 * l2 * l2 / 3.0;
    let h = m2 * l1 * l2 * s2 / 2.0;
    let A = DMatrix::from_row_slice(2, 2, &[a11, a12, a12, a22]);
    let C = DMatrix::from_row_slice(2, 2, &[-h * qd[1], -h * (qd[0] + qd[1]), h * qd[0], 0.0]);
    let g = dv(&[(m1 / 2.0 + m2) * G * l1 * c1 + m2 * G * l2 / 2.0 * c12, m2 * G * l2 / 2.0 * c12]);
    (A, C, g)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(1), ..ProptestConfig::default() })]

    #[test]
    fn planar_2r_matches_closed_form(
        l1 in 0.2..2.0f64, l2 in 0.2..2.0f64, m1 in 0.5..20.0f64, m2 in 0.5..20.0f64,
        q1 in -3.0..3.0f64, q2 in -3.0..3.0f64, qd1 in -5.0..5.0f64, qd2 in -5.0..5.0f64,
    ) {
        let model = planar_2r(l1, l2, m1, m2);
        let mut data = dy::Data::<f64>::new(&model);
        let (x, v) = (dv(&[q1, q2]), dv(&[qd1, qd2]));
        let (A, C, g) = closed_form(l1, l2, m1, m2, [q1, q2], [qd1, qd2]);
        // Round-off scale: the largest entry of A times a few ulps per operation.
        let tol = 1e-12 * (1.0 + A.abs().max()) * (1.0 + v.abs().max()).powi(2);
        prop_assert!(maxdiff(dy::inertia(&model, &mut data, &x), &A) < tol);
        let bias = dy::bias(&model, &mut data, &x, &v).clone();
        prop_assert!((&bias - (&C * &v + &g)).abs().max() < tol * 10.0);
        prop_assert!((dy::gravity(&model, &mut data, &x) - &g).abs().max() < tol);
        prop_assert!(maxdiff(dy::coriolis_matrix(&model, &mut data, &x, &v), &C) < tol * 10.0, "Coriolis matrix equals Christoffel form");
        // End point and Jacobian.
        let p = dy::end_point(&model, &mut data, &x).clone();
        let pe = dv(&[l1 * q1.cos() + l2 * (q1 + q2).cos(), l1 * q1.sin() + l2 * (q1 + q2).sin()]);
        prop_assert!((p - pe).abs().max() < 1e-14 * (l1 + l2));
    }

    #[test]
    fn every_model_has_spd_inertia_and_skew_adot_minus_2c(seed in 0u64..1000) {
        for (name, model) in shipped() {
            let nv = model.nv();
            let x = pseudo_random(seed, nv, 2.0);
            let v = pseudo_random(seed + 7, nv, 2.0);
            let mut data = dy::Data::<f64>::new(&model);
            let A = dy::inertia(&model, &mut data, &x).clone();
            let scale = A.abs().max();
            prop_assert!(maxdiff(&A, &A.transpose()) <= 1e-14 * scale, "{name}: A symmetric");
            prop_assert!(A.clone().cholesky().is_some(), "{name}: A positive definite");
            // CRBA equals the world-frame spatial sum.
            let M = dy::reference::mass_matrix_spatial(&model, &x);
            prop_assert!(maxdiff(&A, &M) < 1e-12 * scale, "{name}: CRBA vs spatial sum {}", maxdiff(&A, &M));
            // A_dot by central differences along v: O(eps^2) truncation; eps = 1e-5 gives ~1e-10 relative.
            let eps = 1e-5;
            let Ap = dy::inertia(&model, &mut data, &(&x + &v * eps)).clone();
            let Am = dy::inertia(&model, &mut data, &(&x - &v * eps)).clone();
            let Adot = (Ap - Am) / (2.0 * eps);
            let Cm = dy::coriolis_matrix(&model, &mut data, &x, &v).clone();
            let S = &Adot - &Cm * 2.0;
            let sk = (&S + S.transpose()).abs().max();
            prop_assert!(sk < 1e-7 * (1.0 + Adot.abs().max()), "{name}: A_dot - 2C not skew: {sk:e}");
            // C(x, v) v equals the velocity part of the bias.
            let g = dy::gravity(&model, &mut data, &x).clone();
            let b = dy::bias(&model, &mut data, &x, &v).clone();
            let cv = &Cm * &v;
            prop_assert!((&b - &g - &cv).abs().max() < 1e-11 * (1.0 + b.abs().max()), "{name}: C v vs bias");
        }
    }
}

/// RNEA with zero velocity and gravity off, unit acceleration e_k: column k of A.
#[test]
fn rnea_columns_equal_crba() {
    for (name, model) in shipped() {
        let nv = model.nv();
        let x = pseudo_random(3, nv, 2.0);
        let mut data = dy::Data::<f64>::new(&model);
        let A = dy::inertia(&model, &mut data, &x).clone();
        let g = dy::gravity(&model, &mut data, &x).clone();
        let zero = DVector::zeros(nv);
        for k in 0..nv {
            let mut e = DVector::zeros(nv);
            e[k] = 1.0;
            let col = dy::rnea(&model, &mut data, &x, &zero, &e) - &g;
            let d = (col - A.column(k)).abs().max();
            assert!(d < 1e-12 * A.abs().max(), "{name}: column {k} differs by {d:e}");
        }
    }
}

/// Jacobian vs central differences of the end-point map; J_dot v vs central differences of J along v.
#[test]
fn jacobian_and_jdot_v_match_finite_differences() {
    for (name, model) in shipped() {
        let nv = model.nv();
        let mut data = dy::Data::<f64>::new(&model);
        for seed in 0..20 {
            // Keep pitch away from +-pi/2 for yaw-pitch-roll (its rate map is singular there).
            let x = pseudo_random(seed, nv, 1.0);
            let v = pseudo_random(seed + 100, nv, 1.0);
            let J = dy::jacobian(&model, &mut data, &x).clone();
            let h = 1e-6;
            // Central difference error ~ h^2 |f'''| ~ 1e-12; round-off ~ eps/h ~ 1e-10.
            for k in 0..nv {
                let mut e = DVector::zeros(nv);
                e[k] = h;
                let pp = dy::end_point(&model, &mut data, &(&x + &e)).clone();
                let pm = dy::end_point(&model, &mut data, &(&x - &e)).clone();
                let fd = (pp - pm) / (2.0 * h);
                let d = (fd - J.column(k)).abs().max();
                assert!(d < 1e-8, "{name} seed {seed}: J column {k} off by {d:e}");
            }
            let jdv = dy::jdot_v(&model, &mut data, &x, &v).clone();
            let Jp = dy::jacobian(&model, &mut data, &(&x + &v * h)).clone();
            let Jm = dy::jacobian(&model, &mut data, &(&x - &v * h)).clone();
            let fd = (Jp - Jm) / (2.0 * h) * &v;
            let d = (fd - &jdv).abs().max();
            assert!(d < 1e-7 * (1.0 + jdv.abs().max()), "{name} seed {seed}: J_dot v off by {d:e}");
        }
    }
}

/// Inverse dynamics of forward dynamics returns the torque, and zero on the fictitious joints.
#[test]
fn inverse_of_forward_dynamics() {
    for (name, model) in shipped() {
        let (n, nv) = (model.n(), model.nv());
        let mut data = dy::Data::<f64>::new(&model);
        for seed in 0..20 {
            let x = pseudo_random(seed, nv, 2.0);
            let v = pseudo_random(seed + 1, nv, 2.0);
            let tau = pseudo_random(seed + 2, n, 50.0);
            let a = dy::forward_dynamics(&model, &mut data, &x, &v, &tau).clone();
            let back = dy::inverse_dynamics(&model, &mut data, &x, &v, &a).clone();
            let scale = 1.0 + tau.abs().max() + back.abs().max();
            assert!((back.rows(0, n) - &tau).abs().max() < 1e-10 * scale, "{name}: tau_q");
            assert!(back.rows(n, nv - n).abs().max() < 1e-10 * scale, "{name}: tau_delta must vanish");
        }
    }
}

fn rk4_free(model: &Model, data: &mut dy::Data<f64>, x: &mut DVector<f64>, v: &mut DVector<f64>, h: f64) {
    let tau = DVector::zeros(model.n());
    let mut f = |x: &DVector<f64>, v: &DVector<f64>| dy::forward_dynamics(model, data, x, v, &tau).clone();
    let k1v = f(x, v);
    let k1x = v.clone();
    let k2v = f(&(&*x + &k1x * (h / 2.0)), &(&*v + &k1v * (h / 2.0)));
    let k2x = &*v + &k1v * (h / 2.0);
    let k3v = f(&(&*x + &k2x * (h / 2.0)), &(&*v + &k2v * (h / 2.0)));
    let k3x = &*v + &k2v * (h / 2.0);
    let k4v = f(&(&*x + &k3x * h), &(&*v + &k3v * h));
    let k4x = &*v + &k3v * h;
    *x += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
    *v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
}

/// With zero damping and zero torque the total energy is conserved; RK4's drift is O(h^4).
#[test]
fn energy_is_conserved_without_damping() {
    let base = flexarm_model::sample::bodur_sezer_2link();
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let ron = ron
        .replace(
            "(joint: \"q1\", reflected_inertia: 6.35)",
            "(joint: \"q1\", reflected_inertia: 6.35, damping: Some(0.0))",
        )
        .replace(
            "(joint: \"q2\", reflected_inertia: 1.30)",
            "(joint: \"q2\", reflected_inertia: 1.30, damping: Some(0.0))",
        );
    let model = Model::from_strs(&ron, urdf, flexarm_model::Sources { ron: "x", urdf: "y" }).unwrap();
    assert_eq!(model.damping(), &[0.0, 0.0]);
    assert_ne!(base.damping(), model.damping());
    let mut data = dy::Data::<f64>::new(&model);
    let mut x = dv(&[0.3, 0.8, 0.05]);
    let mut v = dv(&[1.0, -2.0, 3.0]);
    let energy = |data: &mut dy::Data<f64>, x: &DVector<f64>, v: &DVector<f64>| {
        dy::kinetic_energy(&model, data, x, v) + dy::potential_energy(&model, data, x)
    };
    let e0 = energy(&mut data, &x, &v);
    let mut worst: f64 = 0.0;
    // 10 s at h = 1 ms: 10 000 steps through swings of the whole arm and the fast spring mode.
    for _ in 0..10_000 {
        rk4_free(&model, &mut data, &mut x, &mut v, 1e-3);
        worst = worst.max((energy(&mut data, &x, &v) - e0).abs());
    }
    let swing = 200.0; // J: the arm's potential energy range is ~ m g l = 20 * 9.81 * 1
    assert!(worst < 1e-6 * swing, "energy drift {worst:e} J");
    // And the test can fail: with damping back on, energy is lost.
    let mut data_b = dy::Data::<f64>::new(&base);
    let (mut xb, mut vb) = (dv(&[0.3, 0.8, 0.05]), dv(&[1.0, -2.0, 3.0]));
    let eb0 = dy::kinetic_energy(&base, &mut data_b, &xb, &vb) + dy::potential_energy(&base, &mut data_b, &xb);
    for _ in 0..1000 {
        rk4_free(&base, &mut data_b, &mut xb, &mut vb, 1e-3);
    }
    let eb1 = dy::kinetic_energy(&base, &mut data_b, &xb, &vb) + dy::potential_energy(&base, &mut data_b, &xb);
    assert!(eb0 - eb1 > 1e-3, "damped arm must lose energy");
}

/// The cartesian model (2.5)-(2.6) reproduces the joint-space model (2.1): the same motion
/// satisfies both, with task accelerations from (2.4).
#[test]
fn cartesian_model_reproduces_joint_space_model() {
    for model in [
        flexarm_model::sample::bodur_sezer_2link(),
        flexarm_model::sample::puma560_flex(),
        flexarm_model::sample::puma560(),
        spatial_rpr(),
    ] {
        let (n, m, nv) = (model.n(), model.m(), model.nv());
        let mut data = dy::Data::<f64>::new(&model);
        for seed in 0..10 {
            let x = pseudo_random(seed, nv, 0.8) + DVector::from_fn(nv, |i, _| if i == 1 { 1.0 } else { 0.0 });
            let v = pseudo_random(seed + 1, nv, 1.0);
            let tau = pseudo_random(seed + 2, n, 30.0);
            let a = dy::forward_dynamics(&model, &mut data, &x, &v, &tau).clone();
            let J = dy::jacobian(&model, &mut data, &x).clone();
            let jdv = dy::jdot_v(&model, &mut data, &x, &v).clone();
            let pd = &J * &v;
            let pdd = &J * &a + &jdv;
            let cm = dy::cartesian_model(&model, &mut data, &x, &v, 1e8).expect("well conditioned").clone();
            let (ed, edd) = (v.rows(n, m).into_owned(), a.rows(n, m).into_owned());
            let lhs_p = &cm.A_pp * &pdd + &cm.A_pe * &edd + &cm.B_pp * &pd + &cm.B_pe * &ed + &cm.c_p;
            let eps = x.rows(n, m).into_owned();
            let ks = DVector::from_column_slice(model.stiffness());
            let kd = DVector::from_column_slice(model.spring_damping());
            let lhs_e = &cm.A_ep * &pdd + &cm.A_ee * &edd + &cm.c_e;
            let rhs_e = -(ks.component_mul(&eps) + kd.component_mul(&ed));
            let scale = 1.0 + tau.abs().max() + rhs_e.abs().max();
            assert!((lhs_p - &tau).abs().max() < 1e-9 * scale, "{}: first row of (2.5)", model.name());
            assert!((lhs_e - rhs_e).abs().max() < 1e-9 * scale, "{}: second row of (2.5)", model.name());
        }
    }
}

#[test]
fn cartesian_model_errors() {
    // Task dimension 3 != n = 2 is impossible for the shipped arms; planar_3r has (x, y, theta) = 3 = n,
    // so change the 2-link arm's task space to Position (3) with n = 2.
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let model =
        Model::from_strs(&ron.replace("PlanarXY", "Position"), urdf, flexarm_model::Sources { ron: "a", urdf: "b" })
            .unwrap();
    let mut data = dy::Data::<f64>::new(&model);
    let x = dv(&[0.1, 1.0, 0.0]);
    let err = dy::cartesian_model(&model, &mut data, &x, &x, 1e8).unwrap_err();
    assert!(matches!(err, dy::CartesianError::TaskDimension { dim: 3, n: 2, .. }), "{err}");
    // Outstretched arm: q2 = 0 and delta = 0 put the end point at the singular boundary.
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut data = dy::Data::<f64>::new(&model);
    let err = dy::cartesian_model(&model, &mut data, &dv(&[0.3, 0.0, 0.0]), &dv(&[0.0; 3]), 1e8).unwrap_err();
    assert!(matches!(err, dy::CartesianError::IllConditioned { .. }), "{err}");
    // Nearly singular: reports a large finite condition number.
    let err = dy::cartesian_model(&model, &mut data, &dv(&[0.3, 1e-7, 0.0]), &dv(&[0.0; 3]), 1e6).unwrap_err();
    match err {
        dy::CartesianError::IllConditioned { cond, max } => {
            assert!(cond.is_finite() && cond > max && cond > 1e6, "{cond}")
        }
        e => panic!("{e}"),
    }
    assert!(err.to_string().contains("condition number"));
    // And a good configuration passes, reporting a modest condition number.
    let cm = dy::cartesian_model(&model, &mut data, &dv(&[0.3, 1.2, 0.0]), &dv(&[0.0; 3]), 1e6).unwrap();
    assert!(cm.cond > 1.0 && cm.cond < 100.0, "{}", cm.cond);
}

/// The same code in f32 agrees with f64 to single precision.
#[test]
fn f32_matches_f64() {
    let model = flexarm_model::sample::puma560_flex();
    let nv = model.nv();
    let x = pseudo_random(5, nv, 1.0);
    let v = pseudo_random(6, nv, 1.0);
    let tau = pseudo_random(7, model.n(), 10.0);
    let mut d64 = dy::Data::<f64>::new(&model);
    let mut d32 = dy::Data::<f32>::new(&model);
    let a64 = dy::forward_dynamics(&model, &mut d64, &x, &v, &tau).clone();
    let a32 = dy::forward_dynamics(&model, &mut d32, &x.cast::<f32>(), &v.cast::<f32>(), &tau.cast::<f32>()).clone();
    let rel = (a32.cast::<f64>() - &a64).abs().max() / a64.abs().max();
    assert!(rel < 1e-3, "f32 vs f64 relative difference {rel:e}");
    assert!(rel > 0.0, "f32 really ran in single precision");
}

/// Fu's literal Lagrange-Euler equations (5.3-57)-(5.3-61) (4x4 transforms and pseudo-inertias,
/// built without the kernels' kinematics) equal CRBA and RNEA to 1e-10 on every shipped model and
/// on generated spatial chains, at seeded random states.
#[test]
fn lagrange_euler_equals_crba_and_rnea() {
    let mut models = shipped();
    for n in [1, 3, 6] {
        models.push(("spatial chain", flexarm_model::generate::spatial_chain(n, n.min(2)).unwrap()));
    }
    for (name, model) in &models {
        let nv = model.nv();
        let mut data = dy::Data::new(model);
        for seed in 0..3 {
            let x = pseudo_random(100 + seed, nv, 1.5);
            let v = pseudo_random(200 + seed, nv, 2.0);
            let (D, h, c) = dy::reference::lagrange_euler(model, &x, &v);
            let A = dy::inertia(model, &mut data, &x).clone_owned();
            let scale = 1.0 + A.abs().max();
            assert!(maxdiff(&D, &A) < 1e-10 * scale, "{name}: D vs CRBA {:.2e}", maxdiff(&D, &A));
            let bias = dy::bias(model, &mut data, &x, &v).clone_owned();
            let g = dy::gravity(model, &mut data, &x).clone_owned();
            let hc = &h + &c;
            let s = 1.0 + bias.abs().max();
            assert!(
                (&hc - &bias).abs().max() < 1e-10 * s,
                "{name}: h + c vs RNEA bias {:.2e}",
                (&hc - &bias).abs().max()
            );
            assert!((&c - &g).abs().max() < 1e-10 * s, "{name}: c vs gravity");
        }
    }
}
