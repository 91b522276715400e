//! The control layer: the registry (every controller in every scalar), typed refusals of bad
//! parameters, the period check, a controller added in one file, computed torque's poles, the
//! joint reference against finite differences, torque limits.

use crate::alloc::allocations;
use crate::common::*;
use crate::registry::{known_scenarios, load_with_plant};
use crate::sim::load;
use flexarm_control::computed_torque::ComputedTorqueConfig;
use flexarm_control::spec::LawConfig;
use flexarm_control::{Built, ControlError, ControllerSpec, Desired, Law, Measurement, Precision, StepReport};
use flexarm_dynamics::{self as dy, Data};
use flexarm_sim::{self as sim, Initial, Reference, SimError};
use nalgebra::DVector;

fn with_precision(spec: &ControllerSpec, p: Precision) -> ControllerSpec {
    spec.with_precision(p)
}

/// Every shipped scenario's controller runs in f64, f32 and the counting scalar through the same
/// code: the counting scalar gives the f64 run bit for bit (it only counts), f32 stays close. The
/// list is the files; the exceptions are named with their reason.
#[test]
fn every_controller_runs_in_every_precision() {
    // In f32 the AR self-tuner's RLS loses b^1 (about 4e-7 against torques of 50 N m) and the run
    // diverges at t = 1.3 s (docs/reproduction.md); f64 and Counted only.
    let f32_diverges = |name: &str| name.starts_with("puma560_3j_ar_self_tuning");
    let mut compared = 0;
    for name in &known_scenarios() {
        let name = name.as_str();
        let (mut sc, model, plant) = load_with_plant(name);
        let run = |sc: &sim::Scenario| sim::run_scenario_with(&model, plant.as_ref(), sc).unwrap();
        sc.hold_after = 0.0;
        let base = sc.controller.with_precision(Precision::F64);
        sc.controller = base.clone();
        let tr64 = run(&sc);
        if tr64.divergence.is_some() {
            // A scenario that shows a divergence (the literal pairing of (4.3)): the counting
            // scalar still gives the same run.
            sc.controller = with_precision(&base, Precision::Counted);
            let trc = run(&sc);
            assert_eq!(tr64.x, trc.x, "{name}: the counting scalar changes no value");
            continue;
        }
        // The same start for every precision (an f32 controller's torque is too coarse for the
        // equilibrium solver's 1e-10 tolerance).
        // (A scenario on its own plant model starts as written: its trace is in the design
        // model's coordinates.)
        if plant.is_none() {
            let nv = model.nv();
            sc.initial = Initial::Given { x: tr64.x[..nv].to_vec(), v: tr64.v[..nv].to_vec() };
        }
        sc.controller = with_precision(&base, Precision::Counted);
        let trc = run(&sc);
        assert_eq!(tr64.x, trc.x, "{name}: the counting scalar changes no value");
        assert_eq!(tr64.tau, trc.tau);
        // On a scenario with its own plant model the start is the static equilibrium under the
        // first torque, which an f32 torque is too coarse to meet at 1e-10 (and the plant's state
        // is not the design model's, so it cannot be given): f64 and Counted only.
        if f32_diverges(name) || plant.is_some() {
            continue;
        }
        compared += 1;
        sc.controller = with_precision(&base, Precision::F32);
        let tr32 = run(&sc);
        assert!(tr32.divergence.is_none(), "{name} f32: {:?}", tr32.divergence);
        let dx = tr64.x.iter().zip(&tr32.x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // Force control integrates the sensed wrench (5.7-45) on a marginally damped loop: its f32
        // rounding accumulates to about 2e-2 rad over the run (measured 1.8e-2 on puma560_rmfc).
        let bound = if name.contains("rmfc") { 5e-2 } else { 2e-3 };
        assert!(dx < bound, "{name}: f32 run within {bound} rad of f64, got {dx}");
        assert!(dx > 0.0, "{name}: f32 is really another arithmetic");
    }
    assert!(compared >= 50, "only {compared} scenarios compared in f32");
}

/// Every controller's diagnostics match their names: one value per name in every sample, names
/// unique and non-empty, every value finite on a run that does not diverge; the resolved-motion
/// laws' condition numbers are at least 1 and move along the path.
#[test]
fn every_controllers_diagnostics_match_their_names() {
    let mut with_diagnostics = 0;
    for name in &known_scenarios() {
        let name = name.as_str();
        let (mut sc, model, plant) = load_with_plant(name);
        sc.hold_after = 0.0;
        let tr = sim::run_scenario_with(&model, plant.as_ref(), &sc).unwrap();
        let k = tr.diag_names.len();
        assert_eq!(tr.diag.len(), k * tr.len(), "{name}: one value per name per sample");
        let mut names = tr.diag_names.clone();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), k, "{name}: unique names {:?}", tr.diag_names);
        assert!(tr.diag_names.iter().all(|n| !n.is_empty()), "{name}");
        // A scenario that shows a divergence (the literal pairing of (4.3), RMFC on the flexible
        // arm) need not keep its values finite; every other one must.
        assert!(tr.divergence.is_some() || tr.diag.iter().all(|v| v.is_finite()), "{name}: finite diagnostics");
        with_diagnostics += usize::from(k > 0);
        if let Some(c) = tr.diag_names.iter().position(|n| n == "condition") {
            let series: Vec<f64> = (0..tr.len()).map(|s| tr.diag[s * k + c]).collect();
            assert!(series.iter().all(|&v| v >= 1.0), "{name}: a condition number is >= 1");
            let (lo, hi) = series.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            assert!(hi > lo * (1.0 + 1e-6), "{name}: the condition number moves along the path ({lo}..{hi})");
        }
    }
    assert!(with_diagnostics >= 6, "only {with_diagnostics} controllers report diagnostics");
}

#[test]
fn the_registry_refuses_bad_parameters_by_field() {
    let (sc, model) = load("adaptive");
    let field_of = |spec: &ControllerSpec, T: f64, seed: &[f64]| match spec.build(&model, T, seed) {
        Err(ControlError::BadField { field, .. }) => field,
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted a bad controller"),
    };
    let seed = [0.0, 1.0];
    let mut s = sc.controller.clone();
    if let LawConfig::Adaptive(c) = &mut s.law {
        c.forgetting = 0.0;
    }
    assert_eq!(field_of(&s, 0.005, &seed), "controller.forgetting");
    let mut s = sc.controller.clone();
    if let LawConfig::Adaptive(c) = &mut s.law {
        c.p0 = f64::NAN;
    }
    assert_eq!(field_of(&s, 0.005, &seed), "controller.p0");
    let mut s = sc.controller.clone();
    if let LawConfig::Adaptive(c) = &mut s.law {
        c.excitation = Some(-1.0);
    }
    assert_eq!(field_of(&s, 0.005, &seed), "controller.excitation");
    assert_eq!(field_of(&sc.controller, -1.0, &seed), "T");
    let col = ControllerSpec::from(flexarm_control::collocated::CollocatedConfig {
        pole: flexarm_control::poles::Pole::Discrete(1.1),
        ..flexarm_control::collocated::CollocatedConfig::bodur_sezer_1993(false)
    });
    assert_eq!(field_of(&col, 0.005, &seed), "controller.pole");
    let ct = ControllerSpec::from(ComputedTorqueConfig { s: 5.0, ..ComputedTorqueConfig::fu(false) })
        .with_precision(Precision::F32);
    assert_eq!(field_of(&ct, 0.005, &seed), "controller.s");
    let ct = ControllerSpec::from(ComputedTorqueConfig { s: -5.0, ..ComputedTorqueConfig::fu(false) })
        .with_precision(Precision::F32);
    assert_eq!(field_of(&ct, 0.005, &[0.0]), "ik_seed");
    // Through a scenario: the error names the field and nothing runs.
    let (mut sc, model) = load("computed_torque");
    sc.controller = ct;
    sc.ik_seed = vec![0.0];
    let e = sim::run_scenario(&model, &sc).unwrap_err();
    assert!(matches!(&e, SimError::BadField { field, .. } if field == "ik_seed"), "{e}");
}

#[test]
fn scenario_refusals_name_the_field() {
    let (sc0, model) = load("computed_torque");
    let field = |sc: &sim::Scenario| match sim::run_scenario(&model, sc) {
        Err(SimError::BadField { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    };
    let mut sc = sc0.clone();
    sc.ik_seed = vec![0.5, 0.5];
    assert_eq!(field(&sc), "ik_seed", "a top-level seed that contradicts the controller's");
    let mut sc = sc0.clone();
    sc.torque_limits = vec![10.0];
    assert_eq!(field(&sc), "torque_limits");
    sc.torque_limits = vec![10.0, -1.0];
    assert_eq!(field(&sc), "torque_limits");
    let mut sc = sc0.clone();
    sc.sensors.qdot.noise_std = -1.0;
    assert_eq!(field(&sc), "sensors");
    let mut sc = sc0.clone();
    sc.divergence.max_abs_p = 0.0;
    assert_eq!(field(&sc), "divergence");
    let mut sc = sc0.clone();
    sc.plant.payload = Some(sim::Payload { mass: -2.0, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) });
    assert_eq!(field(&sc), "plant");
    let mut sc = sc0.clone();
    sc.controller_model.inertia_error = Some(sim::InertiaError { fraction: 1.5, seed: 1 });
    assert_eq!(field(&sc), "controller_model");
    for bad in [vec![1.1, 0.9], vec![1.1, 0.0, 1.0], vec![1.0, f64::NAN, 1.0]] {
        let mut sc = sc0.clone();
        sc.plant.inertia_scales = Some(bad);
        assert_eq!(field(&sc), "plant.inertia_scales");
    }
    let mut sc = sc0;
    sc.trajectory.path = sim::Path::JointMove { from: vec![0.0; 3], to: vec![0.1; 3] };
    assert_eq!(field(&sc), "trajectory");
}

#[test]
fn run_refuses_a_controller_of_another_period() {
    let (mut sc, model) = load("computed_torque");
    let mut c = sc.controller.build(&model, 0.005, &[0.0, 1.0]).unwrap();
    assert_eq!(c.period(), 0.005);
    sc.T = 0.002;
    sc.h = 0.0005;
    match sim::run(&model, &sc, c.as_mut()) {
        Err(SimError::PeriodMismatch { controller_T, scenario_T, .. }) => {
            assert_eq!((controller_T, scenario_T), (0.005, 0.002))
        }
        other => panic!("expected a period mismatch, got {other:?}"),
    }
}

/// Computed torque on its exact (rigid) model, an error-recursion check. The law linearises the
/// arm: `e_ddot = -K_v e_dot_b - K_p e` with the backward-difference rate `e_dot_b = (e_k - e_(k-1)) / T`
/// held over the period, so that, exactly for constant coefficients,
/// `e_(k+1) = e_k + T e_dot_k + T^2/2 alpha_k`, `e_dot_(k+1) = e_dot_k + T alpha_k`,
/// `alpha_k = -K_v (e_k - e_(k-1)) / T - K_p e_k`. The simulated joint errors follow this recursion
/// from the initial offset (within 3 % of it: the coefficients of the real arm vary over a period);
/// a wrong `K_p` or `K_v` (e.g. `K_p = -s` or `1.5 s^2`) leaves it by far more.
#[test]
fn computed_torque_follows_its_error_recursion() {
    let (mut sc, model) = load("puma560_3j_computed_torque");
    let q0 = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI];
    let offset = [0.02, -0.03, 0.01];
    sc.trajectory.path = sim::Path::JointMove { from: q0.to_vec(), to: q0.to_vec() };
    sc.hold_after = 0.5;
    sc.initial = Initial::Given { x: (0..3).map(|i| q0[i] + offset[i]).collect(), v: vec![0.0; 3] };
    let predicted = |kp: f64, kv: f64, e0: f64, len: usize| {
        let T = sc.T;
        let (mut e, mut ed, mut e_prev) = (e0, 0.0, e0);
        let mut out = Vec::with_capacity(len);
        for _ in 0..len {
            out.push(e);
            let alpha = -kv * (e - e_prev) / T - kp * e;
            e_prev = e;
            e += T * ed + 0.5 * T * T * alpha;
            ed += T * alpha;
        }
        out
    };
    for s in [-20.0, -8.0] {
        sc.controller = ControllerSpec::from(ComputedTorqueConfig { s, ..ComputedTorqueConfig::fu(false) });
        let tr = sim::run_scenario(&model, &sc).unwrap();
        for joint in 0..3 {
            let e: Vec<f64> = (0..tr.len()).map(|k| tr.joint_error(k, joint).unwrap()).collect();
            let dev = |kp: f64, kv: f64| {
                let p = predicted(kp, kv, e[0], e.len());
                e.iter().zip(&p).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / e[0].abs()
            };
            let (ours, wrong_kp, wrong_kp2) = (dev(s * s, -2.0 * s), dev(-s, -2.0 * s), dev(1.5 * s * s, -2.0 * s));
            println!("s = {s}, joint {joint}: deviation {ours:.4} (K_p = -s: {wrong_kp:.3}, 1.5 s^2: {wrong_kp2:.3})");
            assert!(ours < 0.03, "s = {s}, joint {joint}: the error leaves its recursion by {ours} of the offset");
            assert!(
                wrong_kp > 10.0 * ours && wrong_kp2 > 3.0 * ours,
                "the check separates gains: {wrong_kp}, {wrong_kp2} vs {ours}"
            );
        }
    }
}

/// The joint reference of a cartesian path: `f(q^d_k) = p^d_k`, and `q_dot^d`, `q_ddot^d` from
/// (5.7-11), (5.7-14) against central differences of the IK solutions.
#[test]
fn joint_reference_matches_ik_and_finite_differences() {
    let (sc, model) = load("puma560_3j_line_computed_torque");
    let samples = (sc.trajectory.duration / sc.T) as usize + 1;
    let r = Reference::resolve(&model, &sc.trajectory, sc.T, samples, &sc.seed(&model)).unwrap();
    assert!(r.has_joint());
    let mut data = Data::<f64>::new(&model);
    let mut j = flexarm_control::JointDesired::zeros(3);
    let (mut worst_v, mut worst_a, mut scale_v, mut scale_a) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 1..samples - 1 {
        let q = DVector::from_column_slice(r.q(k as isize));
        let p = dy::end_point(&model, &mut data, &q);
        assert!((p - DVector::from_column_slice(r.pd(k as isize))).amax() < 1e-11);
        r.joint_at(k, &mut j);
        let fd_v = (&j.next - &j.prev) / (2.0 * sc.T);
        let fd_a = (&j.next - &j.now * 2.0 + &j.prev) / (sc.T * sc.T);
        worst_v = worst_v.max((&fd_v - &j.qd).amax());
        worst_a = worst_a.max((&fd_a - &j.qdd).amax());
        scale_v = scale_v.max(j.qd.amax());
        scale_a = scale_a.max(j.qdd.amax());
    }
    assert!(worst_v < 1e-4 * scale_v, "q_dot^d vs differences: {worst_v} of {scale_v}");
    assert!(worst_a < 1e-2 * scale_a, "q_ddot^d vs differences: {worst_a} of {scale_a}");
}

#[test]
fn torque_limits_cut_the_command() {
    let (mut sc, model) = load("puma560_3j_computed_torque");
    let free = sim::run_scenario(&model, &sc).unwrap();
    let peak: Vec<f64> =
        (0..3).map(|i| (0..free.len()).map(|k| free.tau[k * 3 + i].abs()).fold(0.0, f64::max)).collect();
    sc.torque_limits = peak.iter().map(|p| 0.8 * p).collect();
    let cut = sim::run_scenario(&model, &sc).unwrap();
    assert!(cut.saturated > 0);
    for k in 0..cut.len() {
        for i in 0..3 {
            assert!(cut.tau[k * 3 + i].abs() <= sc.torque_limits[i] + 1e-12);
        }
    }
    assert_eq!(free.saturated, 0);
}

#[test]
fn joint_space_steps_allocate_nothing() {
    let (sc, model) = load("puma560_3j_computed_torque");
    let mut c = sc.controller.build(&model, sc.T, &sc.seed(&model)).unwrap();
    let mut y = Measurement::zeros(3, 0, 3);
    y.q.copy_from(&dv(&[0.0, 0.8, 3.1]));
    let p = dv(&[0.6, -0.15, 0.0]);
    let mut j = flexarm_control::JointDesired::zeros(3);
    j.now.copy_from(&dv(&[0.0, 0.8, 3.1]));
    j.next.copy_from(&dv(&[0.0, 0.8, 3.1]));
    j.prev.copy_from(&dv(&[0.0, 0.8, 3.1]));
    let _ = c.step(0, &y, &Desired { next: &p, now: &p, prev: &p, joint: Some(&j) });
    let (count, _) = allocations(|| {
        for k in 1..500 {
            y.q[1] += 1e-5;
            let _ = c.step(k, &y, &Desired { next: &p, now: &p, prev: &p, joint: Some(&j) });
        }
    });
    assert_eq!(count, 0, "computed-torque step allocated {count} times");
}

/// Sizes derived from user numbers are bounded (a huge duration used to overflow, a huge hold
/// abort on allocation); unknown fields and non-finite initial states are refused.
#[test]
fn bad_scenarios_are_refused_before_running() {
    let (sc0, model) = load("computed_torque");
    let field = |sc: &sim::Scenario| match sim::run_scenario(&model, sc) {
        Err(SimError::BadField { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    };
    let mut sc = sc0.clone();
    sc.trajectory.duration = 1e300;
    assert_eq!(field(&sc), "trajectory.duration + hold_after");
    let mut sc = sc0.clone();
    sc.hold_after = 1e15;
    assert_eq!(field(&sc), "trajectory.duration + hold_after");
    sc.hold_after = f64::INFINITY;
    assert_eq!(field(&sc), "hold_after");
    let mut sc = sc0.clone();
    sc.T = 1.0;
    sc.h = 1e-9;
    sc.hold_after = 1e4;
    assert_eq!(field(&sc), "h");
    // A sampling period so long that the single sample integrates 10^12 steps.
    let mut sc = sc0.clone();
    sc.T = 1e9;
    sc.h = 1e-3;
    assert_eq!(field(&sc), "h");
    let mut sc = sc0.clone();
    sc.initial = Initial::Given { x: vec![0.0, f64::NAN, 0.0], v: vec![0.0; 3] };
    assert_eq!(field(&sc), "initial");
    // A NaN circle is refused as such (it used to surface as "out of reach" from the IK).
    let mut sc = sc0.clone();
    sc.trajectory.path = sim::Path::Circle {
        center: (f64::NAN, 0.0),
        radius: 0.2,
        start_angle: 0.0,
        turns: 1.0,
        counter_clockwise: true,
    };
    let e = sim::run_scenario(&model, &sc).unwrap_err();
    assert!(e.to_string().contains("must be finite"), "{e}");
    // A misspelled scenario field is a parse error naming it.
    let text = sc0.to_ron().replace("hold_after", "hold_aftr");
    let e = sim::Scenario::from_ron(&text, "typo.ron").unwrap_err();
    assert!(matches!(&e, SimError::Ron { .. }) && e.to_string().contains("hold_aftr"), "{e}");
    // ... also inside a controller variant.
    let text = sc0.to_ron().replace("simplified:", "simplifed:");
    assert!(sim::Scenario::from_ron(&text, "typo.ron").is_err());
}

/// The divergence check fires on each of its conditions and names it.
#[test]
fn divergence_is_detected_on_each_bound() {
    let (mut sc, model) = load("collocated");
    sc.divergence.max_abs_delta = 1e-4;
    let tr = sim::run_scenario(&model, &sc).unwrap();
    let d = tr.divergence.expect("|delta| beyond 1e-4 rad");
    assert!(d.what.starts_with("delta_1"), "{}", d.what);
    let (mut sc, model) = load("collocated");
    sc.divergence.max_abs_p = 0.5;
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.expect("|p| beyond 0.5 m").what.contains("end-point"));
    // A law that applies a scripted torque `torque(k)` to every joint.
    struct Scripted {
        tau: DVector<f64>,
        torque: fn(usize) -> f64,
    }
    impl Law<f64> for Scripted {
        fn reset(&mut self) {}
        fn step(&mut self, k: usize, _y: &Measurement<f64>, _d: &Desired<'_, f64>) -> &DVector<f64> {
            self.tau.fill((self.torque)(k));
            &self.tau
        }
        fn report(&self) -> StepReport {
            StepReport::default()
        }
    }
    let scripted = |period: f64, torque: fn(usize) -> f64| {
        Built::new(Scripted { tau: DVector::zeros(2), torque }, "scripted", period)
    };
    // A non-finite torque stops the run at once, without NaN rows after it.
    let (mut sc, model) = load("collocated");
    sc.initial = Initial::Given { x: vec![-0.8, 1.6, 0.0], v: vec![0.0; 3] };
    let mut c = scripted(sc.T, |k| if k == 5 { f64::NAN } else { 0.0 });
    let tr = sim::run(&model, &sc, &mut c).unwrap();
    let d = tr.divergence.clone().expect("a NaN torque is divergence");
    assert_eq!((d.k, tr.len()), (5, 6));
    assert!(d.what.contains("non-finite torque"));
    assert!(tr.x.iter().all(|v| v.is_finite()));
    // A torque so large that the state overflows is caught as a non-finite state.
    sc.divergence.max_abs_delta = f64::MAX;
    sc.divergence.max_abs_p = f64::MAX;
    let mut c = scripted(sc.T, |_| 1e300);
    let tr = sim::run(&model, &sc, &mut c).unwrap();
    assert!(tr.divergence.expect("overflow").what.contains("non-finite state"));
}

/// Given NaN or inf in any measured signal, the controller of every shipped scenario flags the step
/// and returns a finite torque (it holds the last one): never NaN into the plant, never a panic.
#[test]
fn every_controller_survives_non_finite_measurements() {
    // Every shipped scenario (a hand-kept list missed the RMRC with measured hand feedback).
    let names = known_scenarios();
    assert!(names.len() >= 60, "{} scenarios", names.len());
    for name in &names {
        let (sc, model) = load(name);
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        for precision in [Precision::F64, Precision::F32] {
            let spec = with_precision(&sc.controller, precision);
            let mut c = spec.build(&model, sc.T, &sc.seed(&model)).unwrap();
            let samples = (1.0 / sc.T) as usize;
            let r = Reference::resolve(&model, &sc.trajectory, sc.T, samples + 2, &sc.seed(&model)).unwrap();
            let mut j = flexarm_control::JointDesired::zeros(n);
            let (mut pp, mut p0, mut pn) = (DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim));
            let mut data = Data::<f64>::new(&model);
            for (bad_signal, bad_value) in [(0, f64::NAN), (1, f64::INFINITY), (2, f64::NAN), (3, f64::NEG_INFINITY)] {
                c.reset();
                for k in 0..20 {
                    pp.copy_from_slice(r.pd(k as isize - 1));
                    p0.copy_from_slice(r.pd(k as isize));
                    pn.copy_from_slice(r.pd(k as isize + 1));
                    let has_joint = r.joint_at(k, &mut j);
                    let mut y = Measurement::zeros(n, m, dim);
                    let mut x = DVector::zeros(model.nv());
                    if has_joint {
                        x.rows_mut(0, n).copy_from(&j.now);
                    } else {
                        x.rows_mut(0, n).copy_from_slice(&sc.seed(&model));
                    }
                    y.q.copy_from(&x.rows(0, n));
                    y.p.copy_from(dy::end_point(&model, &mut data, &x));
                    if k == 12 {
                        match bad_signal {
                            0 => y.q[0] = bad_value,
                            1 => y.p[dim - 1] = bad_value,
                            2 if m > 0 => y.delta[0] = bad_value,
                            _ => y.qdot[0] = bad_value,
                        }
                    }
                    let d = Desired { next: &pn, now: &p0, prev: &pp, joint: has_joint.then_some(&j) };
                    let tau = c.step(k, &y, &d).clone();
                    let rep = c.report();
                    assert!(
                        tau.iter().all(|v| v.is_finite()),
                        "{name} {precision:?} signal {bad_signal} k {k}: torque {tau}"
                    );
                    if k == 12 && bad_signal != 3 && !(bad_signal == 2 && m == 0) {
                        // Flagged where the controller reads the signal: q in all but the adaptive law
                        // (which reads it only for its prior); p and delta in the non-collocated laws,
                        // p in RMRC with measured hand feedback; delta also with static compensation.
                        let reads_p = match &spec.law {
                            LawConfig::Composite(_) | LawConfig::Adaptive(_) => true,
                            LawConfig::Rmrc(c) => {
                                matches!(c.feedback, flexarm_control::resolved_motion::HandFeedback::Measured { .. })
                            }
                            _ => false,
                        };
                        let reads_delta = match &spec.law {
                            LawConfig::Composite(_) | LawConfig::Adaptive(_) => true,
                            LawConfig::Collocated(c) => c.static_compensation,
                            _ => false,
                        };
                        let used = match bad_signal {
                            0 => !matches!(spec.law, LawConfig::Adaptive(_)),
                            1 => reads_p,
                            _ => reads_delta,
                        };
                        if used {
                            assert!(
                                rep.degraded || rep.estimator_rejected,
                                "{name} {precision:?}: a bad signal {bad_signal} is flagged"
                            );
                        }
                    }
                }
            }
        }
    }
}

/// The counting allocator over every controller's branches: normal steps, a degraded step (NaN
/// measurement), IK failure (a target out of reach), and reset + first step; and the plant with dc
/// motors. The adaptive controller's first step after a reset computes its prior from the model
/// (documented, allocates); its later steps, resets included, do not.
#[test]
fn every_branch_of_every_step_allocates_nothing() {
    for name in &known_scenarios() {
        let name = name.as_str();
        let (sc, model) = load(name);
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        let mut c = sc.controller.build(&model, sc.T, &sc.seed(&model)).unwrap();
        let r = Reference::resolve(&model, &sc.trajectory, sc.T, 200, &sc.seed(&model)).unwrap();
        let mut j = flexarm_control::JointDesired::zeros(n);
        let (mut pp, mut p0, mut pn) = (DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim));
        let far = DVector::from_element(dim, 100.0);
        let mut data = Data::<f64>::new(&model);
        let mut y = Measurement::zeros(n, m, dim);
        let mut x = DVector::zeros(model.nv());
        if !r.has_joint() {
            x.rows_mut(0, n).copy_from_slice(&sc.seed(&model));
        }
        let mut run = |c: &mut Box<dyn flexarm_control::Controller>, k: usize, bad: bool, out_of_reach: bool| {
            pp.copy_from_slice(r.pd(k as isize - 1));
            p0.copy_from_slice(r.pd(k as isize));
            pn.copy_from_slice(r.pd(k as isize + 1));
            let has_joint = r.joint_at(k, &mut j);
            if has_joint {
                x.rows_mut(0, n).copy_from(&j.now);
            }
            y.q.copy_from(&x.rows(0, n));
            y.p.copy_from(dy::end_point(&model, &mut data, &x));
            if bad {
                y.q[0] = f64::NAN;
                y.p[0] = f64::NAN;
            }
            let next = if out_of_reach { &far } else { &pn };
            let d = Desired { next, now: &p0, prev: &pp, joint: has_joint.then_some(&j) };
            let _ = c.step(k, &y, &d);
        };
        run(&mut c, 0, false, false);
        let (count, _) = allocations(|| {
            for k in 1..100 {
                run(&mut c, k, k == 40, k == 60);
            }
            c.reset();
            if !matches!(sc.controller.law, LawConfig::Adaptive(_)) {
                run(&mut c, 0, false, false);
            }
        });
        assert_eq!(count, 0, "{name}: {count} allocations in steps, degraded steps, IK failures and reset");
    }
    let (sc, model) = load("puma560_3j_computed_torque_dc_motor");
    let sim::Actuator::DcMotors(motors) = &sc.actuator else { panic!("motors") };
    let mut plant = sim::Plant::new(&model);
    plant.x.copy_from(&dv(&[0.0, 0.8, 3.1]));
    let volts = dv(&[1.0, 2.0, -1.0]);
    let (count, _) = allocations(|| plant.hold_voltage(motors, &volts, sc.h, 4));
    assert_eq!(count, 0, "the plant with dc motors allocated");
    // The plant in contact with an environment, and the wrist sensor's reading.
    let (sc, model) = load("puma560_rmfc_contact");
    let mut plant = sim::Plant::new(&model);
    plant.x.copy_from_slice(&sc.seed(&model));
    plant.environment = sc.environment.clone();
    let tau = DVector::from_element(6, 1.0);
    let load = flexarm_sim::contact::Load { mass: 2.0, ..Default::default() };
    let mut w = [0.0; 6];
    let (count, _) = allocations(|| {
        plant.hold(&tau, sc.h, 4);
        plant.wrench(&tau, &load, &mut w);
    });
    assert_eq!(count, 0, "the plant in contact or the wrist sensor allocated");
}

/// The joint reference resolved from a task path (`JointTarget::load` without a joint reference,
/// through `IkReference`): on the paper's arm, a quadratic joint path `q(t)` mapped by forward
/// kinematics gives back `q^d = q(t_k)`, its central-difference rate `q_dot(t_k)` and acceleration
/// `q_ddot` (exact for a quadratic, up to the IK tolerance); when the next point is out of reach,
/// the reference is extrapolated linearly (`q^d_(k+1) = 2 q^d_k - q^d_(k-1)`: the rate is the last
/// backward difference and the acceleration zero) and the load says so.
#[test]
fn the_ik_reference_has_the_paths_rates_and_extrapolates_when_out_of_reach() {
    use flexarm_control::joint_target::{JointTarget, Load, Rates};
    let model = flexarm_model::sample::bodur_sezer_2link();
    let Tp = 0.005;
    let (q0, v0, a0) = ([-0.6, 1.4], [0.4, -0.3], [0.8, 0.5]);
    let q_at = |t: f64| [q0[0] + v0[0] * t + 0.5 * a0[0] * t * t, q0[1] + v0[1] * t + 0.5 * a0[1] * t * t];
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let mut p_at = |t: f64| {
        let q = q_at(t);
        flexarm_dynamics::end_point(&model, &mut data, &dv(&[q[0], q[1], 0.0])).clone()
    };
    let mut target = JointTarget::<f64>::new(&model, Tp, &[-0.6, 1.4], Rates::Tachometer);
    let mut dt = flexarm_dynamics::Data::<f64>::new(&model);
    let mut y = Measurement::zeros(2, 1, 2);
    for k in 0..12 {
        let t = k as f64 * Tp;
        let (pn, pc) = (p_at(t + Tp), p_at(t));
        y.q.copy_from_slice(&q_at(t));
        let far = dv(&[5.0, 0.0]);
        let next = if k == 11 { &far } else { &pn };
        let d = Desired { next, now: &pc, prev: &pc, joint: None };
        let load = target.load(&model, &mut dt, &y, &d);
        if k < 11 {
            assert_eq!(load, Load::Ok, "sample {k}");
            let q = q_at(t);
            for i in 0..2 {
                let v = v0[i] + a0[i] * t;
                assert!(
                    (target.q_d[i] - q[i]).abs() < 1e-10,
                    "sample {k} joint {i}: q^d {} vs {}",
                    target.q_d[i],
                    q[i]
                );
                // The first sample has no previous point: q^d_(k-1) = q^d_k (a one-sided rate).
                if k > 0 {
                    assert!((target.qd_d[i] - v).abs() < 1e-7, "sample {k} joint {i}: rate {} vs {v}", target.qd_d[i]);
                    assert!(
                        (target.qdd_d[i] - a0[i]).abs() < 1e-4,
                        "sample {k} joint {i}: acc {} vs {}",
                        target.qdd_d[i],
                        a0[i]
                    );
                }
            }
        } else {
            assert_eq!(load, Load::Extrapolated, "an unreachable next point");
            let (q_now, q_prev) = (q_at(t), q_at(t - Tp));
            for i in 0..2 {
                let v = (q_now[i] - q_prev[i]) / Tp;
                assert!((target.qd_d[i] - v).abs() < 1e-7, "extrapolated rate {} vs {v}", target.qd_d[i]);
                assert!(target.qdd_d[i].abs() < 1e-4, "extrapolated acceleration {}", target.qdd_d[i]);
            }
        }
        target.finish(&y);
    }
}

/// A law asks the driver for the joint reference (`wants_joint_reference`) exactly when its torque
/// reads it: for the controller of every shipped scenario, one step at the IK seed with the task
/// reference held and the joint reference moved by 0.1 rad changes the third sample's torque if and only if the
/// law says it wants the joint reference. (A law that reads it without asking would get the
/// driver's fallback; one that asks without reading costs an IK pass along the whole path.)
#[test]
fn a_law_asks_for_the_joint_reference_exactly_when_it_reads_it() {
    let names = known_scenarios();
    let (mut asking, mut checked) = (0, 0);
    for name in &names {
        let (sc, model) = load(name);
        let (n, m) = (model.n(), model.m());
        let seed = sc.seed(&model);
        let mut q = DVector::zeros(n + m);
        for i in 0..n {
            q[i] = seed.get(i).copied().unwrap_or(0.3);
        }
        let mut data = Data::<f64>::new(&model);
        let p = dy::end_point(&model, &mut data, &q).clone();
        let mut y = Measurement::zeros(n, m, p.len());
        y.q.copy_from(&q.rows(0, n));
        y.p.copy_from(&p);
        let torque = |offset: f64| {
            let mut c = sc.controller.build(&model, sc.T, &seed).unwrap();
            c.reset();
            let mut j = flexarm_control::JointDesired::zeros(n);
            for i in 0..n {
                j.now[i] = q[i] + offset;
                j.next[i] = q[i] + offset;
                j.prev[i] = q[i] + offset;
            }
            let d = Desired { next: &p, now: &p, prev: &p, joint: Some(&j) };
            // Three samples: some laws (AR self-tuning) start from a reference-free torque.
            for k in 0..2 {
                let _ = c.step(k, &y, &d);
            }
            let tau = c.step(2, &y, &d).clone_owned();
            (tau, c.wants_joint_reference())
        };
        let ((a, wants), (b, _)) = (torque(0.0), torque(0.1));
        let reads = (&a - &b).abs().max() > 1e-9;
        assert_eq!(wants, reads, "{name}: asks for the joint reference: {wants}, reads it: {reads} ({a:?} / {b:?})");
        asking += usize::from(wants);
        checked += 1;
    }
    println!("{checked} scenarios, {asking} of their laws ask for the joint reference");
    assert!(asking >= 8 && checked - asking >= 8, "{asking} of {checked}");
}

/// Near-minimum-time's terminal zone uses the smaller of the two bounds, `B_i = min(v^+_i, |v^-_i|)`
/// (the bounds are asymmetric by gravity, `v^(+/-) = +/-u_max - g(q_f)`): on `puma560_3j`, a state
/// at rest whose coordinate `zeta_i = (D(q_f) xi)_i` lies between `B_min T^2` and `B_max T^2` (the
/// others zero) is still driven bang-bang (its diagnostic is the bang value, not 0), while a state
/// inside `B_min T^2` switches to the terminal law at once.
#[test]
fn near_minimum_time_enters_its_terminal_zone_by_the_smaller_bound() {
    let (sc, model) = load("puma560_3j_near_min_time");
    let (q_f, u_max) = match &sc.controller {
        ControllerSpec { law: LawConfig::NearMinTime(c), .. } => (c.target.clone(), c.u_max.clone()),
        other => panic!("not near-minimum-time: {other:?}"),
    };
    let n = model.n();
    let mut data = Data::<f64>::new(&model);
    let xf = DVector::from_column_slice(&q_f);
    let D = dy::inertia(&model, &mut data, &xf).clone();
    let g = dy::gravity(&model, &mut data, &xf).clone();
    let i = (0..n).max_by(|&a, &b| g[a].abs().total_cmp(&g[b].abs())).unwrap();
    let (vp, vm) = (u_max[i] - g[i], -u_max[i] - g[i]);
    let (b_min, b_max) = (vp.min(-vm), vp.max(-vm));
    assert!(b_max > 1.2 * b_min, "joint {i}: the bounds must be asymmetric ({vp}, {vm})");
    let Tp = sc.T;
    let D_inv = D.clone().try_inverse().unwrap();
    let diag_at = |zeta_i: f64| {
        // xi = D^-1 (zeta_i e_i): zeta = D xi has the one coordinate.
        let xi = D_inv.column(i) * zeta_i;
        let mut y = Measurement::zeros(n, 0, 3);
        for j in 0..n {
            y.q[j] = q_f[j] + xi[j];
        }
        let mut c = sc.controller.build(&model, Tp, &sc.seed(&model)).unwrap();
        c.reset();
        let p = DVector::zeros(3);
        let _ = c.step(0, &y, &Desired::task(&p, &p, &p));
        c.diagnostics()[i]
    };
    let between = diag_at(0.5 * (b_min + b_max) * Tp * Tp);
    let inside = diag_at(0.5 * b_min * Tp * Tp);
    println!(
        "joint {i}: B = {b_min:.2} / {b_max:.2}; v_bang between the two zones {between:.3}, inside the smaller {inside}"
    );
    assert!(between != 0.0, "between B_min T^2 and B_max T^2 the law must still be bang-bang");
    assert_eq!(inside, 0.0, "inside B_min T^2 the law is in its terminal zone");
}
