//! Pins the simulator, trajectories and the collocated controllers (§5.2): closed-loop behaviour
//! with assertions that can fail, RK4's order, scenario round trips, allocation-free steps and
//! bad-input errors.

use crate::alloc::allocations;
use crate::common::*;
use flexarm_control::collocated::{Collocated, CollocatedConfig};
use flexarm_control::poles::Pole;
use flexarm_control::scalar::InScalar;
use flexarm_control::{Desired, Law, Measurement};
use flexarm_model::{Model, Sources};
use flexarm_sim::{self as sim, ControllerSpec, Initial, Path as TPath, Scenario, SimError, Trajectory};
use nalgebra::DVector;
use std::path::PathBuf;

/// A scenario by name: shipped (`models/scenarios/`) or a test fixture (`tests/fixtures/scenarios/`).
pub(crate) fn scenario_path(name: &str) -> PathBuf {
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/scenarios").join(format!("{name}.ron"));
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenarios").join(format!("{name}.ron"));
    if shipped.exists() || !fixture.exists() { shipped } else { fixture }
}

pub(crate) fn load(name: &str) -> (Scenario, Model) {
    Scenario::load(scenario_path(name)).unwrap()
}

/// Max |e_i| in % of the radius over [t0, t1].
pub(crate) fn max_err_pct(tr: &sim::Trace, i: usize, t0: f64, t1: f64, radius: f64) -> f64 {
    (0..tr.len()).filter(|&k| tr.t[k] >= t0 && tr.t[k] <= t1).map(|k| tr.error(k, i).abs()).fold(0.0, f64::max) / radius
        * 100.0
}

/// The paper's arm with the fictitious joint welded (a fixed joint): the rigid arm (n = 2, m = 0).
pub(crate) fn rigid_two_link() -> Model {
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let urdf = urdf.replace("name=\"delta1\" type=\"revolute\"", "name=\"delta1\" type=\"fixed\"");
    let ron = ron.replace("fictitious: [(joint: \"delta1\", stiffness: 400.0, damping: 0.0)],", "");
    Model::from_strs(&ron, &urdf, Sources { ron: "rigid.ron", urdf: "rigid.urdf" }).unwrap()
}

#[test]
fn static_compensation_cuts_the_collocated_error() {
    let runs: Vec<(f64, f64)> = ["collocated", "collocated_static"]
        .iter()
        .map(|name| {
            let (sc, model) = load(name);
            let tr = sim::run_scenario(&model, &sc).unwrap();
            assert!(tr.divergence.is_none(), "{name}: {:?}", tr.divergence);
            (max_err_pct(&tr, 0, 0.0, 4.0, 0.2), max_err_pct(&tr, 1, 0.0, 4.0, 0.2))
        })
        .collect();
    let (plain, comp) = (runs[0], runs[1]);
    // The uncompensated y error is dominated by the static sag of the flexible link (> 20 % of the radius).
    assert!(plain.1 > 20.0, "collocated e_y {:.2} %", plain.1);
    assert!(comp.0.max(comp.1) * 3.0 < plain.0.max(plain.1), "compensated {comp:?} vs plain {plain:?}");
    assert!(comp.1 * 5.0 < plain.1, "y error several times smaller: {comp:?} vs {plain:?}");
}

/// On the rigid arm, the collocated law (5.3)-(5.4) with exact parameters tracks the circle with
/// a small error that shrinks with T (the design model (5.2) is a discretisation of the plant).
#[test]
fn collocated_tracks_the_rigid_arm() {
    let model = rigid_two_link();
    let (mut sc, _) = load("collocated");
    let mut errs = Vec::new();
    for T in [0.01, 0.005, 0.0025] {
        sc.T = T;
        sc.h = T / 5.0;
        let tr = sim::run_scenario(&model, &sc).unwrap();
        assert!(tr.divergence.is_none());
        let e = max_err_pct(&tr, 0, 0.0, 6.0, 0.2).max(max_err_pct(&tr, 1, 0.0, 6.0, 0.2));
        errs.push(e);
    }
    assert!(errs[1] < 1.0, "rigid arm tracks within 1 % of the radius at T = 5 ms: {errs:?}");
    assert!(errs[2] < errs[1] * 0.7 && errs[1] < errs[0] * 0.7, "error shrinks with T: {errs:?}");
    // The flexible arm under the same law does far worse: the test separates the two.
    let (sc, flex) = load("collocated");
    let tr = sim::run_scenario(&flex, &sc).unwrap();
    assert!(max_err_pct(&tr, 1, 0.0, 4.0, 0.2) > 20.0 * errs[1]);
}

/// Least-squares fit of `e_k + a e_(k-1) + b e_(k-2) = 0` over `e[3..]`.
pub(crate) fn fit_second_order(e: &[f64]) -> (f64, f64) {
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 3..e.len() {
        let (a, b, y) = (e[k - 1], e[k - 2], -e[k]);
        s11 += a * a;
        s12 += a * b;
        s22 += b * b;
        r1 += a * y;
        r2 += b * y;
    }
    let det = s11 * s22 - s12 * s12;
    ((r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det)
}

/// On the design model (5.2) itself, a discrete rigid plant, the collocated joint error obeys
/// (5.5) with the placed double pole to round-off: this checks the gains (5.4) exactly.
#[test]
fn collocated_error_obeys_5_5_on_the_design_model() {
    let model = rigid_two_link();
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let target = dv(&[0.6, 0.1]);
    for pole in [Pole::Continuous(-20.0), Pole::Discrete(0.8), Pole::Discrete(0.5)] {
        let T = 0.005;
        let config = CollocatedConfig { pole, ..CollocatedConfig::bodur_sezer_1993(false) };
        let mut c = InScalar::new(Collocated::<f64>::new(&model, &config, T, &[0.0, 1.0]), 2, 0, 2);
        let mut ws = flexarm_dynamics::IkWorkspace::new(&model);
        let mut qd = dv(&[0.0, 1.0]);
        flexarm_dynamics::inverse_kinematics(
            &model,
            &mut data,
            &mut ws,
            &target,
            &mut qd,
            &flexarm_dynamics::IkOptions::standard(),
        )
        .unwrap();
        // The discrete plant: (A + T B)(q_(k+1) - q_k) = T^2 (tau - c(q_k, Delta q_k / T)) + A (q_k - q_(k-1)).
        let B = nalgebra::DMatrix::from_diagonal(&DVector::from_column_slice(model.damping()));
        let mut q_prev = &qd + dv(&[0.02, -0.03]);
        let mut q = q_prev.clone();
        let mut e = [Vec::new(), Vec::new()];
        for k in 0..120 {
            let mut y = Measurement::zeros(2, 0, 2);
            y.q.copy_from(&q);
            let tau = c.step(k, &y, &Desired::task(&target, &target, &target)).clone();
            let A = flexarm_dynamics::inertia(&model, &mut data, &q).clone();
            let cq = flexarm_dynamics::bias(&model, &mut data, &q, &((&q - &q_prev) / T)).clone();
            let rhs = (tau - cq) * (T * T) + &A * (&q - &q_prev);
            let dq = (&A + &B * T).lu().solve(&rhs).unwrap();
            q_prev = q.clone();
            q += dq;
            for j in 0..2 {
                e[j].push(qd[j] - q[j]);
            }
        }
        for j in 0..2 {
            let (a, b) = fit_second_order(&e[j][..60]);
            let z0 = pole.z(T);
            assert!(
                (a + 2.0 * z0).abs() < 1e-7 && (b - z0 * z0).abs() < 1e-7,
                "joint {j}, pole {z0}: a = {a}, b = {b}"
            );
        }
    }
}

/// On the continuous rigid arm (RK4, zero-order hold) the fitted poles sit near the placed ones.
#[test]
fn collocated_error_dynamics_have_the_placed_poles() {
    let model = rigid_two_link();
    let (mut sc, _) = load("collocated");
    sc.trajectory = Trajectory {
        path: TPath::Line { from: vec![0.6, 0.1], to: vec![0.6, 0.1] },
        duration: 0.01,
        profile: sim::Profile::Quintic,
    };
    sc.hold_after = 0.6;
    // Start 0.02 rad off the joint-space target.
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let mut ws = flexarm_dynamics::IkWorkspace::new(&model);
    let mut qd = dv(&[0.0, 1.0]);
    flexarm_dynamics::inverse_kinematics(
        &model,
        &mut data,
        &mut ws,
        &dv(&[0.6, 0.1]),
        &mut qd,
        &flexarm_dynamics::IkOptions::standard(),
    )
    .unwrap();
    for T in [0.005, 0.002] {
        let pole = Pole::Continuous(-20.0);
        sc.T = T;
        sc.h = T / 5.0;
        sc.controller = ControllerSpec {
            ik_seed: vec![0.0, 1.0],
            ..ControllerSpec::from(flexarm_control::collocated::CollocatedConfig {
                pole,
                static_compensation: false,
                ik: flexarm_dynamics::IkOptions::standard(),
            })
        };
        sc.initial = Initial::Given { x: vec![qd[0] + 0.02, qd[1] - 0.02], v: vec![0.0, 0.0] };
        let tr = sim::run_scenario(&model, &sc).unwrap();
        for joint in 0..2 {
            let e: Vec<f64> = (0..tr.len()).map(|k| qd[joint] - tr.coord(k, joint)).collect();
            // Fit over the first 0.3 s, where the error is well above round-off.
            let (a, b) = fit_second_order(&e[..(0.3 / T) as usize]);
            let z0 = pole.z(T);
            // Double pole: a = -2 z0, b = z0^2, i.e. mean root -a/2 = z0 and root magnitude sqrt(b) = z0.
            // The plant is the continuous arm under a zero-order hold, not the Euler model (5.2): the
            // torque acts on Delta^2 q with weights 1/2, 1/2 over two periods, which shifts the fitted
            // poles by O(T) (about 0.008 at T = 5 ms). 0.015 still separates 0.909 from e.g. 0.88.
            let (mean_root, magnitude) = (-a / 2.0, b.sqrt());
            assert!(
                (mean_root - z0).abs() < 0.015 && (magnitude - z0).abs() < 0.015,
                "pole {z0} at T = {T}: fitted a = {a}, b = {b} (mean root {mean_root}, |z| {magnitude})"
            );
        }
    }
}

/// RK4 on a spring-mass system (a prismatic fictitious joint, no gravity): x = x0 cos(w t).
#[test]
fn rk4_error_falls_16x_when_h_halves() {
    let urdf = r#"<robot name="sm"><link name="base"/>
      <joint name="s" type="prismatic"><parent link="base"/><child link="mass"/><axis xyz="1 0 0"/></joint>
      <link name="mass"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
    </robot>"#;
    let ron = r#"ModelDescription(name: "sm", urdf: "sm.urdf", fictitious: [(joint: "s", stiffness: 50.0)],
        end_point: (link: "mass"), task_space: Position, gravity: (0.0, 0.0, 0.0))"#;
    let model = Model::from_strs(ron, urdf, Sources { ron: "sm.ron", urdf: "sm.urdf" }).unwrap();
    let w = (50.0f64 / 2.0).sqrt();
    let err = |h: f64| {
        let mut plant = sim::Plant::new(&model);
        plant.x[0] = 0.1;
        let steps = (1.0 / h).round() as usize;
        plant.hold(&DVector::zeros(0), h, steps);
        (plant.x[0] - 0.1 * w.cos()).abs()
    };
    let (e1, e2) = (err(0.02), err(0.01));
    let ratio = e1 / e2;
    assert!((13.0..19.0).contains(&ratio), "RK4 error ratio {ratio} (errors {e1:e}, {e2:e})");
}

#[test]
fn scenario_files_round_trip() {
    for name in ["collocated", "collocated_static"] {
        let (sc, _) = load(name);
        let back = Scenario::from_ron(&sc.to_ron(), "roundtrip").unwrap();
        assert_eq!(back, sc);
    }
}

#[test]
fn bad_scenarios_give_their_errors() {
    let (sc, model) = load("collocated");
    // T not a whole multiple of h.
    let mut s = sc.clone();
    s.h = 0.0015;
    let e = sim::run_scenario(&model, &s).unwrap_err();
    assert!(matches!(e, SimError::BadTiming { .. }), "{e}");
    assert!(e.to_string().contains("not a whole number"), "{e}");
    // Unreachable start (the arm reaches 1 m).
    let mut s = sc.clone();
    s.trajectory.path =
        TPath::Circle { center: (1.5, 0.0), radius: 0.2, start_angle: 0.0, turns: 1.0, counter_clockwise: true };
    let e = sim::run_scenario(&model, &s).unwrap_err();
    assert!(matches!(e, SimError::Initial(_)), "{e}");
    assert!(e.to_string().contains("out of reach") || e.to_string().contains("singular"), "{e}");
    // Malformed RON reports the line.
    let text = std::fs::read_to_string(scenario_path("collocated")).unwrap().replace("T: 0.005,", "T: 0.005,,");
    match Scenario::from_ron(&text, "bad.ron").unwrap_err() {
        SimError::Ron { line, file, .. } => assert!(line > 10 && file == "bad.ron"),
        e => panic!("{e}"),
    }
    // A trajectory of the wrong dimension for the model.
    let mut s = sc.clone();
    s.trajectory.path = TPath::Line { from: vec![0.5, 0.0, 0.0], to: vec![0.6, 0.0, 0.0] };
    assert!(matches!(sim::run_scenario(&model, &s).unwrap_err(), SimError::BadField { .. }));
    // A missing model file names the path.
    let dir = std::env::temp_dir().join("flexarm-bad-scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.ron");
    std::fs::write(&f, sc.to_ron().replace("../bodur_sezer_2link.ron", "nope.ron")).unwrap();
    let e = Scenario::load(&f).unwrap_err();
    assert!(e.to_string().contains("nope.ron"), "{e}");
}

/// A controller's non-default settings survive writing the scenario back (each field skipped only
/// when it is its default): an f32 controller, written and read again.
#[test]
fn non_default_controller_settings_are_written_back() {
    let (mut sc, _) = load("collocated");
    sc.controller = sc.controller.with_precision(flexarm_control::Precision::F32);
    let text = sc.to_ron();
    assert!(text.contains("F32"), "{text}");
    assert_eq!(Scenario::from_ron(&text, "back").unwrap(), sc);
}

/// `integrator: ImplicitSprings` in a scenario file: read, written back, run (the paper's collocated
/// scenario: the same run as RK4's to 1e-4 of the radius), and refused with dc motors, naming the field.
#[test]
fn a_scenario_chooses_its_integrator() {
    let text = std::fs::read_to_string(scenario_path("collocated")).unwrap();
    let implicit = text.replacen("T: 0.005,", "T: 0.005,\n    integrator: ImplicitSprings,", 1);
    let sc = Scenario::from_ron(&implicit, "implicit.ron").unwrap();
    assert_eq!(sc.integrator, sim::Integrator::ImplicitSprings);
    assert_eq!(Scenario::from_ron(&sc.to_ron(), "back").unwrap(), sc);
    let (rk, model) = load("collocated");
    assert_eq!(rk.integrator, sim::Integrator::Rk4, "the default");
    assert!(!rk.to_ron().contains("integrator"), "the default is not written");
    let a = sim::run_scenario(&model, &rk).unwrap();
    let b = sim::run_scenario(&model, &sc).unwrap();
    assert!(a.divergence.is_none() && b.divergence.is_none());
    let pct =
        |tr: &sim::Trace| sim::metrics::RunMetrics::of(tr, &rk.trajectory, model.task_space()).max_pos_err_pct_of_path;
    assert!((pct(&a) - pct(&b)).abs() < 1e-2, "max error {} vs {} % of the path", pct(&a), pct(&b));
    assert_ne!(a.x, b.x, "another integrator ran");
    let (pd, pd_model) = load("bodur_sezer_2link_pd_servo");
    let mut bad = pd.clone();
    bad.integrator = sim::Integrator::ImplicitSprings;
    let e = sim::run_scenario(&pd_model, &bad).unwrap_err();
    assert!(matches!(&e, SimError::BadField { field, .. } if field == "integrator"), "{e}");
    assert!(e.to_string().contains("dc motors"), "{e}");
}

/// The controller's own checks refuse a scenario at load (`Scenario::load`, `load_str`), naming
/// the field: an unstable pole, a NaN pole (said to be no number, not "unstable"), a NaN
/// forgetting factor, an RLS reset bound that is not positive.
#[test]
fn a_controller_the_spec_cannot_build_is_refused_at_load() {
    let path = scenario_path("adaptive");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(Scenario::load_str(&text, &path).is_ok());
    for (from, to, field) in [
        ("fast: Continuous(-60.0)", "fast: Discrete(1.02)", "controller.fast"),
        ("fast: Continuous(-60.0)", "fast: Continuous(NaN)", "is not a finite number"),
        ("fast: Continuous(-60.0)", "fast: Discrete(NaN)", "is not a finite number"),
        ("forgetting: 0.8", "forgetting: NaN", "forgetting"),
        ("reset_above: 50.0", "reset_above: -1.0", "reset_above"),
    ] {
        assert!(text.contains(from), "{from}");
        let bad = text.replace(from, to);
        let e = Scenario::load_str(&bad, &path).unwrap_err();
        assert!(e.to_string().contains(field), "{to}: {e}");
    }
}

/// IK reports an unreachable target and a singular one, without panicking.
#[test]
fn inverse_kinematics_errors() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let mut ws = flexarm_dynamics::IkWorkspace::new(&model);
    let opts = flexarm_dynamics::IkOptions::standard();
    let mut x = dv(&[0.0, 1.0, 0.0]);
    let e =
        flexarm_dynamics::inverse_kinematics(&model, &mut data, &mut ws, &dv(&[1.2, 0.3]), &mut x, &opts).unwrap_err();
    assert!(
        matches!(e, flexarm_dynamics::IkError::OutOfReach { .. } | flexarm_dynamics::IkError::Singular { .. }),
        "{e}"
    );
    let mut x = dv(&[0.3, 0.0, 0.0]);
    let e =
        flexarm_dynamics::inverse_kinematics(&model, &mut data, &mut ws, &dv(&[0.5, 0.5]), &mut x, &opts).unwrap_err();
    assert!(matches!(e, flexarm_dynamics::IkError::Singular { .. }), "{e}");
    // And a reachable one converges to the elbow q2 > 0 branch.
    let mut x = dv(&[0.0, 1.0, 0.0]);
    flexarm_dynamics::inverse_kinematics(&model, &mut data, &mut ws, &dv(&[0.7, 0.0]), &mut x, &opts).unwrap();
    assert!(x[1] > 0.0);
    let p = flexarm_dynamics::end_point(&model, &mut data, &x);
    assert!((p[0] - 0.7).abs() < 1e-12 && p[1].abs() < 1e-12);
}

/// At rest in static equilibrium under the controller's first torque: the run's first sample has
/// zero velocity and the deflection sags under gravity with the sign of -K_s^-1 c_delta.
#[test]
fn default_initial_state_is_static_equilibrium() {
    let (sc, model) = load("collocated");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.v[..3].iter().all(|v| *v == 0.0));
    // After one period the arm has barely moved: equilibrium, not a free fall.
    let dx = (0..3).map(|i| (tr.coord(1, i) - tr.coord(0, i)).abs()).fold(0.0, f64::max);
    assert!(dx < 1e-6, "moved {dx:e} rad in the first period");
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let x0 = DVector::from_column_slice(&tr.x[..3]);
    let g = flexarm_dynamics::gravity(&model, &mut data, &x0).clone();
    let expect = -g[2] / 400.0;
    assert!((tr.delta(0, 0) - expect).abs() < 1e-9, "delta0 {} vs -c_delta/K_s {expect}", tr.delta(0, 0));
    assert!(tr.delta(0, 0) < 0.0, "the link sags (negative rotation about z under -y gravity)");
}

#[test]
fn collocated_step_and_plant_step_allocate_nothing() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    for static_compensation in [false, true] {
        let law = Collocated::<f64>::new(
            &model,
            &CollocatedConfig::bodur_sezer_1993(static_compensation),
            0.005,
            &[0.0, 1.0],
        );
        let mut c = InScalar::new(law, 2, 1, 2);
        let mut y = Measurement::zeros(2, 1, 2);
        y.q.copy_from(&dv(&[-0.8, 1.6]));
        let (p0, p1, p2) = (dv(&[0.7, 0.0]), dv(&[0.7, 0.001]), dv(&[0.7, 0.002]));
        let _ = c.step(0, &y, &Desired::task(&p1, &p0, &p0));
        let (count, _) = allocations(|| {
            for k in 1..1000 {
                y.q[0] += 1e-4;
                let _ = c.step(k, &y, &Desired::task(&p2, &p1, &p0));
            }
        });
        assert_eq!(count, 0, "collocated step allocated {count} times");
        // reset + first step also allocate nothing.
        let (count, _) = allocations(|| {
            c.reset();
            let _ = c.step(0, &y, &Desired::task(&p1, &p0, &p0));
        });
        assert_eq!(count, 0);
    }
    let mut plant = sim::Plant::new(&model);
    plant.x.copy_from(&dv(&[-0.8, 1.6, 0.0]));
    let tau = dv(&[10.0, 5.0]);
    let (count, _) = allocations(|| {
        for _ in 0..1000 {
            plant.hold(&tau, 0.001, 5);
        }
    });
    assert_eq!(count, 0, "plant step allocated {count} times");
}

#[test]
fn sensors_add_seeded_noise_and_quantisation() {
    use flexarm_sim::sensors::{Rng, measure};
    let cfg = sim::SensorConfig {
        q: sim::Channel { quantum: 0.01, ..sim::Channel::ideal() },
        delta: sim::Channel { noise_std: 1e-3, ..sim::Channel::ideal() },
        p: sim::Channel { noise_std: 1e-3, ..sim::Channel::ideal() },
        seed: 42,
        qdot: sim::Channel::ideal(),
        strain_gauges: None,
    };
    let x = dv(&[0.123456, 0.987654, 0.01]);
    let p = dv(&[0.7, 0.0]);
    let run = |seed: u64| {
        let mut rng = Rng::new(seed);
        let mut y = Measurement::zeros(2, 1, 2);
        let mut ys = Vec::new();
        let mut lines = flexarm_sim::sensors::SensorState::new(&cfg, 2, 1, 2);
        for k in 0..2000 {
            measure(&cfg, &mut rng, &mut lines, k, 2, &x, &x, &p, &mut y);
            ys.push(y.clone());
        }
        ys
    };
    let (a, b, c) = (run(42), run(42), run(43));
    assert_eq!(a, b, "seeded: reproducible");
    assert_ne!(a, c, "another seed gives other noise");
    assert_eq!(a[0].q.as_slice(), &[0.12, 0.99], "quantised to 0.01");
    let e: Vec<f64> = a.iter().map(|y| y.p[0] - 0.7).collect();
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let std = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
    assert!(mean.abs() < 1e-4 && (std - 1e-3).abs() < 1e-4, "noise mean {mean:e}, std {std:e}");
}

/// A channel slower than the loop (`every`) and late (`latency`) delivers, at sample k, the sample
/// it took at the last multiple of `every` at or before k - latency (the first before that); an
/// encoder's counts set its quantum; the immediate channels are untouched. Allocation-free.
#[test]
fn slow_late_channels_and_encoders_deliver_what_a_real_sensor_would() {
    use flexarm_sim::sensors::{Rng, SensorState, measure};
    let counts = 4096.0;
    let cfg = sim::SensorConfig {
        q: sim::Channel { counts_per_rev: counts, ..sim::Channel::ideal() },
        delta: sim::Channel::ideal(),
        p: sim::Channel { every: 3, latency: 2, ..sim::Channel::ideal() },
        seed: 1,
        qdot: sim::Channel { latency: 1, ..sim::Channel::ideal() },
        strain_gauges: None,
    };
    cfg.validate().unwrap();
    let (mut rng, mut lines) = (Rng::new(1), SensorState::new(&cfg, 2, 1, 2));
    let mut y = Measurement::zeros(2, 1, 2);
    let step = std::f64::consts::TAU / counts;
    for k in 0..40usize {
        let t = k as f64;
        let x = dv(&[0.3 + 0.01 * t, -0.2 - 0.003 * t, 0.001 * t]);
        let v = dv(&[10.0 + t, 20.0 + t, 0.0]);
        let p = dv(&[t, -t]);
        let (count, _) = allocations(|| measure(&cfg, &mut rng, &mut lines, k, 2, &x, &v, &p, &mut y));
        assert_eq!(count, 0);
        // The camera: taken at 0, 3, 6, ...; delivered 2 periods late, held in between.
        let want = if k < 2 { 0.0 } else { ((k - 2) / 3 * 3) as f64 };
        assert_eq!(y.p.as_slice(), &[want, -want], "k = {k}");
        // The tachometers one period late.
        let wv = if k == 0 { 10.0 } else { 10.0 + t - 1.0 };
        assert_eq!(y.qdot[0], wv, "k = {k}");
        // The encoders: whole counts, within half a count of the truth.
        for i in 0..2 {
            let c = y.q[i] / step;
            assert!((c - c.round()).abs() < 1e-9 && (y.q[i] - x[i]).abs() <= 0.5 * step + 1e-15);
        }
        assert_eq!(y.delta[0], x[2], "the ideal channel is immediate");
    }
    // Refusals name the channel and the field.
    for (edit, field) in [
        (sim::Channel { every: 0, ..sim::Channel::ideal() }, "p.every"),
        (sim::Channel { latency: sim::sensors::MAX_LATENCY + 1, ..sim::Channel::ideal() }, "p.latency"),
        (sim::Channel { counts_per_rev: -1.0, ..sim::Channel::ideal() }, "p.counts_per_rev"),
        (
            sim::Channel { counts_per_rev: 1.0, quantum: 0.1, ..sim::Channel::ideal() },
            "p: give quantum or counts_per_rev",
        ),
    ] {
        let bad = sim::SensorConfig { p: edit, ..cfg.clone() };
        let e = bad.validate().unwrap_err();
        assert!(e.starts_with(field), "{e}");
    }
}

/// The end point measured by a camera slower than the loop and late: the composite law (3.10) +
/// (3.15), which feeds back the measured end point, against the same run with immediate sensors.
/// The options leave a run unchanged when at their defaults, and written explicitly.
#[test]
fn a_late_end_point_sensor_costs_the_composite_law_its_accuracy() {
    let (sc, model) = crate::sim::load("noncollocated");
    let base = sim::run_scenario(&model, &sc).unwrap();
    let mut same = sc.clone();
    same.sensors.p = sim::Channel { every: 1, latency: 0, ..same.sensors.p };
    assert_eq!(sim::run_scenario(&model, &same).unwrap().x, base.x, "defaults written out change nothing");
    let err = |tr: &sim::Trace| sim::RunMetrics::of(tr, &sc.trajectory, model.task_space());
    let e0 = err(&base);
    // (every, latency, the max error in % of the path that docs/models.md quotes).
    let cases = [(1, 0, 1.67), (1, 1, 2.89), (1, 2, 62.55), (2, 0, 2.22), (4, 0, 3.83)];
    let mut errs = Vec::new();
    for (every, latency, quoted) in cases {
        let mut s = sc.clone();
        s.sensors.p = sim::Channel { every, latency, ..s.sensors.p };
        let tr = sim::run_scenario(&model, &s).unwrap();
        let m = err(&tr);
        assert!(!m.diverged, "every {every}, latency {latency}: diverged");
        assert!(
            (m.max_pos_err_pct_of_path - quoted).abs() < 0.005,
            "every {every}, latency {latency}: {}",
            m.max_pos_err_pct_of_path
        );
        errs.push(m.max_pos_err_pct_of_path);
    }
    assert_eq!(errs[0], e0.max_pos_err_pct_of_path);
    // Later and slower is worse.
    assert!(errs[0] < errs[1] && errs[1] < errs[2] && errs[0] < errs[3] && errs[3] < errs[4], "{errs:?}");
}

#[test]
fn trajectories_are_rest_to_rest_and_follow_their_paths() {
    let circle = Trajectory::bodur_sezer_circle();
    let mut o = [0.0; 2];
    circle.at(0.0, &mut o);
    assert!((o[0] - 0.7).abs() < 1e-15 && o[1].abs() < 1e-15, "starts at (0.7, 0)");
    circle.at(2.0, &mut o);
    assert!((o[0] - 0.3).abs() < 1e-12 && o[1].abs() < 1e-12, "half way at (0.3, 0)");
    circle.at(1.0, &mut o);
    assert!(o[1] > 0.0, "counter-clockwise: above the x axis after a quarter");
    for profile in [sim::Profile::Quintic, sim::Profile::Trapezoidal { accel_fraction: 0.25 }] {
        let (s0, v0, _) = profile.eval(0.0, 4.0);
        let (s1, v1, _) = profile.eval(4.0, 4.0);
        assert_eq!((s0, v0, s1, v1), (0.0, 0.0, 1.0, 0.0));
        // s_dot integrates to s.
        let n = 4000;
        let integral: f64 =
            (0..n).map(|i| profile.eval((i as f64 + 0.5) * 4.0 / n as f64, 4.0).1 * 4.0 / n as f64).sum();
        assert!((integral - 1.0).abs() < 1e-6, "{profile:?}: {integral}");
    }
    let line = Trajectory {
        path: TPath::Line { from: vec![0.5, 0.1], to: vec![0.6, -0.1] },
        duration: 1.0,
        profile: sim::Profile::Quintic,
    };
    line.at(0.5, &mut o);
    assert!((o[0] - 0.55).abs() < 1e-12 && o[1].abs() < 1e-12);
    let samples = Trajectory {
        path: TPath::Samples { dt: 0.1, points: vec![vec![0.5, 0.0], vec![0.6, 0.2], vec![0.7, 0.2]] },
        duration: 0.2,
        profile: sim::Profile::Quintic,
    };
    samples.at(0.05, &mut o);
    assert!((o[0] - 0.55).abs() < 1e-12 && (o[1] - 0.1).abs() < 1e-12, "linear interpolation");
    samples.at(5.0, &mut o);
    assert_eq!(o, [0.7, 0.2], "held after the last sample");
    let bad = Trajectory {
        path: TPath::Samples { dt: 0.1, points: vec![vec![0.5, 0.0], vec![0.6]] },
        duration: 0.2,
        profile: sim::Profile::Quintic,
    };
    assert!(bad.validate().unwrap_err().contains("point 1"));
}

/// Fu's computed torque (5.3-65) as a baseline: exact-model computed torque tracks the rigid arm,
/// its simplified form (diagonal inertia, gravity only) less well, and on the flexible arm both
/// leave the static sag, like the collocated law.
#[test]
fn fu_computed_torque_baseline() {
    let rigid = rigid_two_link();
    let err = |tr: &sim::Trace| max_err_pct(tr, 0, 0.0, 6.0, 0.2).max(max_err_pct(tr, 1, 0.0, 6.0, 0.2));
    let (full, model) = load("computed_torque");
    let (simple, _) = load("computed_torque_simplified");
    let e_full = err(&sim::run_scenario(&rigid, &full).unwrap());
    let e_simple = err(&sim::run_scenario(&rigid, &simple).unwrap());
    println!("computed torque on the rigid arm: full {e_full:.3} %, simplified {e_simple:.3} %");
    assert!(e_full < 1.0, "full computed torque tracks the rigid arm: {e_full}");
    assert!(e_simple > 1.5 * e_full, "neglecting coupling costs accuracy: {e_simple} vs {e_full}");
    let tr = sim::run_scenario(&model, &full).unwrap();
    assert!(max_err_pct(&tr, 1, 0.0, 4.0, 0.2) > 20.0, "the flexible arm sags under a rigid-model law");
}

/// A single joint about a vertical axis (gravity along the axis, no gravity torque): `J q_ddot +
/// B q_dot = tau` exactly, so the dc-motor stage's armature integration can be checked against the
/// closed form of the linear system (5.3-15)-(5.3-18), `d/dt [q_dot; i] = M [q_dot; i] + [0; V/L_a]`,
/// by a matrix exponential.
#[test]
fn dc_motor_stage_matches_the_linear_closed_form() {
    let urdf = r#"<?xml version="1.0"?><robot name="one"><link name="base_link"/>
      <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><dynamics damping="0.3"/></joint>
      <link name="l1"><inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="2.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.0417" iyz="0" izz="0.0417"/></inertial></link>
      <joint name="tipj" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.5 0 0" rpy="0 0 0"/></joint><link name="tip"/></robot>"#;
    let ron = r#"ModelDescription(name: "one", urdf: "one.urdf", actuators: [(joint: "j1", reflected_inertia: 0.4)],
      end_point: (link: "tip", offset: (0.0, 0.0, 0.0)), task_space: Position, gravity: (0.0, 0.0, -9.81))"#;
    let model = Model::from_strs(ron, urdf, Sources { ron: "one.ron", urdf: "one.urdf" }).unwrap();
    let mut data = flexarm_dynamics::Data::<f64>::new(&model);
    let J = flexarm_dynamics::inertia(&model, &mut data, &dv(&[0.0]))[(0, 0)];
    let B = model.damping()[0];
    let motor = sim::DcMotor {
        K_a: 0.3,
        K_b: 0.25,
        R_a: 2.0,
        L_a: 0.01,
        n: 0.1,
        V_max: 50.0,
        curve: sim::VoltageCurve::Linear,
    };
    let V = 12.0;
    let mut plant = sim::Plant::new(&model);
    let h = 1e-4;
    let steps = 500;
    plant.hold_voltage(std::slice::from_ref(&motor), &dv(&[V]), h, steps);
    // Closed form: z = [q_dot, i, 1], z_dot = Mz.
    let (n, Ka, Kb, R, L) = (motor.n, motor.K_a, motor.K_b, motor.R_a, motor.L_a);
    #[rustfmt::skip]
    let M = nalgebra::Matrix3::new(
        -B / J, Ka / (n * J), 0.0,
        -Kb / (n * L), -R / L, V / L,
        0.0, 0.0, 0.0,
    );
    let z = (M * (h * steps as f64)).exp() * nalgebra::Vector3::new(0.0, 0.0, 1.0);
    assert!((plant.v[0] - z[0]).abs() < 1e-8 * z[0].abs(), "q_dot {} vs {}", plant.v[0], z[0]);
    assert!((plant.current[0] - z[1]).abs() < 1e-8 * z[1].abs(), "i {} vs {}", plant.current[0], z[1]);
    // The drive's conversion inverts the motor statically: at rest the commanded torque is produced.
    let v = motor.voltage(5.0, 0.0);
    assert!((motor.joint_torque(motor.static_current(v, 0.0)) - 5.0).abs() < 1e-12);
    // The supply limits the torque: K_a V_max / (R_a n) at rest.
    let v = motor.voltage(1e6, 0.0);
    assert_eq!(v, motor.V_max);
    // Dead band and table.
    assert_eq!(sim::VoltageCurve::DeadBand { dead_band: 1.0 }.apply(0.5), 0.0);
    assert_eq!(sim::VoltageCurve::DeadBand { dead_band: 1.0 }.apply(-3.0), -2.0);
    let table = sim::VoltageCurve::Table { points: vec![(1.0, 0.0), (11.0, 10.0), (20.0, 12.0)] };
    assert_eq!(table.apply(6.0), 5.0);
    assert_eq!(table.apply(-30.0), -12.0);
}

/// With fast, unsaturated motors the dc-motor stage gives nearly the ideal run; a dead band
/// costs accuracy; a bad motor is refused by field.
#[test]
fn dc_motors_on_the_puma() {
    let (mut sc, model) = load("puma560_3j_computed_torque");
    let ideal = sim::run_scenario(&model, &sc).unwrap();
    let gears = [1.0 / 62.6111, 1.0 / 107.815, 1.0 / 53.7063];
    let motors: Vec<sim::DcMotor> =
        gears.iter().map(|&n| sim::DcMotor { L_a: 0.0, V_max: 1e3, ..sim::DcMotor::illustrative(n) }).collect();
    sc.actuator = sim::Actuator::DcMotors(motors.clone());
    let fast = sim::run_scenario(&model, &sc).unwrap();
    assert!(fast.divergence.is_none());
    let err = |tr: &sim::Trace| {
        (0..tr.len())
            .map(|k| (0..3).map(|i| tr.joint_error(k, i).unwrap().abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max)
    };
    let (e_ideal, e_fast) = (err(&ideal), err(&fast));
    assert!(e_fast < 3.0 * e_ideal + 1e-4, "fast motors track like ideal torque: {e_fast} vs {e_ideal}");
    assert_eq!(fast.volts.len(), 3 * fast.len());
    let dead: Vec<sim::DcMotor> = motors
        .iter()
        .map(|m| sim::DcMotor { curve: sim::VoltageCurve::DeadBand { dead_band: 2.0 }, ..m.clone() })
        .collect();
    sc.actuator = sim::Actuator::DcMotors(dead);
    let e_dead = err(&sim::run_scenario(&model, &sc).unwrap());
    assert!(e_dead > 2.0 * e_fast, "a dead band costs accuracy: {e_dead} vs {e_fast}");
    sc.actuator = sim::Actuator::DcMotors(vec![sim::DcMotor { n: 2.0, ..motors[0].clone() }; 3]);
    match sim::run_scenario(&model, &sc) {
        Err(SimError::BadField { field, reason }) => {
            assert!(field == "actuator" && reason.contains("n = 2"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}

/// `Trajectory::rates` against central finite differences of `Trajectory::at` (and its acceleration
/// against differences of the rates), for every analytic path (circles both ways, a line, a joint
/// move) and every profile, away from the trapezoid's corners; the profile's end values (0 and 1,
/// at rest); and a circle's `angular_rate` against the difference of its angle.
#[test]
fn trajectory_rates_are_the_derivatives_of_the_path() {
    use sim::Profile;
    let d = 2.0;
    let paths = [
        TPath::Circle { center: (0.5, 0.0), radius: 0.2, start_angle: 0.3, turns: 1.0, counter_clockwise: true },
        TPath::Circle { center: (0.1, -0.2), radius: 0.15, start_angle: -1.0, turns: 0.5, counter_clockwise: false },
        TPath::Line { from: vec![0.2, -0.1, 0.4], to: vec![0.6, 0.3, 0.1] },
        TPath::JointMove { from: vec![0.0, 0.7, 3.1], to: vec![0.8, 1.2, 2.5] },
    ];
    let f = 0.25;
    for profile in [Profile::Quintic, Profile::Trapezoidal { accel_fraction: f }] {
        let (s0, sd0, _) = profile.eval(0.0, d);
        let (s1, sd1, _) = profile.eval(d, d);
        assert!(
            s0.abs() < 1e-15 && (s1 - 1.0).abs() < 1e-12 && sd0.abs() < 1e-12 && sd1.abs() < 1e-12,
            "{profile:?} ends"
        );
        for path in &paths {
            let tr = Trajectory { path: path.clone(), duration: d, profile };
            let n = tr.dim();
            let (mut p, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (mut pp, mut pm, mut vp, mut vm, mut scratch) =
                (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let h = 1e-5;
            for k in 1..40 {
                let t = k as f64 * d / 40.0;
                if matches!(profile, Profile::Trapezoidal { .. })
                    && ((t - f * d).abs() < 2.0 * h || (t - (1.0 - f) * d).abs() < 2.0 * h)
                {
                    continue;
                }
                tr.rates(t, &mut p, &mut v, &mut a);
                tr.at(t + h, &mut pp);
                tr.at(t - h, &mut pm);
                tr.rates(t + h, &mut scratch, &mut vp, &mut vec![0.0; n]);
                tr.rates(t - h, &mut scratch, &mut vm, &mut vec![0.0; n]);
                for i in 0..n {
                    let (fv, fa) = ((pp[i] - pm[i]) / (2.0 * h), (vp[i] - vm[i]) / (2.0 * h));
                    assert!(
                        (v[i] - fv).abs() < 1e-6 * (1.0 + fv.abs()),
                        "{profile:?} {path:?} t {t} rate {i}: {} vs {fv}",
                        v[i]
                    );
                    assert!(
                        (a[i] - fa).abs() < 1e-5 * (1.0 + fa.abs()),
                        "{profile:?} {path:?} t {t} acc {i}: {} vs {fa}",
                        a[i]
                    );
                }
                if let TPath::Circle { center, .. } = path {
                    let angle = |q: &[f64]| (q[1] - center.1).atan2(q[0] - center.0);
                    let mut dth = angle(&pp) - angle(&pm);
                    dth -= std::f64::consts::TAU * (dth / std::f64::consts::TAU).round();
                    let (thd, _) = tr.angular_rate(t);
                    assert!(
                        (thd - dth / (2.0 * h)).abs() < 1e-6 * (1.0 + thd.abs()),
                        "{path:?} t {t}: angular rate {thd}"
                    );
                }
            }
        }
    }
}

/// `RunMetrics::of` by hand on a run held 3 s after its 4-s path (so that the 2-s window after the
/// path is a strict part of the hold): the residual vibration is the largest standard deviation of
/// a deflection over `(duration, duration + 2]`, and the error in % of the path is the largest
/// position error over the radius.
#[test]
fn run_metrics_by_hand() {
    let (mut sc, model) = load("noncollocated");
    sc.hold_after = 3.0;
    let tr = sim::run_scenario(&model, &sc).unwrap();
    let m = sim::metrics::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
    let dur = sc.trajectory.duration;
    let window: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] > dur + 1e-9 && tr.t[k] <= dur + 2.0 + 1e-9).collect();
    assert!(tr.t[tr.len() - 1] > dur + 2.5 && window.len() > 100, "the hold outlasts the window");
    let d: Vec<f64> = window.iter().map(|&k| tr.delta(k, 0)).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let std = (d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / d.len() as f64).sqrt();
    assert!((m.residual_vibration_rad - std).abs() <= 1e-12 * std, "residual {} vs {std}", m.residual_vibration_rad);
    let path: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] <= dur + 1e-9).collect();
    let max_pos = path.iter().map(|&k| (tr.error(k, 0).powi(2) + tr.error(k, 1).powi(2)).sqrt()).fold(0.0, f64::max);
    assert!(
        (m.max_pos_err_m - max_pos).abs() <= 1e-12 * max_pos,
        "max position error {} vs {max_pos}",
        m.max_pos_err_m
    );
    let pct = max_pos / 0.2 * 100.0;
    assert!((m.max_pos_err_pct_of_path - pct).abs() <= 1e-10 * pct, "{} % vs {pct} %", m.max_pos_err_pct_of_path);
}

/// `sweep::quantile`: the ends are the minimum and maximum, interior quantiles interpolate
/// linearly between order statistics, NaNs are dropped, and no values give NaN.
#[test]
fn quantiles_by_hand() {
    let v = [4.0, f64::NAN, 1.0, 3.0, 2.0, 10.0];
    assert_eq!(sim::sweep::quantile(&v, 0.0), 1.0);
    assert_eq!(sim::sweep::quantile(&v, 1.0), 10.0);
    assert_eq!(sim::sweep::quantile(&v, 0.5), 3.0);
    // Sorted 1 2 3 4 10: q = 0.9 sits at 3.6 of 4 steps: 4 + 0.6 (10 - 4).
    assert!((sim::sweep::quantile(&v, 0.9) - 7.6).abs() < 1e-12);
    assert!((sim::sweep::quantile(&v, 0.1) - 1.4).abs() < 1e-12);
    assert!(sim::sweep::quantile(&[f64::NAN], 0.5).is_nan());
    assert!(sim::sweep::quantile(&[], 0.5).is_nan());
}

/// The trace's size bound is on the whole run, path and hold together: a 1-s path held for 1e9 s
/// is refused naming the field, before anything is allocated.
#[test]
fn a_run_too_long_in_its_hold_is_refused() {
    let (mut sc, model) = load("noncollocated");
    sc.trajectory.duration = 1.0;
    sc.hold_after = 1e9;
    let e = sc.validate(&model).unwrap_err().to_string();
    assert!(e.contains("trajectory.duration + hold_after"), "{e}");
}

/// `--set FIELD=VALUE` (`sim::edit`): `parse` splits at the first `=` and trims, refusing an empty
/// field or value; `apply` replaces a nested field, inserts a missing one, and refuses a path
/// through a value that is not a struct with named fields (a wrapped unit variant, `Some(B)`).
#[test]
fn set_edits_by_hand() {
    use sim::edit::{apply, parse};
    assert_eq!(parse(" T = 0.002 "), Ok(("T", "0.002")));
    assert_eq!(parse("a=b=c"), Ok(("a", "b=c")));
    for bad in ["T=", "=3", "T", "  =  "] {
        assert!(parse(bad).is_err(), "`{bad}` accepted");
    }
    let text = "S(a: Some(B), c: 1, d: D(e: 2, f: Some(G(h: 3))))";
    assert_eq!(apply(text, "c", "5").unwrap(), "S(a: Some(B), c: 5, d: D(e: 2, f: Some(G(h: 3))))");
    assert_eq!(apply(text, "d.f.h", "4").unwrap(), "S(a: Some(B), c: 1, d: D(e: 2, f: Some(G(h: 4))))");
    assert_eq!(apply(text, "d.x", "7").unwrap(), "S(a: Some(B), c: 1, d: D(x: 7, e: 2, f: Some(G(h: 3))))");
    let e = apply(text, "a.x", "1").unwrap_err();
    assert!(e.contains("`a` is not a struct with named fields"), "{e}");
    // And on a shipped scenario: the edited text loads with the new value.
    let path = scenario_path("noncollocated");
    let src = std::fs::read_to_string(&path).unwrap();
    let edited = apply(&src, "controller.parameters", "MeasuredState").unwrap();
    let sc = Scenario::from_ron(&edited, "noncollocated.ron").unwrap();
    match sc.controller.law {
        flexarm_control::spec::LawConfig::Composite(flexarm_control::composite::CompositeConfig {
            parameters, ..
        }) => {
            assert_eq!(parameters, flexarm_control::composite::ParameterSource::MeasuredState)
        }
        other => panic!("{other:?}"),
    }
}
