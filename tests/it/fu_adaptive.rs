//! Fu's adaptive joint controllers (§§5.8.1-5.8.2): MRAC over repeated moves with a payload
//! switched on, and AR self-tuning's estimates against the exact discretisation of a joint.

use crate::sim::load;
use flexarm_control::fu_adaptive::{ArSelfTuningConfig, MracConfig};
use flexarm_control::spec::LawConfig;
use flexarm_control::{ControllerSpec, Desired, JointDesired, Law, Measurement};
use flexarm_model::{Model, Sources};
use flexarm_sim::plant::Plant;
use flexarm_sim::{self as sim};
use nalgebra::DVector;

/// Quintic rest-to-rest from `a` to `b` over `d` seconds: `(q, q_dot, q_ddot)` at `t`.
fn quintic(a: f64, b: f64, d: f64, t: f64) -> (f64, f64, f64) {
    let s = (t / d).clamp(0.0, 1.0);
    let (p, v, acc) = (
        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
        (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / d,
        (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (d * d),
    );
    (a + (b - a) * p, (b - a) * v, (b - a) * acc)
}

struct Cycles {
    rms: Vec<f64>,
    cost: Vec<f64>,
    alpha_end: Vec<Vec<f64>>,
}

/// MRAC on `puma560_3j`: `cycles` repetitions of the move there and back (`leg` seconds each),
/// the 2.27-kg payload (the seed's 5 lb) switched on after `switch_after` cycles.
fn mrac_cycles(leg: f64, cycles: usize, switch_after: usize) -> Cycles {
    let (sc, model) = load("puma560_3j_mrac");
    let heavy = model.with_payload(2.27, nalgebra::Vector3::zeros(), nalgebra::Matrix3::zeros()).unwrap();
    let T = sc.T;
    let mut c = sc.controller.build(&model, T, &sc.seed(&model)).unwrap();
    let (a, b) = (
        [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI],
        [0.8, std::f64::consts::FRAC_PI_4 + 0.4, std::f64::consts::PI - 0.6],
    );
    let mut plant = Plant::new(&model);
    plant.x.copy_from_slice(&a);
    let mut y = Measurement::zeros(3, 0, 3);
    let pd = DVector::zeros(3);
    let mut j = JointDesired::zeros(3);
    let per_leg = (leg / T).round() as usize;
    let n = 3;
    let mut out = Cycles { rms: Vec::new(), cost: Vec::new(), alpha_end: Vec::new() };
    let mut k = 0;
    c.reset();
    for cycle in 0..cycles {
        if cycle == switch_after {
            let mut p = Plant::new(&heavy);
            p.x.copy_from(&plant.x);
            p.v.copy_from(&plant.v);
            plant = p;
        }
        let (mut se, mut sj, mut count) = (0.0, 0.0, 0);
        for leg_i in 0..2 {
            let (from, to) = if leg_i == 0 { (a, b) } else { (b, a) };
            for s in 0..per_leg {
                let t = s as f64 * T;
                for i in 0..n {
                    let (q, qd, qdd) = quintic(from[i], to[i], leg, t);
                    j.now[i] = q;
                    j.qd[i] = qd;
                    j.qdd[i] = qdd;
                    j.next[i] = quintic(from[i], to[i], leg, t + T).0;
                    j.prev[i] = quintic(from[i], to[i], leg, t - T).0;
                }
                y.q.copy_from(&plant.x.rows(0, n));
                y.qdot.copy_from(&plant.v.rows(0, n));
                let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
                let tau = c.step(k, &y, &d).clone_owned();
                let dg = c.diagnostics();
                for i in 0..n {
                    let e = dg[2 * n + i] - plant.x[i];
                    se += e * e;
                    sj += 0.5 * dg[3 * n + i] * dg[3 * n + i];
                }
                count += n;
                plant.hold(&tau, sc.h, 4);
                k += 1;
            }
        }
        out.rms.push((se / count as f64).sqrt());
        out.cost.push(sj / count as f64);
        out.alpha_end.push(c.diagnostics()[..2 * n].to_vec());
    }
    out
}

/// Fu (A): a move repeated 10 times, the payload switched from 0 to the maximum after cycle 5:
/// the model-following RMS and the cost per cycle before and after the switch, whether the
/// adapted coefficients settle (< 1 % change per cycle); and the fast move (0.5-s legs).
#[test]
fn mrac_over_repeated_moves_with_a_payload_switch() {
    for (label, leg) in [("2-s legs", 2.0), ("fast: 0.5-s legs", 0.5)] {
        let r = mrac_cycles(leg, 10, 5);
        let change: Vec<f64> = (1..10)
            .map(|c| {
                r.alpha_end[c].iter().zip(&r.alpha_end[c - 1]).map(|(x, y)| ((x - y) / y).abs()).fold(0.0, f64::max)
            })
            .collect();
        println!("MRAC, {label}:");
        for c in 0..10 {
            println!(
                "  cycle {:2}: model-following RMS {:.3e} rad, mean J {:.3e}, largest change of alpha/beta since the last cycle {}",
                c + 1,
                r.rms[c],
                r.cost[c],
                if c == 0 { "-".into() } else { format!("{:.2} %", change[c - 1] * 100.0) }
            );
        }
        if leg == 2.0 {
            // As measured (docs/reproduction.md): J falls over the first five cycles; the payload's
            // weight, which the fed-forward gravity does not know, is a constant disturbance that
            // adapting alpha and beta cannot remove, and the error grows after the switch.
            assert!(r.rms.iter().all(|v| v.is_finite()));
            assert!(r.cost[4] < 0.5 * r.cost[0], "before the switch J decreases over the cycles");
            assert!(r.rms[5] > 5.0 * r.rms[4], "the switch is seen");
        }
    }
}

fn one_joint(armature: f64) -> Model {
    let urdf = r#"<robot name="one">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="rod"/><axis xyz="0 0 1"/></joint>
  <link name="rod"><inertial><origin xyz="0.3 0 0"/><mass value="2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial></link>
</robot>"#;
    let ron = format!(
        r#"ModelDescription(name: "one", urdf: "one.urdf",
        actuators: [(joint: "j1", reflected_inertia: {armature}, damping: Some(0.5))],
        end_point: (link: "rod", offset: (0.6, 0.0, 0.0)), task_space: PlanarXY, gravity: (0.0, 0.0, -9.81))"#
    );
    Model::from_strs(&ron, urdf, Sources { ron: "one.ron", urdf: "one.urdf" }).unwrap()
}

/// Fu (B): one joint about a vertical axis (no gravity), driven by the AR self-tuning law with a
/// declared excitation: from a prior 55 % off in inertia, the estimates converge within 2 % to the
/// exact zero-order-hold discretisation of `J x_ddot + f x_dot = u` (the torque form of (5.3-22)):
/// `a^1 = 1 + E`, `a^2 = -E`, `b^1`, `b^2`, `E = exp(-T/T_m)`, `T_m = J/f`.
#[test]
fn ar_estimates_converge_to_the_exact_discretisation() {
    let (truth, design) = (one_joint(0.3), one_joint(0.6));
    let T = 0.002;
    let spec = ControllerSpec::from(ArSelfTuningConfig {
        order: 2,
        forgetting: 1.0,
        p0: 1e3,
        gamma: vec![0.0],
        excitation: Some(0.2),
    });
    let mut c = spec.build(&design, T, &[0.0]).unwrap();
    let mut plant = Plant::new(&truth);
    let mut y = Measurement::zeros(1, 0, 2);
    let pd = DVector::zeros(2);
    let mut j = JointDesired::zeros(1);
    c.reset();
    for k in 0..5000 {
        let t = k as f64 * T;
        j.now[0] = 0.3 * (2.0 * t).sin();
        j.qd[0] = 0.6 * (2.0 * t).cos();
        j.qdd[0] = -1.2 * (2.0 * t).sin();
        y.q[0] = plant.x[0];
        y.qdot[0] = plant.v[0];
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let tau = c.step(k, &y, &d).clone_owned();
        plant.hold(&tau, T / 4.0, 4);
    }
    let est = c.diagnostics().to_vec();
    let mut data = flexarm_dynamics::Data::new(&truth);
    let J = flexarm_dynamics::inertia(&truth, &mut data, &DVector::zeros(1))[(0, 0)];
    let exact = flexarm_control::fu_adaptive::ar_prior(J, 0.5, 0.0, T, 2);
    let names = ["a0", "a1", "a2", "b1", "b2"];
    for (i, name) in names.iter().enumerate() {
        println!("{name}: estimate {:.9e}, exact ZOH {:.9e}", est[i], exact[(0, i)]);
    }
    for i in 1..5 {
        assert!((est[i] / exact[(0, i)] - 1.0).abs() < 0.02, "{} within 2 %", names[i]);
    }
    assert!(est[0].abs() < 1e-6, "no constant term without gravity");
}

/// Fu (B) on `puma560_3j`: tracking with `gamma = 0` and with an effort weight (error against effort).
#[test]
fn ar_tracking_with_and_without_effort_weight() {
    let mut rows = Vec::new();
    for name in ["puma560_3j_ar_self_tuning", "puma560_3j_ar_self_tuning_effort"] {
        let (sc, model) = load(name);
        let tr = sim::run_scenario(&model, &sc).unwrap();
        let m = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
        println!(
            "{name}: max joint error {:.3e} rad, RMS torque {:.2} N m, peak {:.1} N m",
            m.max_joint_err_rad, m.rms_tau_nm, m.peak_abs_tau_nm
        );
        rows.push(m);
    }
    assert!(rows.iter().all(|m| !m.diverged && m.max_joint_err_rad < 1e-3));
    assert!(rows[1].peak_abs_tau_nm < rows[0].peak_abs_tau_nm, "the effort weight lowers the peak torque");
}

/// Bad adaptive parameters are refused by field.
#[test]
fn fu_adaptive_refuses_bad_parameters_by_field() {
    let model = flexarm_model::sample::puma560_3j();
    let seed = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI];
    let field = |spec: &ControllerSpec| match spec.build(&model, 0.002, &seed) {
        Err(flexarm_control::ControlError::BadField { field, .. }) => field,
        other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
    };
    let mrac = |w: f64, z: f64, weights: (f64, f64, f64), rate: f64| {
        ControllerSpec::from(MracConfig {
            omega_n: vec![w; 3],
            zeta: vec![z; 3],
            weights,
            rate,
            rates: Default::default(),
        })
    };
    assert_eq!(field(&mrac(0.0, 1.0, (1.0, 0.0, 0.0), 1.0)), "controller.omega_n");
    assert_eq!(field(&mrac(10.0, -1.0, (1.0, 0.0, 0.0), 1.0)), "controller.zeta");
    assert_eq!(field(&mrac(10.0, 1.0, (0.0, 0.0, 0.0), 1.0)), "controller.weights");
    assert_eq!(field(&mrac(10.0, 1.0, (1.0, 0.0, 0.0), 0.0)), "controller.rate");
    let ar = |order: usize, mu: f64, gamma: f64| {
        ControllerSpec::from(ArSelfTuningConfig {
            order,
            forgetting: mu,
            p0: 10.0,
            gamma: vec![gamma; 3],
            excitation: None,
        })
    };
    assert_eq!(field(&ar(0, 0.99, 0.0)), "controller.order");
    assert_eq!(field(&ar(2, 1.5, 0.0)), "controller.forgetting");
    assert_eq!(field(&ar(2, 0.0, 0.0)), "controller.forgetting");
    assert_eq!(field(&ar(2, 0.99, -1.0)), "controller.gamma");
    let mut wrong = ar(2, 0.99, 0.0);
    if let LawConfig::ArSelfTuning(c) = &mut wrong.law {
        c.gamma.pop();
    }
    assert_eq!(field(&wrong), "controller.gamma", "a size that does not match the model");
}

/// With `gamma = 0` a near-zero `b^1` degrades the step instead of dividing by it.
#[test]
fn ar_with_a_vanishing_b1_degrades() {
    let model = flexarm_model::sample::puma560_3j();
    let seed = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI];
    let law = flexarm_control::fu_adaptive::ArSelfTuning::<f64>::new(
        &model,
        &flexarm_control::fu_adaptive::ArSelfTuningConfig {
            order: 2,
            forgetting: 1.0,
            p0: 1.0,
            gamma: vec![0.0; 3],
            excitation: None,
        },
        0.002,
        &seed,
    );
    let mut c = flexarm_control::scalar::InScalar::new(law, 3, 0, 3);
    // A heavy arm: b^1 = T^2 / 2J is about 4e-7 > 1e-9, so a normal step is not degraded.
    let mut y = Measurement::zeros(3, 0, 3);
    y.q.copy_from_slice(&seed);
    let mut j = JointDesired::zeros(3);
    j.now.copy_from_slice(&seed);
    let pd = DVector::zeros(3);
    let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
    let _ = c.step(0, &y, &d);
    assert!(!c.report().degraded);
    // Force b^1 to zero.
    let mut th = c.law().estimates(0).clone();
    th[(0, 3)] = 0.0;
    c.law_mut().set_estimates(0, &th);
    let tau = c.step(1, &y, &d).clone_owned();
    assert!(c.report().degraded && tau.iter().all(|v| v.is_finite()));
}

/// MRAC's adaptation (5.8-4)-(5.8-6) sample by sample against an independent computation: the
/// model `a y'' + b y' + y = r` and the sensitivity filters `a u'' + b u' + u = -y''`,
/// `a w'' + b w' + w = -y'` advanced over each period by RK4 (1000 substeps, inputs held) instead
/// of the controller's exact discretisation, and `alpha += T mu eps (k2 u'' + k1 u' + k0 u)`,
/// `beta += T mu eps (k2 w'' + k1 w' + k0 w)` with `eps = k2 e'' + k1 e' + k0 e`. The arm is held
/// still (tachometer rates zero) under a constant reference 0.05 rad away, so `e = y - q`; the
/// weights are set to (1, 0.5, 0.02) so that every term counts.
#[test]
fn mrac_adaptation_matches_an_independent_integration() {
    let (mut sc, model) = load("puma560_3j_mrac");
    let (om, ze, weights, mu) = match &mut sc.controller.law {
        LawConfig::Mrac(c) => {
            c.weights = (1.0, 0.5, 0.02);
            (c.omega_n.clone(), c.zeta.clone(), c.weights, c.rate)
        }
        other => panic!("not MRAC: {other:?}"),
    };
    let (k0, k1, k2) = weights;
    let n = model.n();
    let T = sc.T;
    let q = [0.1, 0.9, 2.9];
    let mut c = sc.controller.build(&model, T, &sc.seed(&model)).unwrap();
    c.reset();
    let mut y = Measurement::zeros(n, 0, 3);
    y.q.copy_from_slice(&q);
    let mut j = JointDesired::zeros(n);
    for i in 0..n {
        j.now[i] = q[i] + 0.05;
        j.next[i] = q[i] + 0.05;
        j.prev[i] = q[i] + 0.05;
    }
    let p = DVector::zeros(3);
    let d = Desired { next: &p, now: &p, prev: &p, joint: Some(&j) };
    // Independent state per joint: (y, y', u, u', w, w'), alpha, beta.
    let a: Vec<f64> = om.iter().map(|w| 1.0 / (w * w)).collect();
    let b: Vec<f64> = om.iter().zip(&ze).map(|(w, z)| 2.0 * z / w).collect();
    let mut st: Vec<[f64; 6]> = q.iter().map(|&qi| [qi, 0.0, 0.0, 0.0, 0.0, 0.0]).collect();
    let (mut alpha, mut beta) = (a.clone(), b.clone());
    let second = |x: f64, xd: f64, input: f64, a: f64, b: f64| (input - x - b * xd) / a;
    let (mut moved_a, mut moved_b) = (0.0f64, 0.0f64);
    for k in 0..40 {
        let _ = c.step(k, &y, &d);
        let dg = c.diagnostics().to_vec();
        for i in 0..n {
            let r = q[i] + 0.05;
            let [ym, ymd, u, ud, w, wd] = st[i];
            let ymdd = second(ym, ymd, r, a[i], b[i]);
            let udd = second(u, ud, -ymdd, a[i], b[i]);
            let wdd = second(w, wd, -ymd, a[i], b[i]);
            let eps = k2 * ymdd + k1 * ymd + k0 * (ym - q[i]);
            alpha[i] = (alpha[i] + T * mu * eps * (k2 * udd + k1 * ud + k0 * u)).max(0.05 * a[i]);
            beta[i] = (beta[i] + T * mu * eps * (k2 * wdd + k1 * wd + k0 * w)).max(0.05 * b[i]);
            let tol = |v: f64| 1e-9 * (1.0 + v.abs());
            assert!((dg[3 * n + i] - eps).abs() < tol(eps), "k {k} joint {i}: eps {} vs {eps}", dg[3 * n + i]);
            assert!((dg[i] - alpha[i]).abs() < tol(alpha[i]), "k {k} joint {i}: alpha {} vs {}", dg[i], alpha[i]);
            assert!((dg[n + i] - beta[i]).abs() < tol(beta[i]), "k {k} joint {i}: beta {} vs {}", dg[n + i], beta[i]);
            moved_a = moved_a.max((alpha[i] - a[i]).abs() / a[i]);
            moved_b = moved_b.max((beta[i] - b[i]).abs() / b[i]);
            // Advance the model and the filters over T, inputs held (RK4).
            let (ui, wi) = (-ymdd, -ymd);
            let f = |s: [f64; 6]| {
                [
                    s[1],
                    second(s[0], s[1], r, a[i], b[i]),
                    s[3],
                    second(s[2], s[3], ui, a[i], b[i]),
                    s[5],
                    second(s[4], s[5], wi, a[i], b[i]),
                ]
            };
            let h = T / 1000.0;
            let mut s = st[i];
            for _ in 0..1000 {
                let add = |s: [f64; 6], d: [f64; 6], c: f64| std::array::from_fn::<f64, 6, _>(|m| s[m] + c * d[m]);
                let d1 = f(s);
                let d2 = f(add(s, d1, h / 2.0));
                let d3 = f(add(s, d2, h / 2.0));
                let d4 = f(add(s, d3, h));
                s = std::array::from_fn(|m| s[m] + h / 6.0 * (d1[m] + 2.0 * d2[m] + 2.0 * d3[m] + d4[m]));
            }
            st[i] = s;
        }
    }
    println!("alpha moved by up to {:.2e}, beta by up to {:.2e} (relative)", moved_a, moved_b);
    assert!(moved_a > 1e-4 && moved_b > 1e-4, "the adaptation did not move: {moved_a}, {moved_b}");
}
