//! Spillover of the composite law designed on a reduced model (one spring in link 1), on finer
//! beam plants: the exact linear loop (`flexarm_report::spillover`) against the sampled-data
//! analysis of the design itself, and against the simulator.

use flexarm_model::generate::two_link_beam_arm;
use flexarm_report::spillover::composite_on_plant;
use flexarm_sim::reduced::DeltaMap;
use nalgebra::{DMatrix, DVector};

/// The plant's state at the start of the paper's composite scenario run on `plant` with the
/// controller designed on `design`, and the design's view of it.
fn start_states(design: &flexarm_model::Model, plant: &flexarm_model::Model) -> (DVector<f64>, DVector<f64>, DeltaMap) {
    let (mut sc, _) = crate::sim::load("noncollocated");
    sc.hold_after = 0.0;
    sc.trajectory.duration = 0.5;
    sc.integrator = flexarm_sim::Integrator::ImplicitSprings;
    let tr = flexarm_sim::run_reduced(design, plant, &sc).unwrap();
    let xp = DVector::from_column_slice(&tr.x[0..plant.nv()]);
    let (xd, map) = flexarm_report::spillover::design_view(design, plant, &xp).unwrap();
    (xd, xp, map)
}

const T: f64 = 0.005;
fn z(s: f64) -> f64 {
    1.0 / (1.0 + s * T)
}

/// On the plant it was designed on, without gravity, the loop of `output_feedback_loop` (the plant
/// in joint coordinates, linearised by dual numbers) has the eigenvalues of
/// `sampled_data_matrix` (the same loop in the cartesian coordinates of (2.5)): two independent
/// routes to the same spectrum.
#[test]
fn the_loop_on_the_design_plant_has_the_sampled_data_eigenvalues() {
    use flexarm_timescale::analysis::{composite_feedback, design_at, output_feedback_loop, sampled_data_matrix};
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let ron = ron.replace("gravity: (0.0, -9.81, 0.0)", "gravity: (0.0, 0.0, 0.0)");
    let model =
        flexarm_model::Model::from_strs(&ron, urdf, flexarm_model::Sources { ron: "a.ron", urdf: "a.urdf" }).unwrap();
    assert!(model.gravity().iter().all(|g| *g == 0.0));
    let x = DVector::from_vec(vec![0.2, 1.3, 0.0]);
    let (dm, K1, K2, H1, H2) = design_at(&model, &x, &DVector::zeros(3), T, z(20.0), z(60.0)).unwrap();
    let want = flexarm_timescale::eigenvalues(&sampled_data_matrix(&dm, &K1, &K2, &H1, &H2).unwrap());
    let (L1, L2) = composite_feedback(&dm, &K1, &K2, &H1, &H2).unwrap();
    let lin = flexarm_dynamics::linear::linearise(&model, &x, &DVector::zeros(3), &DVector::zeros(2));
    let (Phi, Gam) = flexarm_dynamics::linear::zero_order_hold(&lin.A, &lin.B, T);
    let mut C = DMatrix::zeros(3, 6);
    C.view_mut((0, 0), (2, 6)).copy_from(&lin.C_p);
    C[(2, 2)] = 1.0;
    let got = flexarm_timescale::eigenvalues(&output_feedback_loop(&Phi, &Gam, &C, &L1, &L2));
    assert_eq!(got.len(), want.len());
    let radius = |v: &[(f64, f64)]| v.iter().map(|z| z.0.hypot(z.1)).fold(0.0, f64::max);
    assert!(radius(&want) < 1.0);
    for (a, b) in got.iter().zip(&want) {
        assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9, "{a:?} vs {b:?}");
    }
}

/// The paper's poles: stable on the one-segment plant, unstable on 2 and 8 segments, the growing
/// eigenvalue living mostly in the plant's first mode; the simulator agrees (the runs that the
/// analysis calls unstable diverge, the stable one does not).
#[test]
fn the_linear_loop_predicts_where_the_papers_composite_law_diverges() {
    let design = two_link_beam_arm(1, 100.0, None, 0.0).unwrap();
    for (N, unstable) in [(1, false), (2, true), (8, true)] {
        let plant = two_link_beam_arm(N, 100.0, None, 0.0).unwrap();
        let (xd, xp, map) = start_states(&design, &plant);
        let s = composite_on_plant(&design, &xd, &plant, &xp, &map, T, z(20.0), z(60.0), 1.0).unwrap();
        assert_eq!(s.spectral_radius > 1.0, unstable, "N = {N}: {s:?}");
        assert_eq!(s.worst.dominant_mode, 0, "N = {N}");
        assert!(s.worst.share > 0.5 && s.worst.share <= 1.0 + 1e-12);
        let (mut sc, _) = crate::sim::load("noncollocated");
        sc.integrator = flexarm_sim::Integrator::ImplicitSprings;
        let tr = flexarm_sim::run_reduced(&design, &plant, &sc).unwrap();
        assert_eq!(tr.divergence.is_some(), unstable, "N = {N}");
    }
}

/// The redefined output with the fine scenario's poles is stable on 2..16 segments in the linear
/// loop, and the scenario's run on the eight-segment plant does not diverge; `output_weight = 1`
/// is the paper's law bit for bit, and bad values are refused naming the field.
#[test]
fn the_spillover_safe_variant_is_stable_and_its_option_is_checked() {
    let path = crate::sim::scenario_path("two_link_beam_arm_composite_redefined");
    let mut case = flexarm_sim::Case::load(&path).unwrap();
    let (slow, fast, alpha) = match &case.scenario().controller.law {
        flexarm_control::spec::LawConfig::Composite(c) => (c.slow, c.fast, c.output_weight),
        other => panic!("{other:?}"),
    };
    assert!(alpha < 1.0);
    let design = two_link_beam_arm(1, 100.0, None, 0.0).unwrap();
    for N in [2, 4, 8, 16] {
        let plant = two_link_beam_arm(N, 100.0, None, 0.0).unwrap();
        let (xd, xp, map) = start_states(&design, &plant);
        let s = composite_on_plant(&design, &xd, &plant, &xp, &map, T, slow.z(T), fast.z(T), alpha).unwrap();
        // The undamped plant's highest modes stay on the unit circle: stable up to rounding.
        assert!(s.spectral_radius < 1.0 + 1e-3, "N = {N}: {}", s.spectral_radius);
    }
    let tr = case.run().unwrap();
    assert!(tr.divergence.is_none());
    // output_weight = 1 written out is the paper's law.
    let text = std::fs::read_to_string(crate::sim::scenario_path("noncollocated")).unwrap();
    let with = text.replace("parameters: DesiredTrajectory,", "parameters: DesiredTrajectory, output_weight: 1.0,");
    assert_ne!(with, text);
    let here = crate::sim::scenario_path("noncollocated");
    let a = flexarm_sim::Case::load_str(&text, &here).unwrap().run().unwrap();
    let b = flexarm_sim::Case::load_str(&with, &here).unwrap().run().unwrap();
    assert_eq!(a.tau, b.tau);
    for (bad, why) in [
        ("parameters: DesiredTrajectory, output_weight: 0.0,", "must be in (0, 1]"),
        ("parameters: DesiredTrajectory, output_weight: 1.5,", "must be in (0, 1]"),
        ("output_weight: 0.5, parameters: MeasuredState,", "needs `parameters: DesiredTrajectory`"),
    ] {
        let t = text.replace("parameters: DesiredTrajectory,", bad);
        let Err(e) = flexarm_sim::Case::load_str(&t, &here) else { panic!("{bad} was accepted") };
        let e = e.to_string();
        assert!(e.contains("controller.output_weight") && e.contains(why), "{e}");
    }
}

/// The end-point error at the end of the run (after the hold).
fn final_error(tr: &flexarm_sim::Trace) -> f64 {
    let k = tr.len() - 1;
    tr.error(k, 0).hypot(tr.error(k, 1))
}

/// The spillover-safe composite variant (two-segment chord design, chord map, fast poles at
/// -150, washout): on the eight-segment plant it does not diverge and its max error is within
/// the goal, 1.5x the paper's composite law on the one-segment plant (both runs here);
/// its loop at the path's start, read from the law's own step, is stable on the damped plant;
/// and the paper's law with the same design diverges (the washout and the design are what the
/// variant adds).
#[test]
fn the_spillover_safe_composite_variant_tracks_within_the_goal_on_the_fine_plant() {
    use flexarm_sim::metrics::RunMetrics;
    let (paper, _) = crate::sim::load("noncollocated");
    let one = two_link_beam_arm(1, 100.0, None, 0.0).unwrap();
    let tr1 = flexarm_sim::run_reduced(&one, &one, &paper).unwrap();
    let reference = RunMetrics::of(&tr1, &paper.trajectory, one.task_space()).max_pos_err_pct_of_path;
    let mut case = flexarm_sim::Case::load(crate::sim::scenario_path("two_link_beam_arm_composite_fine")).unwrap();
    assert_eq!(case.model().m(), 2);
    assert_eq!(case.plant().unwrap().m(), 8);
    let tr = case.run().unwrap();
    assert!(tr.divergence.is_none());
    let err = RunMetrics::of(&tr, &case.scenario().trajectory, case.model().task_space()).max_pos_err_pct_of_path;
    println!("variant on 8 segments: {err:.3} % against the one-segment reference {reference:.3} %");
    assert!(err <= 1.5 * reference, "{err} > 1.5 x {reference}");
    // The loop at the start on the damped eight-segment plant: stable, the washout included.
    let (sc, design, _) =
        flexarm_sim::Scenario::load_with_plant(crate::sim::scenario_path("two_link_beam_arm_composite_fine")).unwrap();
    let damped = flexarm_model::generate::two_link_beam_arm_damped(8, 100.0, None, 0.0, 0.01).unwrap();
    let mut sc0 = sc.clone();
    sc0.plant_model = None;
    let mut dcase = flexarm_sim::Case::new(sc0.clone(), design.clone(), Some(damped)).unwrap();
    let dtr = dcase.run().unwrap();
    let la = flexarm_report::loops::loop_at(&mut dcase, &dtr, 0).unwrap();
    assert!(la.spectral_radius < 1.0, "{}", la.spectral_radius);
    // The paper's law (fast -60, no washout) on the same design and plant is unstable.
    let text = std::fs::read_to_string(crate::sim::scenario_path("two_link_beam_arm_composite_fine")).unwrap();
    let plain = text.replace(
        "fast: Continuous(-150.0), parameters: DesiredTrajectory, washout: 2.0,",
        "fast: Continuous(-60.0), parameters: DesiredTrajectory,",
    );
    assert_ne!(plain, text);
    let tr_plain = flexarm_sim::Case::load_str(&plain, crate::sim::scenario_path("two_link_beam_arm_composite_fine"))
        .unwrap()
        .run()
        .unwrap();
    let err_plain =
        RunMetrics::of(&tr_plain, &case.scenario().trajectory, case.model().task_space()).max_pos_err_pct_of_path;
    assert!(tr_plain.divergence.is_some() || err_plain > 2.0 * err, "{err_plain} vs {err}");
}

/// The washout (composite and adaptive): at rest after a long hold, the static end-point offset
/// that the fast gains make of the design's bending mismatch is removed (the two-segment design
/// on the eight-segment plant); 0 is the paper's law bit for bit; a negative or non-finite corner
/// is refused naming `controller.washout`.
#[test]
fn the_washout_removes_the_static_offset_and_is_checked() {
    let path = crate::sim::scenario_path("two_link_beam_arm_composite_fine");
    let text = std::fs::read_to_string(&path).unwrap().replace("hold_after: 2.0", "hold_after: 10.0");
    let without = text.replace("washout: 2.0,", "washout: 0.0,");
    assert_ne!(without, text);
    let a = flexarm_sim::Case::load_str(&text, &path).unwrap().run().unwrap();
    let b = flexarm_sim::Case::load_str(&without, &path).unwrap().run().unwrap();
    let (ea, eb) = (final_error(&a), final_error(&b));
    println!("end-point offset after a 10 s hold: {ea:.2e} m with the washout, {eb:.2e} m without");
    assert!(eb > 5e-4 && ea < 0.2 * eb, "{ea} vs {eb}");
    // 0 written out is the paper's law (composite and adaptive).
    for (name, anchor) in [("noncollocated", "parameters: DesiredTrajectory,"), ("adaptive", "pairing: Centred,")] {
        let here = crate::sim::scenario_path(name);
        let t = std::fs::read_to_string(&here).unwrap();
        let with = t.replace(anchor, &format!("{anchor} washout: 0.0,"));
        assert_ne!(with, t);
        let x = flexarm_sim::Case::load_str(&t, &here).unwrap().run().unwrap();
        let y = flexarm_sim::Case::load_str(&with, &here).unwrap().run().unwrap();
        assert_eq!(x.tau, y.tau, "{name}");
        for bad in ["-1.0", "NaN", "inf"] {
            let t2 = t.replace(anchor, &format!("{anchor} washout: {bad},"));
            let Err(e) = flexarm_sim::Case::load_str(&t2, &here) else { panic!("{name}: washout {bad} accepted") };
            let e = e.to_string();
            assert!(e.contains("controller.washout") && e.contains("finite and >= 0"), "{e}");
        }
    }
    // The adaptive variant with its washout on the eight-segment plant: no divergence.
    let tr =
        flexarm_sim::Case::load(crate::sim::scenario_path("two_link_beam_arm_adaptive_fine")).unwrap().run().unwrap();
    assert!(tr.divergence.is_none());
}
