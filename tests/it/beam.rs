//! Flexible links from beam properties: the generated bulk model against the Euler-Bernoulli
//! continuum (clamped-free modes and their convergence, static deflections, the pinned hub with
//! hub inertia), and the refusals.

use flexarm_model::beam::{BeamRule, CLAMPED_FREE_BETA_L, hub_beam_roots};
use flexarm_model::generate::beam_on_hub;
use flexarm_model::{Model, Sources};
use flexarm_timescale::modes::{Joints, modes};
use nalgebra::DVector;

fn clamped_free_errors(N: usize, rule: BeamRule) -> [f64; 3] {
    let (EI, rho_A, L) = (2.0, 3.0, 1.5);
    let m = beam_on_hub(N, rule, EI, rho_A, L, 0.0, 0.0).unwrap();
    let md = modes(&m, &DVector::zeros(m.nv()), Joints::Locked).unwrap();
    let mut e = [f64::NAN; 3];
    for (k, bl) in CLAMPED_FREE_BETA_L.iter().enumerate() {
        if k < md.omega.len() {
            let exact = bl * bl * (EI / (rho_A * L.powi(4))).sqrt();
            e[k] = (md.omega[k] - exact) / exact;
        }
    }
    e
}

/// Clamped-free modes (hub locked) against Euler-Bernoulli, beta_n L = 1.8751, 4.6941, 7.8548:
/// with Hencky's rule mode 1 within 1 % and mode 2 within 3 % at N = 8, fitted order >= 1.8 over
/// N = 2..32 for modes 1-2 and 4..32 for mode 3; the naive rule is about 11 % low on mode 1 at N = 8 and converges
/// like 1/N.
#[test]
fn clamped_free_modes_converge_to_euler_bernoulli() {
    let e8 = clamped_free_errors(8, BeamRule::Hencky);
    println!("Hencky N = 8: relative errors {e8:.4?}");
    assert!(e8[0].abs() < 0.01 && e8[1].abs() < 0.03, "{e8:?}");
    let naive = clamped_free_errors(8, BeamRule::Uniform);
    println!("uniform EI/l, N = 8: {naive:.4?}");
    assert!(naive[0] < -0.08 && naive[0] > -0.14, "the naive rule is about 11 % low: {naive:?}");
    let all = [2usize, 4, 8, 16, 32];
    for (rule, min_order, max_order) in [(BeamRule::Hencky, 1.8, 2.5), (BeamRule::Uniform, 0.8, 1.2)] {
        for mode in 0..3 {
            // N = 2..32 (mode 3 needs N >= 3: from 4); least-squares slope of log|e| against log N.
            let ns: Vec<usize> = all.iter().copied().filter(|&n| n > mode).collect();
            let errs: Vec<[f64; 3]> = ns.iter().map(|&n| clamped_free_errors(n, rule)).collect();
            let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
            let ys: Vec<f64> = errs.iter().map(|e| e[mode].abs().ln()).collect();
            let k = xs.len() as f64;
            let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
            let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
                / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
            println!(
                "{rule:?} mode {}: errors {:.3?}, order {:.2}",
                mode + 1,
                errs.iter().map(|e| e[mode]).collect::<Vec<_>>(),
                -slope
            );
            assert!(-slope >= min_order && -slope <= max_order, "{rule:?} mode {}: order {}", mode + 1, -slope);
        }
    }
}

/// Static tip deflection with the hub locked: under a tip load P within 1 % of `P L^3 / 3EI` at
/// N = 8 (the chain's own closed form, `P l^3/EI (N^2/2 + sum (N-i)^2)`, to 1e-12), and under the
/// beam's own weight (the distributed load `w = rho_A g`) against `w L^4 / 8EI`.
#[test]
fn static_tip_deflections_match_the_continuum() {
    use flexarm_dynamics::{self as dy, Data};
    let (EI, rho_A, L, g) = (5.0, 2.0, 1.2, 9.81);
    for N in [8usize, 32] {
        let m = beam_on_hub(N, BeamRule::Hencky, EI, rho_A, L, 0.0, -g).unwrap();
        let (n, mm) = (m.n(), m.m());
        let x = DVector::zeros(m.nv());
        let mut d = Data::<f64>::new(&m);
        let J = dy::jacobian(&m, &mut d, &x).clone();
        let Jd = J.view((1, n), (1, mm)).transpose().into_owned(); // y row, fictitious columns
        let Kinv = DVector::from_iterator(mm, m.stiffness().iter().map(|k| 1.0 / k));
        // Tip load P in +y: delta = K^-1 J_d^T P, tip deflection J_d delta.
        let P = 1.0;
        let y_tip: f64 = (0..mm).map(|i| Jd[i] * Kinv[i] * Jd[i] * P).sum();
        let exact = P * L.powi(3) / (3.0 * EI);
        let l = L / N as f64;
        let chain = P * l.powi(3) / EI * ((N * N) as f64 / 2.0 + (1..N).map(|i| ((N - i) as f64).powi(2)).sum::<f64>());
        println!(
            "N = {N}: tip load {y_tip:.6e} (chain closed form {chain:.6e}, continuum {exact:.6e}, {:+.3} %)",
            (y_tip / exact - 1.0) * 100.0
        );
        assert!((y_tip - chain).abs() < 1e-12 * chain);
        if N == 8 {
            assert!((y_tip / exact - 1.0).abs() < 0.01);
        }
        // Own weight: K delta = -g_delta at delta = 0 (small deflection).
        let gv = dy::gravity(&m, &mut d, &x).clone();
        let y_w: f64 = -(0..mm).map(|i| Jd[i] * Kinv[i] * gv[n + i]).sum::<f64>();
        let exact_w = -rho_A * g * L.powi(4) / (8.0 * EI);
        println!("N = {N}: own weight {y_w:.6e} (continuum {exact_w:.6e}, {:+.3} %)", (y_w / exact_w - 1.0) * 100.0);
        assert!((y_w / exact_w - 1.0).abs() < if N == 8 { 0.02 } else { 0.002 });
    }
}

/// The rotating-arm case: the hub free (no torque) with hub inertia J_h (as the hub joint's
/// reflected inertia); the model's flexible modes against the roots of the frequency equation,
/// for a light, a comparable and a heavy hub (`hub_beam_roots`, derived in its documentation);
/// the equation's limits are the pinned-free (tan x = tanh x) and clamped-free roots.
#[test]
fn a_free_hub_with_inertia_matches_its_frequency_equation() {
    let (EI, rho_A, L): (f64, f64, f64) = (2.0, 1.0, 1.0);
    let light = hub_beam_roots(1e-9, 2);
    assert!((light[0] - 3.926_602).abs() < 1e-4 && (light[1] - 7.068_583).abs() < 1e-4, "pinned-free: {light:?}");
    let heavy = hub_beam_roots(1e9, 2);
    assert!((heavy[0] - CLAMPED_FREE_BETA_L[0]).abs() < 1e-4, "clamped-free: {heavy:?}");
    for ratio in [0.05, 0.3, 2.0] {
        let jh = ratio * rho_A * L.powi(3);
        let m = beam_on_hub(32, BeamRule::Hencky, EI, rho_A, L, jh, 0.0).unwrap();
        let md = modes(&m, &DVector::zeros(m.nv()), Joints::Free).unwrap();
        let roots = hub_beam_roots(ratio, 2);
        for k in 0..2 {
            let exact = roots[k].powi(2) * (EI / (rho_A * L.powi(4))).sqrt();
            let e = md.omega[k] / exact - 1.0;
            println!(
                "J_h / (rho_A L^3) = {ratio}: mode {}: model {:.5} rad/s, frequency equation {exact:.5} ({:+.3} %)",
                k + 1,
                md.omega[k],
                e * 100.0
            );
            assert!(e.abs() < 0.01, "mode {}: {e}", k + 1);
        }
    }
}

/// Each bad beam is refused naming the link and the field; the model summary states the rule.
#[test]
fn bad_beams_are_refused_naming_the_link_and_field() {
    use flexarm_model::ModelError;
    let urdf = |tip_joint: &str| {
        format!(
            r#"<robot name="c">
  <link name="base"/>
  <joint name="q1" type="continuous"><parent link="base"/><child link="beam"/><axis xyz="0 0 1"/></joint>
  <link name="beam"><inertial><mass value="1.0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  {tip_joint}
  <link name="tip"/>
</robot>"#
        )
    };
    let tip =
        r#"<joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="1 0 0"/></joint>"#;
    let load = |beam: &str, end: &str, urdf_text: &str| {
        let ron = format!(
            r#"ModelDescription(name: "c", urdf: "c.urdf", end_point: (link: "{end}"), task_space: PlanarXY,
                gravity: (0.0, 0.0, 0.0), beams: [{beam}])"#
        );
        Model::from_strs(&ron, urdf_text, Sources { ron: "c.ron", urdf: "c.urdf" })
    };
    let ok = load(r#"(link: "beam", segments: 4, EI: 1.0, rho_A: Some(1.0))"#, "tip", &urdf(tip)).unwrap();
    assert_eq!((ok.n(), ok.m()), (1, 4));
    let names: Vec<&str> = ok.bodies().iter().map(|b| b.joint.as_str()).collect();
    assert_eq!(names, ["q1", "beam_bend1_0", "beam_bend1_1", "beam_bend1_2", "beam_bend1_3"]);
    assert!(ok.summary().contains("rule Hencky"), "{}", ok.summary());
    assert!((ok.total_mass() - 1.0).abs() < 1e-12, "rho_A L");
    let cases = [
        (r#"(link: "beam", segments: 0, EI: 1.0)"#, "segments"),
        (r#"(link: "beam", segments: 4, EI: 0.0)"#, "EI"),
        (r#"(link: "beam", segments: 4, EI: -1.0)"#, "EI"),
        (r#"(link: "beam", segments: 4, EI: 1.0, rho_A: Some(-2.0))"#, "rho_A"),
        (r#"(link: "beam", segments: 4, EI: 1.0, length: Some(0.0))"#, "length"),
        (r#"(link: "beam", segments: 4, EI: 1.0, EI_2: Some(inf))"#, "EI_2"),
        (r#"(link: "beam", segments: 4, EI: 1.0, bending_axis: (1.0, 0.0, 0.0))"#, "bending_axis"),
        (r#"(link: "beam", segments: 4, EI: 1.0, rho_A: Some(1.0), mass: Some(1.0))"#, "mass"),
    ];
    for (beam, field) in cases {
        match load(beam, "tip", &urdf(tip)) {
            Err(ModelError::BadBeam { link, field: f, .. }) => assert_eq!((link.as_str(), f.as_str()), ("beam", field)),
            other => panic!("{beam}: {other:?}"),
        }
    }
    // A beam with no child joint (and no length).
    match load(r#"(link: "tip", segments: 4, EI: 1.0)"#, "beam", &urdf(tip)) {
        Err(ModelError::BadBeam { link, .. }) => assert_eq!(link, "tip"),
        other => panic!("{other:?}"),
    }
    // A beam hanging on a fixed joint.
    let fixed_parent = urdf(tip).replace(r#"<joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="1 0 0"/></joint>"#, r#"<joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="1 0 0"/></joint><joint name="ext" type="fixed"><parent link="tip"/><child link="ext_link"/><origin xyz="0.5 0 0"/></joint><link name="ext_link"/>"#);
    match load(r#"(link: "tip", segments: 2, EI: 1.0, rho_A: Some(1.0))"#, "ext_link", &fixed_parent) {
        Err(ModelError::BadBeam { link, field, reason, .. }) => {
            assert_eq!((link.as_str(), field.as_str()), ("tip", "link"));
            assert!(reason.contains("fixed"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // The end point on the beam link itself.
    assert!(matches!(
        load(r#"(link: "beam", segments: 2, EI: 1.0)"#, "beam", &urdf(tip)),
        Err(ModelError::BadBeam { .. })
    ));
    // An unknown link.
    assert!(matches!(
        load(r#"(link: "nope", segments: 2, EI: 1.0)"#, "tip", &urdf(tip)),
        Err(ModelError::UnknownLink { .. })
    ));
}

/// A controller on the one-segment model run through `run_reduced` on the same one-segment
/// plant is the ordinary run, bit for bit; on a finer plant it measures each link's total
/// bending; a controller model with two springs in one link is refused.
#[test]
fn run_reduced_is_the_ordinary_run_on_the_same_model_and_maps_link_bending() {
    use flexarm_model::generate::two_link_beam_arm;
    use flexarm_sim::reduced::DeltaMap;
    let (mut sc, _) = crate::sim::load("collocated");
    sc.hold_after = 0.0;
    sc.trajectory.duration = 0.5;
    let c1 = two_link_beam_arm(1, 100.0, None, 0.0).unwrap();
    assert_eq!((c1.n(), c1.m(), c1.stiffness()[0]), (2, 1, 400.0));
    let a = flexarm_sim::run_scenario(&c1, &sc).unwrap();
    let b = flexarm_sim::run_reduced(&c1, &c1, &sc).unwrap();
    assert_eq!(a.x, b.x);
    assert_eq!(a.tau, b.tau);
    let p4 = two_link_beam_arm(4, 100.0, None, 0.0).unwrap();
    let map = DeltaMap::link_sums(&c1, &p4).unwrap();
    assert_eq!(map.groups, vec![vec![0, 1, 2, 3]]);
    let mut out = [0.0];
    map.reduce(&[0.1, 0.2, 0.3, 0.4], &mut out);
    assert!((out[0] - 1.0).abs() < 1e-15);
    let two = two_link_beam_arm(2, 100.0, Some(2), 100.0).unwrap();
    let e = DeltaMap::link_sums(&p4, &two).unwrap_err().to_string();
    assert!(e.contains("plant_model") && e.contains("positive multiple"), "{e}");
    let three = two_link_beam_arm(3, 100.0, None, 0.0).unwrap();
    let c2 = two_link_beam_arm(2, 100.0, None, 0.0).unwrap();
    let e = DeltaMap::link_sums(&c2, &three).unwrap_err().to_string();
    assert!(e.contains("plant_model") && e.contains("2 fictitious joints") && e.contains("the plant has 3"), "{e}");
    let tr = flexarm_sim::run_reduced(&c1, &p4, &sc).unwrap();
    assert!(tr.divergence.is_none() && tr.m == 4);
}

/// The chord rule (`BeamRule::Chord`): under a tip force the chain's tip deflection is the
/// cantilever's `P L^3 / 3EI` for every N (Hencky's only converges to it), the one-segment root
/// spring is `3EI/L`; and a two-segment chord design reads an eight-segment chord plant's static
/// deflection through `DeltaMap::chords` as its own static deflection, exactly: both chains'
/// segment ends lie on the same cubic.
#[test]
fn the_chord_rule_puts_the_segment_ends_on_the_beam_and_the_chord_map_reads_them() {
    use flexarm_dynamics::{self as dy, Data};
    use flexarm_sim::reduced::DeltaMap;
    let (EI, rho_A, L, P): (f64, f64, f64, f64) = (5.0, 2.0, 1.2, 1.0);
    // delta = K^-1 J_d^T P (tip force in +y), hub locked, small deflection.
    let static_delta = |m: &Model| -> Vec<f64> {
        let (n, mm) = (m.n(), m.m());
        let mut d = Data::<f64>::new(m);
        let J = dy::jacobian(m, &mut d, &DVector::zeros(m.nv())).clone();
        (0..mm).map(|i| J[(1, n + i)] * P / m.stiffness()[i]).collect()
    };
    let tip = |m: &Model, delta: &[f64]| -> f64 {
        let mut d = Data::<f64>::new(m);
        let J = dy::jacobian(m, &mut d, &DVector::zeros(m.nv())).clone();
        (0..m.m()).map(|i| J[(1, m.n() + i)] * delta[i]).sum()
    };
    let exact = P * L.powi(3) / (3.0 * EI);
    for N in [1usize, 2, 3, 5, 8, 16] {
        let chord = beam_on_hub(N, BeamRule::Chord, EI, rho_A, L, 0.0, 0.0).unwrap();
        let y = tip(&chord, &static_delta(&chord));
        assert!((y / exact - 1.0).abs() < 1e-12, "N = {N}: {y} vs {exact}");
        let hencky = beam_on_hub(N, BeamRule::Hencky, EI, rho_A, L, 0.0, 0.0).unwrap();
        let yh = tip(&hencky, &static_delta(&hencky));
        assert!((yh / exact - 1.0).abs() > 1e-4, "Hencky is not exact at N = {N}");
    }
    let one = beam_on_hub(1, BeamRule::Chord, EI, rho_A, L, 0.0, 0.0).unwrap();
    assert!((one.stiffness()[0] - 3.0 * EI / L).abs() < 1e-12);
    let design = beam_on_hub(2, BeamRule::Chord, EI, rho_A, L, 0.0, 0.0).unwrap();
    let plant = beam_on_hub(8, BeamRule::Chord, EI, rho_A, L, 0.0, 0.0).unwrap();
    let map = DeltaMap::chords(&design, &plant).unwrap();
    let mut read = [0.0; 2];
    map.reduce(&static_delta(&plant), &mut read);
    let own = static_delta(&design);
    for j in 0..2 {
        assert!((read[j] - own[j]).abs() < 1e-12 * own[j].abs(), "{read:?} vs {own:?}");
    }
    // The rows: Theta_0 = mean of the first four segment angles, Theta_1 of the last four.
    assert_eq!(map.row(0), vec![1.0, 0.75, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(map.row(1), vec![0.0, 0.25, 0.5, 0.75, 1.0, 0.75, 0.5, 0.25]);
}

/// With the chord map, the design model's link-1 tip (the origin of joint q2) is the plant's to
/// first order in the deflection, for any deflection (not only static ones): the design's
/// segment ends lie on the plant's beam. Its tip *slope* is the last chord's, not the plant's, so
/// the end point beyond it differs at first order (the test measures it); the total-bending map
/// has the opposite trade (the slope, not the position).
#[test]
fn the_chord_map_puts_the_designs_link_tip_on_the_plants() {
    use flexarm_dynamics::{self as dy, Data};
    use flexarm_sim::reduced::DeltaMap;
    let (_, design, _) =
        flexarm_sim::Scenario::load_with_plant(crate::sim::scenario_path("two_link_beam_arm_composite_fine")).unwrap();
    assert_eq!(design.name(), "two_link_beam_arm_two_segments");
    let q2_origin = |m: &Model, x: &DVector<f64>| {
        let i = m.bodies().iter().position(|b| b.joint == "q2").unwrap();
        let mut d = Data::<f64>::new(m);
        dy::forward_kinematics(m, &mut d, x);
        (d.p_world[i], dy::end_point(m, &mut d, x).clone())
    };
    let mut rng = flexarm_numeric::rng::SplitMix64::new(30);
    for N in [2usize, 4, 16] {
        let plant = flexarm_model::generate::two_link_beam_arm(N, 100.0, None, 0.0).unwrap();
        let map = DeltaMap::link_sums(&design, &plant).unwrap();
        let mut gaps = Vec::new();
        let shape: Vec<f64> = (0..plant.m()).map(|_| 0.5 + 0.5 * rng.signed()).collect();
        for scale in [1e-3, 1e-4] {
            let mut xp = DVector::zeros(plant.nv());
            xp[0] = 0.3;
            xp[1] = 1.1;
            for i in 0..plant.m() {
                xp[2 + i] = scale * shape[i];
            }
            let mut xd = DVector::zeros(design.nv());
            xd[0] = xp[0];
            xd[1] = xp[1];
            let mut r = [0.0; 2];
            map.reduce(&xp.as_slice()[2..], &mut r);
            xd[2] = r[0];
            xd[3] = r[1];
            let (tp, ep) = q2_origin(&plant, &xp);
            let (td, ed) = q2_origin(&design, &xd);
            let gap = (tp - td).norm();
            // Second order: 0.5 m x (scale x segments)^2 at most.
            assert!(gap < 0.5 * (scale * N as f64).powi(2), "N = {N}, scale {scale}: {gap}");
            gaps.push((ep - ed).norm() / scale);
        }
        // The end point beyond: first order where the plant's tip slope differs from the last chord.
        if N > 2 {
            assert!(gaps[0] > 1e-2 && (gaps[0] / gaps[1] - 1.0).abs() < 0.05, "N = {N}: {gaps:?}");
        }
    }
}

/// A controller that needs m <= n, built on a beam model with more segments than actuators, is
/// refused with a message that points to the reduced model.
#[test]
fn a_fine_beam_model_for_a_controller_that_needs_m_le_n_points_to_a_reduced_model() {
    let (sc, _) = crate::sim::load("noncollocated");
    let fine = flexarm_model::generate::two_link_beam_arm(4, 100.0, None, 0.0).unwrap();
    let e = sc.controller.build(&fine, sc.T, &sc.seed(&fine)).err().expect("refused").to_string();
    assert!(e.contains("reduced model") && e.contains("run_reduced"), "{e}");
}

/// Fu's servo with the structural resonance from the modal analysis: every joint's omega_r is
/// the arm's lowest flexible mode with the joints free; a rigid model is refused.
#[test]
fn the_servo_resonance_from_the_lowest_mode() {
    use flexarm_control::pd_servo::{MotorConstants, PdServoConfig, PdServoDesign, Resonance};
    let model = flexarm_model::sample::puma560_flex();
    let q = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2];
    let motor = MotorConstants { K_a: 0.26, K_b: 0.26, R_a: 1.6, n: 0.015 };
    let c = PdServoConfig {
        omega_n: vec![],
        zeta: 1.0,
        motors: vec![motor; 6],
        resonance: Resonance::LowestMode,
        allow_resonance: false,
        gravity_feedforward: false,
        derivative: Default::default(),
        setpoint_period: None,
        sampling_rule: false,
        rates: Default::default(),
    };
    let d = PdServoDesign::new(&model, &c, 0.002, &q).unwrap();
    let mut x = DVector::zeros(model.nv());
    x.rows_mut(0, 6).copy_from_slice(&q);
    let w1 = modes(&model, &x, Joints::Free).unwrap().omega[0];
    for (i, w) in d.omega_r.iter().enumerate() {
        assert!((w - w1).abs() < 1e-9 * w1, "joint {i}: {w} vs {w1}");
        assert!((d.omega_n[i] - w1 / 2.0).abs() < 1e-9 * w1);
    }
    let rigid = flexarm_model::sample::puma560();
    let (field, _) = PdServoDesign::new(&rigid, &c, 0.002, &q).unwrap_err();
    assert_eq!(field, "resonance");
}

/// The shipped scenario with a `plant_model`: loaded with its plant, run on it, the same as
/// `run_reduced` on the same models; `run_scenario` refuses it (naming `plant_model`) instead
/// of silently running on the design model.
#[test]
fn a_scenario_names_its_finer_plant() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/scenarios/two_link_beam_arm_collocated_fine.ron");
    let (mut sc, model, plant) = flexarm_sim::Scenario::load_with_plant(path).unwrap();
    let plant = plant.expect("the scenario names a plant");
    assert_eq!((model.m(), plant.m()), (1, 8));
    sc.trajectory.duration = 0.5;
    sc.hold_after = 0.0;
    let a = flexarm_sim::run_scenario_with(&model, Some(&plant), &sc).unwrap();
    let b = flexarm_sim::run_reduced(&model, &plant, &sc).unwrap();
    assert_eq!(a.x, b.x);
    assert_eq!(a.m, 8);
    let e = flexarm_sim::run_scenario(&model, &sc).unwrap_err().to_string();
    assert!(e.contains("plant_model"), "{e}");
    let mut bad = sc.clone();
    bad.plant_model = None;
    assert!(flexarm_sim::run_scenario_with(&model, None, &bad).is_ok());
}

/// The PUMA with aluminium-tube links: the `EI` written in the RON files is `E pi/64 (D^4 - d^4)`
/// of the stated stock tubes (6061-T6, E = 68.9 GPa; 2.0 in x 0.065 in and 1.5 in x 0.049 in),
/// the tubes carry the URDF's link masses, the eight-segment model has 16 springs named by tube
/// and segment, the link-wise map to the one-segment model holds, and a short computed-torque
/// move designed on one segment tracks on the eight-segment plant as on the one-segment one.
#[test]
fn the_puma_with_aluminium_tubes() {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/");
    let tube_EI = |od_in: f64, wall_in: f64| {
        let (D, d) = (od_in * 0.0254, (od_in - 2.0 * wall_in) * 0.0254);
        68.9e9 * std::f64::consts::PI / 64.0 * (D.powi(4) - d.powi(4))
    };
    let coarse = Model::from_file(format!("{models}puma560_tubes.ron")).unwrap();
    let fine = Model::from_file(format!("{models}puma560_tubes_fine.ron")).unwrap();
    let rigid = Model::from_file(format!("{models}puma560.ron")).unwrap();
    for m in [&coarse, &fine] {
        let b = m.beams();
        assert_eq!(b.len(), 2);
        assert_eq!((b[0].link.as_str(), b[1].link.as_str()), ("link2", "link4"));
        assert!((b[0].EI / tube_EI(2.0, 0.065) - 1.0).abs() < 1e-4, "upper arm EI {}", b[0].EI);
        assert!((b[1].EI / tube_EI(1.5, 0.049) - 1.0).abs() < 1e-4, "forearm EI {}", b[1].EI);
        assert!((b[0].length - 0.4318).abs() < 1e-12 && (b[1].length - 0.4318).abs() < 1e-12);
        assert!((b[0].rho_A * b[0].length - 17.4).abs() < 1e-9 && (b[1].rho_A * b[1].length - 0.82).abs() < 1e-9);
        assert!((m.total_mass() - rigid.total_mass()).abs() < 1e-9, "the tubes carry the links' masses");
    }
    assert_eq!((coarse.n(), coarse.m(), fine.m()), (6, 2, 16));
    assert_eq!(fine.beams()[0].joints.len(), 8);
    assert!(fine.beams()[1].joints[7].starts_with("link4_bend1_7"), "{:?}", fine.beams()[1].joints);
    flexarm_sim::reduced::DeltaMap::link_sums(&coarse, &fine).unwrap();
    let path = format!("{models}scenarios/puma560_tubes_computed_torque_ne_fine.ron");
    let (mut sc, model, plant) = flexarm_sim::Scenario::load_with_plant(&path).unwrap();
    sc.trajectory.duration = 0.3;
    sc.hold_after = 0.0;
    let on_fine = flexarm_sim::run_scenario_with(&model, plant.as_ref(), &sc).unwrap();
    let on_coarse = flexarm_sim::run_scenario_with(&model, None, &sc).unwrap();
    let task = model.task_space();
    let (a, b) = (
        flexarm_sim::RunMetrics::of(&on_fine, &sc.trajectory, task),
        flexarm_sim::RunMetrics::of(&on_coarse, &sc.trajectory, task),
    );
    assert!(!a.diverged && !b.diverged);
    assert!(
        a.max_joint_err_rad < 5e-3 && b.max_joint_err_rad < 5e-3,
        "{} {}",
        a.max_joint_err_rad,
        b.max_joint_err_rad
    );
    assert!(
        (a.max_pos_err_m - b.max_pos_err_m).abs() < 0.5 * b.max_pos_err_m,
        "{} vs {}",
        a.max_pos_err_m,
        b.max_pos_err_m
    );
}

/// The plant's `ImplicitSprings` step on the 16-segment arm driven from rest by held torques:
/// stable at the paper's 1-ms step where RK4 blows up, second order (the error of the joint
/// angles and of the link's total bending against RK4 at 10 µs, fitted over h = 1 ms .. 125 µs),
/// and allocation-free. (Released from a curled beam, which excites the modes above 1/h, the step
/// stays stable but is not this accurate at 1 ms: those modes are not resolved.)
#[test]
fn implicit_springs_are_stable_and_second_order_on_a_fine_beam() {
    use flexarm_model::generate::two_link_beam_arm;
    use flexarm_sim::{Integrator, Plant};
    let model = two_link_beam_arm(16, 100.0, None, 0.0).unwrap();
    let (n, nv) = (model.n(), model.nv());
    let start = |p: &mut Plant| {
        p.x = DVector::from_fn(nv, |i, _| match i {
            0 => 0.3,
            1 => -0.5,
            _ => 0.0,
        });
        p.v.fill(0.0);
    };
    let tau = DVector::from_column_slice(&[2.0, -1.0]);
    let t_end = 0.3;
    let run = |integrator: Integrator, h: f64| -> DVector<f64> {
        let mut p = Plant::new(&model);
        p.integrator = integrator;
        start(&mut p);
        p.hold(&tau, h, (t_end / h).round() as usize);
        p.x.clone()
    };
    // What the test compares: both joint angles and the link's total bending.
    let observe = |x: &DVector<f64>| [x[0], x[1], x.rows(n, nv - n).sum()];
    let reference = observe(&run(Integrator::Rk4, 1e-5));
    let err = |h: f64| {
        let o = observe(&run(Integrator::ImplicitSprings, h));
        (0..3).map(|k| (o[k] - reference[k]).abs()).fold(0.0, f64::max)
    };
    let hs = [1e-3, 5e-4, 2.5e-4, 1.25e-4];
    let e: Vec<f64> = hs.iter().map(|&h| err(h)).collect();
    // The least-squares slope of log e against log h.
    let (lx, ly): (Vec<f64>, Vec<f64>) = hs.iter().zip(&e).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / 4.0, ly.iter().sum::<f64>() / 4.0);
    let order = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!(
        "ImplicitSprings on the 16-segment arm, max error of q1, q2, total bending at t = {t_end} s: {e:?}, fitted order {order:.2}"
    );
    assert!(e[0] < 1e-4, "h = 1 ms within 0.1 mrad: {e:?}");
    assert!(order > 1.8, "second order: {order} ({e:?})");
    let rk = run(Integrator::Rk4, 1e-3);
    assert!(!rk.iter().all(|v| v.is_finite() && v.abs() < 10.0), "RK4 at h = 1 ms is unstable on this plant");
    // No allocation in the step.
    let mut p = Plant::new(&model);
    p.integrator = Integrator::ImplicitSprings;
    start(&mut p);
    let (count, _) = crate::alloc::allocations(|| p.hold(&tau, 1e-3, 10));
    assert_eq!(count, 0);
}

/// The tip-body frequency equation (`clamped_tip_body_roots`) against results obtained otherwise:
/// its limits (the clamped-free roots, the tip-mass equation `1 + c ch + mu x (c sh - s ch) = 0`
/// and its tabulated first root 1.24792 at mu = 1), and the lumped limits of a heavy tip body on
/// a light beam (a mass on the cantilever's tip stiffness `3EI/L^3`: `x^4 -> 3 / mu`; a rotary
/// inertia on its tip rotation stiffness `EI/L`, the tip free to translate: `x^4 -> 1 / j`).
#[test]
fn the_tip_body_frequency_equation_has_its_limits() {
    use flexarm_model::beam::clamped_tip_body_roots;
    let cf = clamped_tip_body_roots(0.0, 0.0, 3);
    for (r, e) in cf.iter().zip(CLAMPED_FREE_BETA_L) {
        assert!((r - e).abs() < 1e-9, "clamped-free: {cf:?}");
    }
    for mu in [0.5f64, 1.0, 5.0, 12.0] {
        for x in clamped_tip_body_roots(mu, 0.0, 3) {
            let (s, c, sh, ch) = (x.sin(), x.cos(), x.sinh(), x.cosh());
            let residual = (1.0 + c * ch + mu * x * (c * sh - s * ch)) / ch;
            assert!(residual.abs() < 1e-9, "mu {mu}: x {x}, residual {residual:e}");
        }
    }
    assert!((clamped_tip_body_roots(1.0, 0.0, 1)[0] - 1.24792).abs() < 1e-5);
    let heavy = clamped_tip_body_roots(1e4, 0.0, 1)[0];
    assert!((heavy.powi(4) * 1e4 / 3.0 - 1.0).abs() < 1e-3, "mu = 1e4: x^4 mu / 3 = {}", heavy.powi(4) * 1e4 / 3.0);
    let spinning = clamped_tip_body_roots(0.0, 1e4, 1)[0];
    assert!((spinning.powi(4) * 1e4 - 1.0).abs() < 1e-3, "j = 1e4: x^4 j = {}", spinning.powi(4) * 1e4);
    // A tip body lowers every mode.
    let loaded = clamped_tip_body_roots(2.0, 0.5, 3);
    assert!(loaded.iter().zip(CLAMPED_FREE_BETA_L).all(|(l, f)| *l < f), "{loaded:?}");
}

/// A cantilever carrying a tip body (the paper's link: EI = 100 N m^2, rho_A = 20 kg/m, L = 0.5 m;
/// tip mass ratios M/(rho_A L) 0-20, tip inertia ratios J/(rho_A L^3) 0.1-10), every clamped mode
/// below 100 Hz against `clamped_tip_body_roots`: Hencky's chain converges only like 1/N where the
/// tip rotates (fitted order <= 1.2, about 12 % high on mode 2 at N = 8), `HenckyTip` (the end
/// correction: a half-segment spring at the free end) like 1/N^2 (order >= 1.8), within 1 % on
/// mode 1 and 1.5 % on mode 2 at N = 8. Not within 1 % on every mode below 100 Hz at N = 8, the
/// issue's goal: modes 3 and 4 (200 and 550 rad/s) are 4.6 % and 7.4 % low, as Hencky's chain is
/// without a tip body (3.9 % on mode 3): eight segments resolve them that well.
#[test]
fn the_tip_body_rule_is_second_order_where_hencky_is_first() {
    use flexarm_model::beam::clamped_tip_body_roots;
    use flexarm_model::generate::beam_with_tip_body;
    let (EI, rho_A, L): (f64, f64, f64) = (100.0, 20.0, 0.5);
    let scale = (EI / (rho_A * L.powi(4))).sqrt();
    let ns = [8usize, 16, 32];
    let mut worst8 = [0.0f64; 4];
    for mu in [0.0f64, 1.0, 5.0, 12.0, 20.0] {
        for j in [0.1f64, 1.0, 10.0] {
            let exact: Vec<f64> = clamped_tip_body_roots(mu, j, 8)
                .iter()
                .map(|x| x * x * scale)
                .filter(|w| *w < 200.0 * std::f64::consts::PI)
                .collect();
            let errors = |rule: BeamRule| -> Vec<Vec<f64>> {
                ns.iter()
                    .map(|&N| {
                        let m =
                            beam_with_tip_body(N, rule, EI, rho_A, L, mu * rho_A * L, j * rho_A * L.powi(3)).unwrap();
                        let md = modes(&m, &DVector::zeros(m.nv()), Joints::Locked).unwrap();
                        exact.iter().zip(md.omega.iter()).map(|(e, w)| w / e - 1.0).collect()
                    })
                    .collect()
            };
            let order = |e: &[Vec<f64>], k: usize| {
                let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
                let ys: Vec<f64> = e.iter().map(|e| e[k].abs().ln()).collect();
                let (mx, my) = (xs.iter().sum::<f64>() / 3.0, ys.iter().sum::<f64>() / 3.0);
                -xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
                    / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
            };
            let (hencky, tip) = (errors(BeamRule::Hencky), errors(BeamRule::HenckyTip));
            for k in 0..exact.len() {
                let (oh, ot) = (order(&hencky, k), order(&tip, k));
                println!(
                    "mu {mu} j {j} mode {} ({:.1} rad/s): Hencky {:+.4} order {oh:.2}; HenckyTip {:+.4} order {ot:.2}",
                    k + 1,
                    exact[k],
                    hencky[0][k],
                    tip[0][k]
                );
                assert!(ot >= 1.8, "HenckyTip, mu {mu} j {j} mode {}: order {ot}", k + 1);
                if k >= 1 {
                    // Where the tip rotates in the mode, Hencky is first order.
                    assert!(oh <= 1.2, "Hencky, mu {mu} j {j} mode {}: order {oh}", k + 1);
                }
                worst8[k.min(3)] = worst8[k.min(3)].max(tip[0][k].abs());
            }
        }
    }
    println!("HenckyTip, worst |error| at N = 8 by mode: {worst8:.4?}");
    assert!(worst8[0] < 0.01 && worst8[1] < 0.015, "{worst8:?}");
    assert!(worst8[2] < 0.05 && worst8[3] < 0.08, "{worst8:?}");
    // A point mass at the tip gives the tip spring no inertia: refused, naming the rule.
    let e = beam_with_tip_body(8, BeamRule::HenckyTip, EI, rho_A, L, 5.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("rule") && e.contains("no rotary inertia"), "{e}");
    // With no tip body Hencky's chain is second order (the clamped-free test); HenckyTip needs a body.
    let e = beam_on_hub(8, BeamRule::HenckyTip, EI, rho_A, L, 0.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("rule"), "{e}");
}
