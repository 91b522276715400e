//! The robust variants of the adaptive law (issue: the paper's laws on realistic arms): the
//! scenario fields and their refusals, the model reference against the paper's prior, and the
//! variant against the paper's law under the noise that breaks it.

use crate::alloc::allocations;
use crate::sim::{load, scenario_path};
use flexarm_control::adaptive::{ModelThetaWorkspace, model_theta, model_theta_into};
use flexarm_sim::{self as sim, Scenario};
use nalgebra::{DMatrix, DVector};

/// Each bad value of `controller.robust` is refused at load with an error naming its field.
#[test]
fn bad_robust_fields_are_refused_by_name() {
    let text = std::fs::read_to_string(scenario_path("adaptive_robust")).unwrap();
    let path = scenario_path("adaptive_robust");
    assert!(Scenario::load_str(&text, &path).is_ok());
    let cases = [
        ("model_reference: true,", "model_reference: true, noise_std: -1.0,", "controller.robust.noise_std"),
        ("(pole: Continuous(-100.0), order: 1)", "(pole: Continuous(50.0), order: 1)", "controller.robust.filter"),
        ("(pole: Continuous(-100.0), order: 1)", "(pole: Discrete(1.5), order: 1)", "controller.robust.filter"),
        ("(pole: Continuous(-100.0), order: 1)", "(pole: Continuous(-100.0), order: 0)", "controller.robust.filter"),
        ("projection: Some(0.03)", "projection: Some(0.0)", "controller.robust.projection"),
        ("projection: Some(0.03)", "projection: Some(-0.1)", "controller.robust.projection"),
        ("max_trace: Some(100.0)", "max_trace: Some(-5.0)", "controller.robust.max_trace"),
        ("model_reference: true,", "model_reference: true, dead_zone: 2.0,", "controller.robust.dead_zone"),
        (
            "model_reference: true,",
            "model_reference: true, noise_std: 1e-4, dead_zone: -2.0,",
            "controller.robust.dead_zone",
        ),
    ];
    for (from, to, field) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replacen(from, to, 1);
        let err = Scenario::load_str(&bad, &path).err().unwrap_or_else(|| panic!("accepted {to}"));
        assert!(err.to_string().contains(field), "{to}: {err} does not name {field}");
    }
    // An unknown field is a parse error naming it.
    let bad = text.replacen("model_reference: true,", "model_referenced: true,", 1);
    let err = Scenario::load_str(&bad, &path).err().unwrap();
    assert!(err.to_string().contains("model_referenced"), "{err}");
}

/// The robust options survive a round trip through the scenario text, and a scenario without them
/// writes no `robust` field (the paper's scenarios' text is unchanged).
#[test]
fn robust_fields_round_trip() {
    let (sc, _) = load("adaptive_robust");
    let text = sc.to_ron();
    let (back, _) = Scenario::load_str(&text, scenario_path("adaptive_robust")).unwrap();
    assert_eq!(back.controller, sc.controller);
    let (paper, _) = load("adaptive");
    assert!(!paper.to_ron().contains("robust"), "the paper's scenario writes no robust field");
}

/// The allocation-free model Theta of model-referenced estimation is the paper's prior
/// (`model_theta`, through nalgebra's inverse) at the same state, to round-off, along a path of
/// configurations; and it allocates nothing.
#[test]
fn the_model_reference_is_the_prior_along_the_path() {
    let (sc, model) = load("adaptive_robust");
    let N = model.nv();
    let mut ws = ModelThetaWorkspace::new(&model);
    let mut out = DMatrix::zeros(N, N + 1);
    for k in 0..20 {
        let s = k as f64 / 19.0;
        let x = DVector::from_column_slice(&[-0.8 + 0.6 * s, 1.6 - 0.5 * s, -0.1 + 0.15 * s]);
        assert!(model_theta_into(&model, &mut ws, &x, sc.T, &mut out));
        let want = model_theta(&model, &x, &DVector::zeros(N), sc.T).unwrap();
        let err = (&out - &want).abs().max() / want.abs().max();
        assert!(err < 1e-12, "state {k}: relative difference {err:e}");
    }
    let x = DVector::from_column_slice(&[-0.7, 1.5, 0.02]);
    let (count, ok) = allocations(|| model_theta_into(&model, &mut ws, &x, sc.T, &mut out));
    assert!(ok);
    assert_eq!(count, 0, "model_theta_into allocated");
}

/// The shipped robust variant under the noisy study's sensors (std 2e-4 on q, delta and p) on the
/// nominal plant: it does not diverge on any of 6 noise seeds, while the paper's adaptive law with
/// the same sensors diverges on every one (summary.json `robustness.noise_only`: from 5e-5 on).
/// Without noise its error stays within 2x the paper's law's.
#[test]
fn the_robust_variant_runs_where_the_papers_law_diverges() {
    let (robust, model) = load("adaptive_robust");
    let (paper, _) = load("adaptive");
    let mut noisy_paper = paper.clone();
    noisy_paper.sensors = robust.sensors.clone();
    let (mut robust_div, mut paper_div) = (0, 0);
    for seed in 101..107 {
        let (mut a, mut b) = (robust.clone(), noisy_paper.clone());
        a.sensors.seed = seed;
        b.sensors.seed = seed;
        let (ta, tb) = (sim::run_scenario(&model, &a).unwrap(), sim::run_scenario(&model, &b).unwrap());
        robust_div += ta.divergence.is_some() as usize;
        paper_div += tb.divergence.is_some() as usize;
        assert_eq!(ta.controller, "adaptive_robust");
    }
    assert_eq!(robust_div, 0, "the robust variant diverged");
    assert_eq!(paper_div, 6, "the paper's law with these sensors");
    let err = |sc: &Scenario| {
        let tr = sim::run_scenario(&model, sc).unwrap();
        let radius = 0.2;
        (0..tr.len())
            .filter(|&k| tr.t[k] <= tr.trajectory_duration)
            .map(|k| (tr.error(k, 0).powi(2) + tr.error(k, 1).powi(2)).sqrt())
            .fold(0.0, f64::max)
            / radius
    };
    let mut quiet = robust.clone();
    for ch in [&mut quiet.sensors.q, &mut quiet.sensors.delta, &mut quiet.sensors.p] {
        ch.noise_std = 0.0;
    }
    let (e_robust, e_paper) = (err(&quiet), err(&paper));
    assert!(e_robust < 2.0 * e_paper, "noise-free: robust {e_robust}, paper {e_paper}");
}

/// The law's `Theta` (the diagnostics) is the model's `Theta_m` at the measured configuration
/// plus a correction inside the projection box (3 % of each row's largest model entry at the
/// first sample, where the box is sized), at every
/// sample of a noise-free run on the nominal plant: the law reads the model reference it was given.
#[test]
fn the_laws_theta_is_the_model_reference_plus_a_bounded_correction() {
    let (mut sc, model) = load("adaptive_robust");
    for ch in [&mut sc.sensors.q, &mut sc.sensors.delta, &mut sc.sensors.p] {
        ch.noise_std = 0.0;
    }
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none());
    let N = model.nv();
    let nd = tr.diag_names.len();
    let theta_at = |k: usize| {
        let x = DVector::from_column_slice(&tr.x[k * N..(k + 1) * N]);
        model_theta(&model, &x, &DVector::zeros(N), sc.T).unwrap()
    };
    // The box is sized once, from the model at the first sample.
    let first = theta_at(0);
    let scale: Vec<f64> = (0..N).map(|i| (0..N).map(|j| first[(i, j)].abs()).fold(0.0, f64::max)).collect();
    let mut worst = 0.0f64;
    for k in (1..tr.len()).step_by(37) {
        let theta_m = theta_at(k);
        for (i, &s) in scale.iter().enumerate() {
            for j in 0..=N {
                let law = tr.diag[k * nd + i * (N + 1) + j];
                let rel = (law - theta_m[(i, j)]).abs() / s;
                worst = worst.max(rel);
            }
        }
    }
    // Inside the box (round-off between `model_theta` and the step's LU inverse aside), and the
    // estimator did learn something.
    assert!(worst <= 0.03 + 1e-9, "the law's Theta is {worst} of a row's scale from the model's");
    assert!(worst > 1e-4, "the correction stayed at zero: {worst}");
}
