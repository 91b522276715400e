//! Fu's adaptive joint controllers (§§5.8.1-5.8.2): MRAC over repeated moves with a payload
//! switched on, and AR self-tuning's estimates against the exact discretisation of a joint.

use crate::sim::load;
use flexarm_control::{Controller, ControllerSpec, Desired, JointDesired, Measurement, Precision};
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
    let spec = ControllerSpec::ArSelfTuning {
        order: 2,
        forgetting: 1.0,
        p0: 1e3,
        gamma: vec![0.0],
        excitation: Some(0.2),
        precision: Precision::F64,
    };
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
    let mrac = |w: f64, z: f64, weights: (f64, f64, f64), rate: f64| ControllerSpec::Mrac {
        omega_n: vec![w; 3],
        zeta: vec![z; 3],
        weights,
        rate,
        rates: Default::default(),
        precision: Precision::F64,
    };
    assert_eq!(field(&mrac(0.0, 1.0, (1.0, 0.0, 0.0), 1.0)), "controller.omega_n");
    assert_eq!(field(&mrac(10.0, -1.0, (1.0, 0.0, 0.0), 1.0)), "controller.zeta");
    assert_eq!(field(&mrac(10.0, 1.0, (0.0, 0.0, 0.0), 1.0)), "controller.weights");
    assert_eq!(field(&mrac(10.0, 1.0, (1.0, 0.0, 0.0), 0.0)), "controller.rate");
    let ar = |order: usize, mu: f64, gamma: f64| ControllerSpec::ArSelfTuning {
        order,
        forgetting: mu,
        p0: 10.0,
        gamma: vec![gamma; 3],
        excitation: None,
        precision: Precision::F64,
    };
    assert_eq!(field(&ar(0, 0.99, 0.0)), "controller.order");
    assert_eq!(field(&ar(2, 1.5, 0.0)), "controller.forgetting");
    assert_eq!(field(&ar(2, 0.0, 0.0)), "controller.forgetting");
    assert_eq!(field(&ar(2, 0.99, -1.0)), "controller.gamma");
    let mut wrong = ar(2, 0.99, 0.0);
    if let ControllerSpec::ArSelfTuning { gamma, .. } = &mut wrong {
        gamma.pop();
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
