//! Inverse kinematics, the contact form of forward dynamics, the algorithm choice, the cartesian
//! model's condition number and the potential energy, each against an independent computation.

use crate::{self as dy, Data, ForwardAlgorithm, IkError, IkOptions, IkWorkspace};
use flexarm_model::fixtures::*;
use flexarm_model::{beam::BeamRule, generate, sample};
use nalgebra::{DMatrix, DVector};

/// Newton's IK on the planar 2R arm (l = 1, 0.8): from a seed 0.3 rad off, it returns the `q` whose
/// end point is the target (computed by FK from a known `q`), on the seed's branch, in a few
/// iterations; from the solution itself in none; a step limit makes it take more; an iteration
/// limit and an unreachable target are refused naming the target; a stretched seed is singular;
/// planar_3r_xy's 2-D task with 3 joints is the wrong dimension.
#[test]
fn newton_ik_finds_the_known_solution_and_refuses_what_it_cannot() {
    let model = planar_2r(1.0, 0.8, 2.0, 1.0);
    let mut d = Data::<f64>::new(&model);
    let mut ws = IkWorkspace::new(&model);
    let opts = IkOptions::standard();
    for seed in 0..6u64 {
        let q = pseudo_random(seed, 2, 1.2) + dv(&[0.0, 1.5]);
        let target = dy::end_point(&model, &mut d, &q).clone();
        let mut x = &q + pseudo_random(seed + 50, 2, 0.3);
        let it = dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut x, &opts).unwrap();
        assert!((2..=8).contains(&it), "Newton converges in a few iterations: {it}");
        assert!((&x - &q).amax() < 1e-9, "the seed's branch: {x} vs {q}");
        let p = dy::end_point(&model, &mut d, &x).clone();
        assert!((&p - &target).norm() < 1e-12);
        // From the solution: no iteration.
        let mut at = q.clone();
        assert_eq!(dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut at, &opts), Ok(0));
        // Steps of at most 0.01: the 0.3-rad correction takes at least 20 of them.
        let mut slow = &q + pseudo_random(seed + 50, 2, 0.3);
        let small = IkOptions { max_step: 0.01, max_iter: 500, ..opts };
        let start_gap = (&slow - &q).norm();
        let it = dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut slow, &small).unwrap();
        let full = (start_gap / 0.01).floor();
        assert!(it as f64 >= full && it as f64 <= full + 8.0, "{it} steps of 0.01 for a gap of {start_gap}");
        assert!((&slow - &q).amax() < 1e-9);
        // Two iterations are not enough from 0.3 rad away.
        let mut short = &q + pseudo_random(seed + 50, 2, 0.3);
        match dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut short, &IkOptions { max_iter: 2, ..opts }) {
            Err(IkError::OutOfReach { target: t, residual, iterations }) => {
                assert_eq!(iterations, 2);
                assert!(residual > 1e-12 && residual.is_finite());
                assert_eq!(t.as_slice(), target.as_slice());
            }
            other => panic!("{other:?}"),
        }
    }
    // A tolerance of zero is raised to what f64 resolves (64 ulps of the target): still solved.
    let q = dv(&[0.4, 1.2]);
    let target = dy::end_point(&model, &mut d, &q).clone();
    let mut x = dv(&[0.6, 1.0]);
    dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut x, &IkOptions { tol: 0.0, ..opts }).unwrap();
    assert!((&x - &q).amax() < 1e-12);
    // The floor scales with the target: an arm a thousand times larger, and a target 1e-3 from the
    // base of an arm with equal links (where the residual cannot fall below rounding of size-1 terms).
    let big = planar_2r(1000.0, 800.0, 2.0, 1.0);
    let mut db = Data::<f64>::new(&big);
    let mut wb = IkWorkspace::new(&big);
    // (A target that FK did not produce: no state reproduces it to the last bit.)
    let tb = dv(&[700.3, 900.7]);
    let mut x = dv(&[0.4, 1.2]);
    dy::inverse_kinematics(&big, &mut db, &mut wb, &tb, &mut x, &IkOptions { tol: 0.0, ..opts }).unwrap();
    assert!((dy::end_point(&big, &mut db, &x).clone() - &tb).norm() < 1e-10);
    let equal = planar_2r(1.0, 1.0, 2.0, 1.0);
    let mut de = Data::<f64>::new(&equal);
    let mut we = IkWorkspace::new(&equal);
    let mut x = dv(&[0.3, 3.1]);
    let near = dv(&[1e-3, 0.0]);
    dy::inverse_kinematics(&equal, &mut de, &mut we, &near, &mut x, &IkOptions { tol: 0.0, ..opts }).unwrap();
    assert!((dy::end_point(&equal, &mut de, &x).clone() - &near).norm() < 1e-13);
    // A NaN target: refused at once, the state untouched.
    let mut x = dv(&[0.6, 1.0]);
    let e = dy::inverse_kinematics(&model, &mut d, &mut ws, &dv(&[f64::NAN, 0.5]), &mut x, &opts).unwrap_err();
    assert!(matches!(e, IkError::OutOfReach { iterations: _, .. }), "{e}");
    assert_eq!(x, dv(&[0.6, 1.0]));
    // A condition bound below J_q's 1-norm condition at the seed: refused, reporting that number.
    let J = dy::jacobian(&model, &mut d, &dv(&[0.6, 1.0])).clone();
    let Jq: DMatrix<f64> = J.columns(0, 2).into_owned();
    let one = |M: &DMatrix<f64>| (0..M.ncols()).map(|c| M.column(c).abs().sum()).fold(0.0, f64::max);
    let cond = one(&Jq) * one(&Jq.clone().try_inverse().unwrap());
    let mut x = dv(&[0.6, 1.0]);
    match dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut x, &IkOptions { max_cond: 0.9 * cond, ..opts })
    {
        Err(IkError::Singular { cond: c, .. }) => assert!((c - cond).abs() < 1e-9 * cond, "{c} vs {cond}"),
        other => panic!("{other:?}"),
    }
    // Out of reach (the arm reaches 1.8): refused, the message names the target.
    let far = dv(&[2.5, 0.3]);
    let mut x = dv(&[0.2, 0.9]);
    let e = dy::inverse_kinematics(&model, &mut d, &mut ws, &far, &mut x, &opts).unwrap_err();
    assert!(matches!(e, IkError::OutOfReach { .. } | IkError::Singular { .. }), "{e}");
    assert!(e.to_string().contains("[2.5, 0.3]"), "{e}");
    // Stretched (q2 = 0): J_q is singular.
    let mut x = dv(&[0.3, 0.0]);
    let e = dy::inverse_kinematics(&model, &mut d, &mut ws, &dv(&[1.0, 0.5]), &mut x, &opts).unwrap_err();
    assert!(matches!(e, IkError::Singular { .. }), "{e}");
    // A planar task (dimension 2) with n = 3.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let r3 = flexarm_model::Model::from_file(dir.join("planar_3r_xy.ron")).unwrap();
    let mut dp = Data::<f64>::new(&r3);
    let mut wp = IkWorkspace::new(&r3);
    let mut x = DVector::zeros(r3.nv());
    let e = dy::inverse_kinematics(&r3, &mut dp, &mut wp, &dv(&[0.5, 0.1]), &mut x, &opts).unwrap_err();
    assert_eq!(e, IkError::TaskDimension { dim: 2, n: 3 });
}

/// With springs: the deflections are held at their value, only `q` moves.
#[test]
fn ik_holds_the_deflections() {
    let model = sample::bodur_sezer_2link();
    let mut d = Data::<f64>::new(&model);
    let mut ws = IkWorkspace::new(&model);
    let truth = dv(&[0.4, 1.1, 0.02]);
    let target = dy::end_point(&model, &mut d, &truth).clone();
    let mut x = dv(&[0.5, 1.0, 0.02]);
    dy::inverse_kinematics(&model, &mut d, &mut ws, &target, &mut x, &IkOptions::standard()).unwrap();
    assert!((&x - &truth).amax() < 1e-9, "{x}");
}

/// `forward_dynamics_ext` is `forward_dynamics` plus `A^-1 f_ext` (nalgebra's LU of the mass matrix).
#[test]
fn an_external_force_adds_its_acceleration() {
    for model in [sample::bodur_sezer_2link(), sample::puma560_flex(), spatial_rpr()] {
        let (n, nv) = (model.n(), model.nv());
        let mut d = Data::<f64>::new(&model);
        for seed in 0..3u64 {
            let (x, v) = (pseudo_random(seed, nv, 0.5), pseudo_random(seed + 1, nv, 1.0));
            let tau = pseudo_random(seed + 2, n, 3.0);
            let f = pseudo_random(seed + 3, nv, 4.0);
            let plain = dy::forward_dynamics(&model, &mut d, &x, &v, &tau).clone();
            let A = dy::inertia(&model, &mut d, &x).clone();
            let expect = &plain + A.lu().solve(&f).unwrap();
            let got = dy::forward_dynamics_ext(&model, &mut d, &x, &v, &tau, &f).clone();
            assert!((&got - &expect).amax() < 1e-11 * (1.0 + expect.amax()), "{got} vs {expect}");
        }
    }
}

/// `Auto` takes CRBA + Cholesky below the crossover and ABA from it on.
#[test]
fn auto_resolves_by_size() {
    let small = sample::bodur_sezer_2link();
    let big = generate::beam_on_hub(32, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap();
    assert_eq!(ForwardAlgorithm::Auto.resolve(&small), ForwardAlgorithm::Crba);
    assert_eq!(ForwardAlgorithm::Auto.resolve(&big), ForwardAlgorithm::Aba);
    assert_eq!(ForwardAlgorithm::Crba.resolve(&big), ForwardAlgorithm::Crba);
    assert_eq!(ForwardAlgorithm::Aba.resolve(&small), ForwardAlgorithm::Aba);
    let edge =
        generate::beam_on_hub(ForwardAlgorithm::CROSSOVER - 1, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap();
    assert_eq!(edge.nv(), ForwardAlgorithm::CROSSOVER, "hub + N segments");
    assert_eq!(ForwardAlgorithm::Auto.resolve(&edge), ForwardAlgorithm::Aba);
}

/// The cartesian model's condition number is the 1-norm condition of `J_q` (nalgebra's inverse).
#[test]
fn the_cartesian_condition_number_is_the_one_norm_condition() {
    let model = sample::bodur_sezer_2link();
    let mut d = Data::<f64>::new(&model);
    let x = dv(&[0.4, 1.1, 0.02]);
    let v = dv(&[0.1, -0.2, 0.3]);
    let J = dy::jacobian(&model, &mut d, &x).clone();
    let Jq: DMatrix<f64> = J.columns(0, model.n()).into_owned();
    let one = |M: &DMatrix<f64>| (0..M.ncols()).map(|c| M.column(c).abs().sum()).fold(0.0, f64::max);
    let expect = one(&Jq) * one(&Jq.clone().try_inverse().unwrap());
    let cm = dy::cartesian_model(&model, &mut d, &x, &v, 1e8).unwrap();
    assert!((cm.cond - expect).abs() < 1e-10 * expect, "{} vs {expect}", cm.cond);
    // And a bound below it is refused.
    assert!(dy::cartesian_model(&model, &mut d, &x, &v, 0.5 * expect).is_err());
}

/// Potential energy by hand on the planar 2R arm (gravity -y, uniform rods) and with a spring.
#[test]
fn potential_energy_by_hand() {
    let model = planar_2r(1.0, 0.8, 2.0, 1.0);
    let mut d = Data::<f64>::new(&model);
    let (q1, q2) = (0.3_f64, 0.7_f64);
    let y1 = 0.5 * q1.sin();
    let y2 = q1.sin() + 0.4 * (q1 + q2).sin();
    let expect = 9.81 * (2.0 * y1 + 1.0 * y2);
    let u = dy::potential_energy(&model, &mut d, &dv(&[q1, q2]));
    assert!((u - expect).abs() < 1e-12, "{u} vs {expect}");
    // The spring adds 1/2 K_s delta^2 (the same pose with and without a deflection differs by
    // the gravity of the deflected link and the spring; the spring part alone at zero gravity).
    let arm = sample::bodur_sezer_2link();
    let mut d = Data::<f64>::new(&arm);
    let ks = arm.stiffness()[0];
    let (a, b) = (
        dy::potential_energy(&arm, &mut d, &dv(&[0.0, 0.0, 0.0])),
        dy::potential_energy(&arm, &mut d, &dv(&[0.0, 0.0, 0.1])),
    );
    let g_part = {
        // Gravity's part of the change, from the world centres of mass.
        dy::forward_kinematics(&arm, &mut d, &dv(&[0.0, 0.0, 0.1]));
        let g1: f64 = (0..d.bodies.len())
            .map(|i| d.bodies[i].mass * -d.gravity.dot(&(d.p_world[i] + d.R_world[i] * d.bodies[i].com)))
            .sum();
        dy::forward_kinematics(&arm, &mut d, &dv(&[0.0, 0.0, 0.0]));
        let g0: f64 = (0..d.bodies.len())
            .map(|i| d.bodies[i].mass * -d.gravity.dot(&(d.p_world[i] + d.R_world[i] * d.bodies[i].com)))
            .sum();
        g1 - g0
    };
    assert!(((b - a) - g_part - 0.5 * ks * 0.01).abs() < 1e-9, "{} vs {}", b - a, g_part + 0.5 * ks * 0.01);
    // Several springs, each with its own deflection: without gravity the energy is 1/2 sum K delta^2.
    let beam = generate::beam_on_hub(3, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap();
    assert_eq!(beam.m(), 3);
    let mut d = Data::<f64>::new(&beam);
    let x = dv(&[0.0, 0.1, -0.05, 0.02]);
    let springs: f64 = (0..3).map(|k| 0.5 * beam.stiffness()[k] * x[1 + k] * x[1 + k]).sum();
    dy::forward_kinematics(&beam, &mut d, &x);
    let gravity: f64 = (0..d.bodies.len())
        .map(|i| d.bodies[i].mass * -d.gravity.dot(&(d.p_world[i] + d.R_world[i] * d.bodies[i].com)))
        .sum();
    let u = dy::potential_energy(&beam, &mut d, &x);
    assert!((u - gravity - springs).abs() < 1e-12 * (1.0 + springs), "{u} vs {} + {springs}", gravity);
}

/// `forward_dynamics_with` runs the algorithm `resolve` names: its operation count (the counting
/// scalar) is that algorithm's, not the other's.
#[test]
fn auto_runs_the_resolved_algorithm() {
    use flexarm_opcount::{Counted, measure};
    let small = sample::bodur_sezer_2link();
    let big = generate::beam_on_hub(32, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap();
    for m in [&small, &big] {
        let mut d = Data::<Counted>::new(m);
        let x = pseudo_random(1, m.nv(), 0.3).map(Counted);
        let v = pseudo_random(2, m.nv(), 0.3).map(Counted);
        let u = pseudo_random(3, m.n(), 1.0).map(Counted);
        let mut count = |a: ForwardAlgorithm| {
            let (ops, _) = measure(|| {
                dy::forward_dynamics_with(m, &mut d, &x, &v, &u, a);
            });
            ops
        };
        let (auto, crba, aba) =
            (count(ForwardAlgorithm::Auto), count(ForwardAlgorithm::Crba), count(ForwardAlgorithm::Aba));
        // Each named algorithm is the kernel of that name.
        let (direct_crba, _) = measure(|| {
            dy::forward_dynamics(m, &mut d, &x, &v, &u);
        });
        let (direct_aba, _) = measure(|| {
            dy::aba(m, &mut d, &x, &v, &u);
        });
        assert_eq!((crba, aba), (direct_crba, direct_aba), "nv = {}", m.nv());
        assert_ne!(crba, aba);
        let expect = if ForwardAlgorithm::Auto.resolve(m) == ForwardAlgorithm::Aba { aba } else { crba };
        assert_eq!(auto, expect, "nv = {}", m.nv());
    }
}
