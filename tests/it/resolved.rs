//! Fu's resolved motion control (§5.7): the weighted resolution (5.7-23) against its optimality
//! and null-space properties, the orientation error (5.7-28) against the rotation vector, the
//! error dynamics (5.7-32) of RMAC against the placed roots, the singularity handling, refusals.

use crate::common::*;
use crate::sim::load;
use flexarm_control::resolved_motion::Resolver;
use flexarm_control::{ControllerSpec, Desired, Measurement};
use flexarm_dynamics as dy;
use flexarm_dynamics::orientation::orientation_error;
use flexarm_sim::plant::Plant;
use flexarm_sim::{self as sim};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

fn puma_start() -> Vec<f64> {
    vec![0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2]
}

/// A seeded symmetric positive definite `n x n` weighting.
fn spd(seed: u64, n: usize) -> DMatrix<f64> {
    let B = DMatrix::from_column_slice(n, n, pseudo_random(seed, n * n, 1.0).as_slice());
    &B * B.transpose() + DMatrix::identity(n, n) * 0.5
}

/// (5.7-23) minimises `q_dot^T A q_dot` among the rates that make the hand rate: 1000 seeded
/// null-space perturbations never lower it; the projector's image is in the null space of `N`.
#[test]
fn weighted_resolution_is_the_minimum_and_the_projector_annihilates() {
    let model = flexarm_model::Model::from_file(sim_root().join("models/puma560_position.ron")).unwrap();
    let mut data = dy::Data::new(&model);
    let x = dv(&puma_start());
    let N = dy::jacobian(&model, &mut data, &x).clone_owned();
    assert_eq!((N.nrows(), N.ncols()), (3, 6));
    let A = spd(3, 6);
    let mut res = Resolver::new(3, 6, A.clone().try_inverse().unwrap(), 0.0);
    assert!(res.factor(&N));
    let xdot = dv(&[0.1, -0.2, 0.05]);
    let mut q_star = DVector::zeros(6);
    res.resolve(&N, &xdot, None, &mut q_star);
    assert!((&N * &q_star - &xdot).norm() < 1e-12, "the rates make the hand rate");
    let cost = |q: &DVector<f64>| (q.transpose() * &A * q)[0];
    let best = cost(&q_star);
    let mut null = DVector::zeros(6);
    let mut worst_null: f64 = 0.0;
    for k in 0..1000 {
        let z = pseudo_random(1000 + k, 6, 1.0);
        res.resolve(&N, &DVector::zeros(3), Some(&z), &mut null);
        worst_null = worst_null.max((&N * &null).norm());
        let q = &q_star + &null;
        assert!(cost(&q) >= best - 1e-12 * best, "perturbation {k} lowered the cost");
    }
    println!("min q_dot^T A q_dot = {best:.6}; max |N (I - N+ N) z| over 1000 z = {worst_null:.2e}");
    assert!(worst_null < 1e-12);
}

fn sim_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Integrating the null-space rates alone (RK4 of `q_dot = (I - N+ N) z`, `z = -k (q - q_rest)`)
/// moves the posture by at least 0.2 rad while the hand stays within 1e-6 m.
#[test]
fn null_space_motion_moves_the_posture_not_the_hand() {
    let model = flexarm_model::Model::from_file(sim_root().join("models/puma560_position.ron")).unwrap();
    let mut data = dy::Data::new(&model);
    let q0 = dv(&puma_start());
    let rest = dv(&[0.3, 0.6, 3.0, 1.0, 1.2, -0.6]);
    let mut res = Resolver::new(3, 6, DMatrix::identity(6, 6), 0.0);
    let zero = DVector::zeros(3);
    let mut rate = |q: &DVector<f64>, out: &mut DVector<f64>| {
        let N = dy::jacobian(&model, &mut data, q).clone_owned();
        assert!(res.factor(&N));
        let z = (&rest - q) * 2.0;
        res.resolve(&N, &zero, Some(&z), out);
    };
    let (h, steps) = (0.001, 2000);
    let mut q = q0.clone();
    let (mut k1, mut k2, mut k3, mut k4) = (DVector::zeros(6), DVector::zeros(6), DVector::zeros(6), DVector::zeros(6));
    for _ in 0..steps {
        rate(&q, &mut k1);
        rate(&(&q + &k1 * (h / 2.0)), &mut k2);
        rate(&(&q + &k2 * (h / 2.0)), &mut k3);
        rate(&(&q + &k3 * h), &mut k4);
        q += (&k1 + &k2 * 2.0 + &k3 * 2.0 + &k4) * (h / 6.0);
    }
    let p0 = dy::end_point(&model, &mut data, &q0).clone_owned();
    let p1 = dy::end_point(&model, &mut data, &q).clone_owned();
    let moved = (&q - &q0).amax();
    let hand = (&p1 - &p0).norm();
    println!("null-space motion over 2 s: posture moved {moved:.3} rad, hand {hand:.2e} m");
    assert!(moved >= 0.2 && hand < 1e-6);
}

/// (5.7-28) is the rotation-vector error to second order: `|e_o - R phi| = O(|phi|^3)` for
/// seeded small rotations `R^d = R exp([phi])`.
#[test]
fn orientation_error_is_the_rotation_vector_to_second_order() {
    for seed in 0..20 {
        let a = pseudo_random(50 + seed, 3, 1.0);
        let R = nalgebra::Rotation3::from_scaled_axis(Vector3::new(a[0], a[1], a[2]) * 2.0).into_inner();
        let dir = pseudo_random(80 + seed, 3, 1.0);
        let dir = Vector3::new(dir[0], dir[1], dir[2]).normalize();
        for eps in [1e-1, 1e-2, 1e-3] {
            let phi = dir * eps;
            let Rd: Matrix3<f64> = R * nalgebra::Rotation3::from_scaled_axis(phi).into_inner();
            let e = orientation_error(&R, &Rd);
            let err = (e - R * phi).norm();
            assert!(err <= 0.2 * eps * eps * eps + 1e-15, "seed {seed} eps {eps}: |e_o - R phi| = {err:e}");
        }
    }
}

/// A closed loop of a task-space controller on `model` from rest at `x0`, the task reference held at `pd`.
fn hold_task(
    model: &flexarm_model::Model,
    c: &mut dyn flexarm_control::Controller,
    x0: &[f64],
    pd: &DVector<f64>,
    T: f64,
    steps: usize,
) -> Vec<DVector<f64>> {
    let mut plant = Plant::new(model);
    plant.x.copy_from_slice(x0);
    let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
    let mut y = Measurement::zeros(n, m, dim);
    let mut xs = Vec::new();
    c.reset();
    for k in 0..steps {
        y.q.copy_from(&plant.x.rows(0, n));
        y.qdot.copy_from(&plant.v.rows(0, n));
        y.p.copy_from(plant.end_point());
        xs.push(plant.x.clone());
        let d = Desired::task(pd, pd, pd);
        let tau = c.step(k, &y, &d).clone_owned();
        plant.hold(&tau, T / 4.0, 4);
    }
    xs
}

fn fit_roots(e: &[f64], range: std::ops::Range<usize>, T: f64) -> (f64, f64) {
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in range {
        let (x1, x2, y) = (e[k], e[k - 1], e[k + 1]);
        a11 += x1 * x1;
        a12 += x1 * x2;
        a22 += x2 * x2;
        b1 += x1 * y;
        b2 += x2 * y;
    }
    let det = a11 * a22 - a12 * a12;
    let (c1, c2) = ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det);
    let disc = nalgebra::Complex::new(c1 * c1 + 4.0 * c2, 0.0).sqrt();
    let z1 = (nalgebra::Complex::new(c1, 0.0) + disc) / 2.0;
    let z2 = (nalgebra::Complex::new(c1, 0.0) - disc) / 2.0;
    let (s1, s2) = (z1.ln() / T, z2.ln() / T);
    // s^2 + k1 s + k2: k1 = -(s1 + s2), k2 = s1 s2.
    (-(s1 + s2).re, (s1 * s2).re)
}

/// RMAC on the exact PUMA 560 from a 1-cm, 2-degree start offset: each component of `e_p` and
/// `e_o` follows (5.7-32); the fitted `k_1`, `k_2` of `s^2 + k_1 s + k_2` are within 2 % of the
/// placed ones (`RmacConfig::critically_damped(10)`: `2 w`, `w^2`).
#[test]
fn rmac_errors_follow_5_7_32() {
    let model = flexarm_model::sample::puma560();
    let (w, T) = (10.0, 0.0005);
    // The gains from the named constructor: a double root at -w, which the fit below checks.
    let cfg = flexarm_control::resolved_motion::RmacConfig::critically_damped(w);
    let spec = ControllerSpec::from(flexarm_control::resolved_motion::RmacConfig {
        k1: cfg.k1,
        k2: cfg.k2,
        max_condition: cfg.max_condition,
    });
    let q0 = dv(&puma_start());
    let mut c = spec.build(&model, T, q0.as_slice()).unwrap();
    let mut data = dy::Data::new(&model);
    let pd = dy::end_point(&model, &mut data, &q0).clone_owned();
    // The start: the hand 1 cm and 2 degrees off, along a direction with every component non-zero.
    let J6 = dy::frame_jacobian(&model, &mut data, &q0).clone_owned();
    let lin = Vector3::new(0.01, -0.006, 0.008).normalize() * 0.01;
    let ang = Vector3::new(0.02, 0.025, -0.015).normalize() * 2f64.to_radians();
    let twist = DVector::from_column_slice(&[lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]);
    let dq = J6.lu().solve(&twist).unwrap();
    let x0 = &q0 - dq;
    let xs = hold_task(&model, c.as_mut(), x0.as_slice(), &pd, T, 1600);
    let R_d = flexarm_dynamics::orientation::ypr_rotation(&Vector3::new(pd[3], pd[4], pd[5]));
    let mut ep: Vec<Vec<f64>> = vec![Vec::new(); 3];
    let mut eo: Vec<Vec<f64>> = vec![Vec::new(); 3];
    for x in &xs {
        dy::forward_kinematics(&model, &mut data, x);
        let p = dy::end_point(&model, &mut data, x).clone_owned();
        let R = data.end_rot_world;
        let e_o = orientation_error(&R, &R_d);
        for r in 0..3 {
            ep[r].push(pd[r] - p[r]);
            eo[r].push(e_o[r]);
        }
    }
    let e0p = (0..3).map(|r| ep[r][0] * ep[r][0]).sum::<f64>().sqrt();
    let e0o = (0..3).map(|r| eo[r][0] * eo[r][0]).sum::<f64>().sqrt();
    println!("start offset: |e_p| = {:.4} m, |e_o| = {:.3} deg", e0p, e0o.to_degrees());
    for (label, e) in [("e_p", &ep), ("e_o", &eo)] {
        for (r, comp) in e.iter().enumerate() {
            let (k1, k2) = fit_roots(comp, 5..1200, T);
            println!("{label}[{r}]: fitted k1 = {k1:.3} (placed {}), k2 = {k2:.2} (placed {})", 2.0 * w, w * w);
            assert!((k1 / (2.0 * w) - 1.0).abs() < 0.02 && (k2 / (w * w) - 1.0).abs() < 0.02, "{label}[{r}]");
        }
    }
}

/// Approaching the PUMA's wrist singularity (theta_5 -> 0) RMRC reports degraded steps and the
/// condition number, never NaN; damped least squares keeps it usable.
#[test]
fn rmrc_at_the_wrist_singularity_degrades_without_nan() {
    let (mut sc, model) = load("puma560_rmrc");
    let from = puma_start();
    let mut to = from.clone();
    to[4] = 0.0;
    to[0] = 0.3;
    sc.trajectory.path = sim::Path::JointMove { from: from.clone(), to };
    for damping in [0.0, 0.02] {
        if let flexarm_control::spec::LawConfig::Rmrc(flexarm_control::resolved_motion::RmrcConfig {
            damping: d,
            max_condition,
            ..
        }) = &mut sc.controller.law
        {
            *d = damping;
            *max_condition = 1e6;
        }
        let tr = sim::run_scenario(&model, &sc).unwrap();
        assert!(tr.tau.iter().all(|v| v.is_finite()), "no NaN");
        let degraded = tr.degraded.iter().filter(|d| **d).count();
        let cond_max = tr.diag.iter().copied().fold(0.0, f64::max);
        let m = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
        println!(
            "damping {damping}: {degraded} degraded steps, max condition {cond_max:.2e}, max hand error {:.3e} m, diverged {}",
            m.max_pos_err_m, m.diverged
        );
        if damping == 0.0 {
            assert!(degraded > 0 && cond_max > 1e6, "the singularity is seen and reported");
        }
    }
}

/// Every bad resolved-motion parameter is refused naming the field.
#[test]
fn resolved_motion_refuses_bad_parameters_by_field() {
    let model = flexarm_model::sample::puma560();
    let seed = puma_start();
    let field = |spec: &ControllerSpec, model: &flexarm_model::Model, seed: &[f64]| match spec.build(model, 0.002, seed)
    {
        Err(flexarm_control::ControlError::BadField { field, .. }) => field,
        Err(e) => panic!("unexpected {e}"),
        Ok(_) => panic!("accepted {spec:?}"),
    };
    let rmrc = |weighting: Vec<Vec<f64>>| {
        ControllerSpec::from(flexarm_control::resolved_motion::RmrcConfig {
            weighting,
            damping: 0.0,
            feedback: Default::default(),
            null_space: Default::default(),
            servo_pole: -20.0,
            max_condition: 1e8,
        })
    };
    let mut not_spd = vec![vec![0.0; 6]; 6];
    for i in 0..6 {
        not_spd[i][i] = 1.0;
    }
    not_spd[0][1] = 0.5;
    assert_eq!(field(&rmrc(not_spd.clone()), &model, &seed), "controller.weighting", "not symmetric");
    not_spd[1][0] = 0.5;
    not_spd[2][2] = -1.0;
    assert_eq!(field(&rmrc(not_spd), &model, &seed), "controller.weighting", "not positive definite");
    // Rank-deficient N at the start: the wrist singularity theta_5 = 0.
    let mut singular = seed.clone();
    singular[4] = 0.0;
    assert_eq!(field(&rmrc(vec![]), &model, &singular), "ik_seed");
    // Task dimension above the joints: a 2-joint arm asked for (x, y, theta).
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let ron = ron.replace("task_space: PlanarXY", "task_space: PlanarXYTheta");
    let over =
        flexarm_model::Model::from_strs(&ron, urdf, flexarm_model::Sources { ron: "x.ron", urdf: "x.urdf" }).unwrap();
    assert_eq!(field(&rmrc(vec![]), &over, &[0.0, 1.0]), "controller");
    let rmac = |k1: f64, k2: f64| {
        ControllerSpec::from(flexarm_control::resolved_motion::RmacConfig { k1, k2, max_condition: 1e8 })
    };
    assert_eq!(field(&rmac(0.0, 100.0), &model, &seed), "controller.k1");
    assert_eq!(field(&rmac(20.0, -1.0), &model, &seed), "controller.k2");
    let redundant = flexarm_model::Model::from_file(sim_root().join("models/puma560_position.ron")).unwrap();
    assert_eq!(field(&rmac(20.0, 100.0), &redundant, &seed), "controller", "RMAC needs a square task");
}

/// A yaw-pitch-roll path through beta = +-90 deg, where (5.7-7) is singular, is refused at load,
/// naming the trajectory and the time; the shipped PUMA moves stay clear of it.
#[test]
fn a_path_through_the_pitch_singularity_is_refused_at_load() {
    let (mut sc, model) = load("puma560_rmac");
    assert!(sc.validate(&model).is_ok());
    sc.trajectory.path =
        sim::Path::Line { from: vec![0.6, -0.15, 0.0, 0.2, 0.0, 0.3], to: vec![0.6, -0.15, 0.0, 0.2, 1.8, 0.3] };
    match sc.validate(&model) {
        Err(sim::SimError::BadField { field, reason }) => {
            assert_eq!(field, "trajectory");
            assert!(reason.contains("beta") && reason.contains("t = "), "{reason}");
        }
        other => panic!("accepted a path through beta = 90 deg: {other:?}"),
    }
}

/// The wrist sensor, checked against forces written down by hand: at rest under its own weight a
/// load reads its weight held up (and its moment about the end point); pressed statically into a
/// plane with no load, the sensor reads `-f_env`.
#[test]
fn the_wrist_sensor_reads_the_load_weight_and_the_contact() {
    use flexarm_sim::contact::{Environment, Load};
    let base = flexarm_model::sample::puma560();
    let (m, c) = (2.5, Vector3::new(0.01, -0.02, 0.05));
    let model = base.with_payload(m, c, Matrix3::from_diagonal(&Vector3::new(0.002, 0.002, 0.001))).unwrap();
    let load = Load { mass: m, com: c, inertia: Matrix3::from_diagonal(&Vector3::new(0.002, 0.002, 0.001)) };
    let mut plant = Plant::new(&model);
    plant.x.copy_from_slice(&puma_start());
    let mut data = dy::Data::new(&model);
    let g_tau = dy::gravity(&model, &mut data, &plant.x).clone_owned();
    let mut w = [0.0; 6];
    plant.wrench(&g_tau, &load, &mut w);
    dy::forward_kinematics(&model, &mut data, &plant.x);
    let R = data.end_rot_world;
    let g = Vector3::new(0.0, 0.0, -9.81);
    let f_expect = R.transpose() * (-g * m);
    let m_expect = c.cross(&f_expect);
    let got_f = Vector3::new(w[0], w[1], w[2]);
    let got_m = Vector3::new(w[3], w[4], w[5]);
    println!("at rest: sensor F {got_f:?}, expected {f_expect:?}; M {got_m:?}, expected {m_expect:?}");
    assert!((got_f - f_expect).norm() < 1e-9 && (got_m - m_expect).norm() < 1e-9);
    assert!((got_f.norm() - m * 9.81).abs() < 1e-9, "the weight");
    // Static contact, no load: the end point 3 mm into a plane, the torques balancing gravity and the contact.
    let mut plant = Plant::new(&base);
    plant.x.copy_from_slice(&puma_start());
    let p = dy::end_point(&base, &mut data, &plant.x).clone_owned();
    let env = Environment { point: (0.0, 0.0, p[2] + 0.003), normal: (0.0, 0.0, 1.0), stiffness: 2e4, damping: 50.0 };
    plant.environment = Some(env.clone());
    let f_env = plant.contact_force();
    assert!((f_env - Vector3::new(0.0, 0.0, 60.0)).norm() < 1e-9, "k_e d = 2e4 x 3 mm");
    let J = dy::frame_jacobian(&base, &mut data, &plant.x).clone_owned();
    let grav = dy::gravity(&base, &mut data, &plant.x).clone_owned();
    let tau = DVector::from_iterator(
        6,
        (0..6).map(|c| grav[c] - (J[(0, c)] * f_env.x + J[(1, c)] * f_env.y + J[(2, c)] * f_env.z)),
    );
    plant.wrench(&tau, &Load::default(), &mut w);
    dy::forward_kinematics(&base, &mut data, &plant.x);
    let expect = data.end_rot_world.transpose() * (-f_env);
    println!("static contact: sensor F {:?}, expected {expect:?}", &w[..3]);
    assert!((Vector3::new(w[0], w[1], w[2]) - expect).norm() < 1e-8);
    assert!(w[3..].iter().all(|v| v.abs() < 1e-9), "no moment from a force at the end point");
}

/// Free motion: force convergence (5.7-45) restores the tracking that plain (5.7-44) loses on a
/// loaded PUMA (the arm's own weight is not in (5.7-44)).
#[test]
fn force_convergence_restores_free_motion() {
    let (sc, model) = load("puma560_rmfc");
    let (plain, _) = load("puma560_rmfc_plain");
    let a = sim::run_scenario(&model, &sc).unwrap();
    let b = sim::run_scenario(&model, &plain).unwrap();
    let end = |tr: &sim::Trace| (0..3).map(|i| tr.error(tr.len() - 1, i).powi(2)).sum::<f64>().sqrt();
    let ma = sim::RunMetrics::of(&a, &sc.trajectory, model.task_space());
    let mb = sim::RunMetrics::of(&b, &plain.trajectory, model.task_space());
    println!(
        "RMFC, 2-kg load: final hand error {:.2e} m with convergence, {:.2e} m plain; max {:.2e} / {:.2e} m",
        end(&a),
        end(&b),
        ma.max_pos_err_m,
        mb.max_pos_err_m
    );
    assert!(a.divergence.is_none() && end(&a) < 0.1 * end(&b), "a factor of ten at least");
}

/// Contact (an extension): 20 N pressed on the plane converges within 2 % without losing contact
/// (over 0.5-2 s); the settling time, the error at the end of the 3-s run and the force error for
/// k_e from 1e4 to 1e5 N/m are reported.
#[test]
fn rmfc_presses_the_commanded_force() {
    let (sc, model) = load("puma560_rmfc_contact");
    for k_e in [1e4, 3e4, 1e5] {
        let mut sc = sc.clone();
        if let Some(e) = &mut sc.environment {
            e.stiffness = k_e;
        }
        let tr = sim::run_scenario(&model, &sc).unwrap();
        let f: Vec<f64> = (0..tr.len()).map(|k| tr.contact_force[k * 3 + 2]).collect();
        let lost = f.iter().skip(1).filter(|v| **v <= 0.0).count();
        let window = |t0: f64, t1: f64| {
            (0..tr.len())
                .filter(|&k| tr.t[k] >= t0 && tr.t[k] <= t1)
                .map(|k| (f[k] - 20.0).abs() / 20.0)
                .fold(0.0, f64::max)
        };
        let settle = (0..tr.len())
            .find(|&k| (k..tr.len()).filter(|&j| tr.t[j] <= 2.0).all(|j| (f[j] - 20.0).abs() <= 0.4))
            .map_or(f64::NAN, |k| tr.t[k]);
        let (mid, late) = (window(0.5, 2.0), window(2.0, 3.0));
        println!(
            "k_e = {k_e:.0e} N/m: within 2 % of 20 N from {settle:.3} s to 2 s; max error {:.2} % over 0.5-2 s, {:.2} % over 2-3 s; {lost} samples out of contact; diverged {:?}",
            mid * 100.0,
            late * 100.0,
            tr.divergence.as_ref().map(|d| d.t)
        );
        if k_e == 1e4 {
            assert!(tr.divergence.is_none() && lost == 0 && mid < 0.02, "converges without losing contact");
        }
    }
}

/// Bad force-control parameters and scenarios are refused by field.
#[test]
fn rmfc_refuses_bad_parameters_and_scenarios() {
    let (sc, model) = load("puma560_rmfc");
    let field = |spec: &ControllerSpec| match spec.build(&model, sc.T, &sc.seed(&model)) {
        Err(flexarm_control::ControlError::BadField { field, .. }) => field,
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    };
    let edit = |f: &dyn Fn(&mut ControllerSpec)| {
        let mut s = sc.controller.clone();
        f(&mut s);
        field(&s)
    };
    use flexarm_control::resolved_motion::ForceConvergence;
    assert_eq!(
        edit(&|s| if let flexarm_control::spec::LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig {
            mass,
            ..
        }) = &mut s.law
        {
            *mass = 0.0
        }),
        "controller.mass"
    );
    assert_eq!(
        edit(&|s| if let flexarm_control::spec::LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig {
            inertia,
            ..
        }) = &mut s.law
        {
            inertia[1] = -1.0
        }),
        "controller.inertia"
    );
    assert_eq!(
        edit(&|s| if let flexarm_control::spec::LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig {
            kp,
            ..
        }) = &mut s.law
        {
            *kp = 0.0
        }),
        "controller.kp"
    );
    assert_eq!(
        edit(&|s| if let flexarm_control::spec::LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig {
            convergence,
            ..
        }) = &mut s.law
        {
            *convergence = Some(ForceConvergence { threshold: -1.0, iterations: 1 })
        }),
        "controller.convergence.threshold"
    );
    assert_eq!(
        edit(&|s| if let flexarm_control::spec::LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig {
            convergence,
            ..
        }) = &mut s.law
        {
            *convergence = Some(ForceConvergence { threshold: 0.1, iterations: 0 })
        }),
        "controller.convergence.iterations"
    );
    // A force scenario without its sensor, a contact scenario without its environment, k_e <= 0.
    let mut no_sensor = sc.clone();
    no_sensor.force_sensor = None;
    assert!(
        matches!(sim::run_scenario(&model, &no_sensor), Err(sim::SimError::BadField { field, .. }) if field == "force_sensor")
    );
    let (contact, cmodel) = load("puma560_rmfc_contact");
    let mut no_env = contact.clone();
    no_env.environment = None;
    assert!(
        matches!(sim::run_scenario(&cmodel, &no_env), Err(sim::SimError::BadField { field, .. }) if field == "environment")
    );
    let mut soft = contact.clone();
    if let Some(e) = &mut soft.environment {
        e.stiffness = 0.0;
    }
    assert!(matches!(soft.validate(&cmodel), Err(sim::SimError::BadField { field, .. }) if field == "environment"));
}

/// Hand-frame rates (5.7-24), (5.7-25): resolving `N^-1 diag(R, R) h_x_dot` moves the hand with
/// the twist `h_x_dot` in hand axes (checked by finite differences of the pose).
#[test]
fn hand_frame_rates_move_the_hand_in_hand_axes() {
    use flexarm_dynamics::orientation::hand_to_base;
    let model = flexarm_model::sample::puma560();
    let mut data = dy::Data::new(&model);
    let q = dv(&puma_start());
    let N = dy::frame_jacobian(&model, &mut data, &q).clone_owned();
    let R = data.end_rot_world;
    let p0 = data.end_pos;
    let hand = nalgebra::Vector6::new(0.02, -0.01, 0.03, 0.1, -0.2, 0.05);
    let base = hand_to_base(&R, &hand);
    let qdot = N.lu().solve(&DVector::from_column_slice(base.as_slice())).unwrap();
    let h = 1e-6;
    let q1 = &q + &qdot * h;
    dy::forward_kinematics(&model, &mut data, &q1);
    let (p1, R1) = (data.end_pos, data.end_rot_world);
    let v_hand = R.transpose() * (p1 - p0) / h;
    let dR = R.transpose() * R1;
    let w_hand = Vector3::new(dR[(2, 1)] - dR[(1, 2)], dR[(0, 2)] - dR[(2, 0)], dR[(1, 0)] - dR[(0, 1)]) / (2.0 * h);
    let err = (v_hand - Vector3::new(hand[0], hand[1], hand[2])).norm()
        + (w_hand - Vector3::new(hand[3], hand[4], hand[5])).norm();
    assert!(err < 1e-5, "the hand moves with the commanded hand-frame twist: {err:e}");
}

/// RMAC's feedforward along a moving orientation: on `puma560_rmac` (the exact model, a 2-s
/// quintic joint move that turns every yaw-pitch-roll angle), started on the path, the hand
/// follows the resolved task path within 0.1 mm and 0.01 degree: the desired angular velocity and
/// acceleration (5.7-6) are formed from the path's Euler-angle differences (a wrong rate or
/// acceleration of any one angle shows at once).
#[test]
fn rmac_follows_a_moving_orientation_with_its_feedforward() {
    let (sc, model) = crate::sim::load("puma560_rmac");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none());
    let worst = |i: usize| (0..tr.len()).map(|k| tr.error(k, i).abs()).fold(0.0, f64::max);
    let (pos, ang) = ((0..3).map(worst).fold(0.0, f64::max), (3..6).map(worst).fold(0.0, f64::max));
    println!("max position error {:.3e} m, max angle error {:.3e} deg", pos, ang.to_degrees());
    let dim = tr.pd.len() / tr.len();
    for i in 3..6 {
        let moved = (tr.pd[(tr.len() - 1) * dim + i] - tr.pd[i]).abs();
        println!("angle {i}: moved {moved:.3} rad");
        assert!(moved > 0.05, "angle {i} moves along the path");
    }
    assert!(pos < 1e-4 && ang.to_degrees() < 0.01, "{pos} m, {} deg", ang.to_degrees());
}
