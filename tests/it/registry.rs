//! The registry (`flexarm_control::spec`): a controller is its config. Every shipped scenario
//! loads and round-trips through `to_ron`; the scenario form is the one files have always used
//! (a struct variant, `precision` and the older `ik_seed` beside the config's fields); every
//! controller has a shipped scenario; the needs a config declares before anything is built are
//! what the built controller answers.

use crate::sim::load;
use flexarm_control::spec::LawConfig;
use flexarm_control::{Command, ControllerSpec, Precision};
use flexarm_sim::{Scenario, SimError};
use std::collections::BTreeMap;

/// The names of the scenario files in `dir` (relative to `tests/`), sorted.
fn names_in(dir: &str) -> Vec<String> {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "ron").then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    names.sort();
    names
}

/// The names of every scenario the tests know: the shipped ones (`models/scenarios/`) and the
/// test fixtures (`tests/fixtures/scenarios/`: the toy controller's), sorted. The tests that mean
/// "every controller" or "every scenario" iterate these files, never a hand-kept list.
pub(crate) fn known_scenarios() -> Vec<String> {
    let mut names = names_in("../models/scenarios");
    names.extend(names_in("fixtures/scenarios"));
    names.sort();
    names
}

/// A shipped scenario with its design model and, where it names one, its own plant model.
pub(crate) fn load_with_plant(name: &str) -> (Scenario, flexarm_model::Model, Option<flexarm_model::Model>) {
    Scenario::load_with_plant(crate::sim::scenario_path(name)).unwrap()
}

/// One shipped scenario per controller (the first by name), for the tests that mean "every
/// controller": derived from the files, so a new controller with a scenario is in them.
pub(crate) fn one_scenario_per_controller() -> BTreeMap<&'static str, String> {
    let mut out = BTreeMap::new();
    for name in known_scenarios() {
        let (sc, _) = load(&name);
        out.entry(sc.controller.kind()).or_insert(name);
    }
    out
}

/// Each shipped file parses, and `to_ron` of the parsed scenario parses back to the same value.
#[test]
fn every_shipped_scenario_round_trips() {
    let names = known_scenarios();
    assert!(names.len() >= 62, "{} scenarios", names.len());
    for name in &names {
        let (sc, _) = load(name);
        let text = sc.to_ron();
        let back = Scenario::from_ron(&text, "roundtrip").unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, sc, "{name}");
        // And a second trip writes the same text (the form is a fixed point).
        assert_eq!(back.to_ron(), text, "{name}");
    }
}

/// Every controller the registry declares has a shipped scenario (else it is in no comparison,
/// no figure and none of the tests that iterate the files).
#[test]
fn every_controller_has_a_shipped_scenario() {
    let have = one_scenario_per_controller();
    let missing: Vec<&str> = LawConfig::KINDS.iter().copied().filter(|k| !have.contains_key(k)).collect();
    assert!(missing.is_empty(), "controllers without a scenario in models/scenarios: {missing:?}");
    assert_eq!(have.len(), LawConfig::KINDS.len());
    // Every controller but the test-only toy has a *shipped* scenario, one a user can run.
    let shipped = names_in("../models/scenarios");
    for (kind, name) in &have {
        assert!(*kind == "Toy" || shipped.contains(name), "{kind}: its scenario {name} is not shipped");
    }
}

/// The scenario form, written out by hand: the struct variant with the config's fields, the
/// scalar and (for the four controllers that always took it) the older `ik_seed` in any order
/// among them; an unknown field, a duplicated `precision`, or `ik_seed` in a variant that never
/// took it are refused, naming the field.
#[test]
fn the_scenario_form_is_the_struct_variant_files_have_always_used() {
    let parse = |text: &str| -> Result<ControllerSpec, ron::error::SpannedError> { ron::from_str(text) };
    let a = parse(
        "Adaptive(precision: F32, slow: Continuous(-20.0), fast: Continuous(-60.0), forgetting: 0.8, p0: 20.0, \
         reset_above: 50.0, ik_seed: [0.0, 1.0], pairing: Centred, excitation: Some(50.0))",
    )
    .unwrap();
    assert_eq!(a.precision, Precision::F32);
    assert_eq!(a.ik_seed, vec![0.0, 1.0]);
    let LawConfig::Adaptive(c) = &a.law else { panic!("{a:?}") };
    assert_eq!((c.forgetting, c.p0, c.reset_above, c.excitation), (0.8, 20.0, 50.0, Some(50.0)));
    assert!(!c.robust.is_active(), "robust defaults to off");
    // The written form puts the scalar and the seed after the config's fields and reads back.
    let text = ron::to_string(&a).unwrap();
    assert!(text.starts_with("Adaptive(slow:"), "{text}");
    assert!(text.ends_with("ik_seed:[0.0,1.0],precision:F32)"), "{text}");
    assert_eq!(parse(&text).unwrap(), a);
    // Defaults are not written: f64 and an empty seed leave no trace.
    let plain = ControllerSpec { precision: Precision::F64, ik_seed: vec![], ..a.clone() };
    let t = ron::to_string(&plain).unwrap();
    assert!(!t.contains("precision") && !t.contains("ik_seed") && !t.contains("robust"), "{t}");
    // Refusals.
    let e = parse("ComputedTorqueNe(s: -20.0, precison: F64)").unwrap_err();
    assert!(e.to_string().contains("precison"), "{e}");
    let e = parse("ComputedTorqueNe(s: -20.0, precision: F64, precision: F32)").unwrap_err();
    assert!(e.to_string().contains("precision"), "{e}");
    let e = parse("ComputedTorqueNe(s: -20.0, ik_seed: [0.0])").unwrap_err();
    assert!(e.to_string().contains("ik_seed"), "a variant that never took ik_seed refuses it: {e}");
    let e = parse("Collocatd(pole: Continuous(-20.0), static_compensation: false)").unwrap_err();
    assert!(e.to_string().contains("Collocatd"), "{e}");
    let e = parse("Collocated(pole: Continuous(-20.0))").unwrap_err();
    assert!(e.to_string().contains("static_compensation"), "a missing field is named: {e}");
    // Through a scenario file: a parse error with its position.
    let (sc, _) = load("collocated");
    let text = sc.to_ron().replace("static_compensation:", "static_compensaton:");
    let e = Scenario::from_ron(&text, "typo.ron").unwrap_err();
    assert!(matches!(&e, SimError::Ron { line, .. } if *line > 1), "{e}");
}

/// What a config declares before anything is built (`needs`) is what the built controller answers
/// at run time, on every shipped scenario: the joint reference, the wrist sensor, the environment,
/// the command; the IK seed is needed by every controller but the two that never solve IK.
#[test]
fn declared_needs_are_what_the_built_controller_answers() {
    for name in known_scenarios() {
        let (sc, model) = load(&name);
        let needs = sc.controller.needs();
        let c = sc.controller.build(&model, sc.T, &sc.seed(&model)).unwrap();
        assert_eq!(needs.joint_reference, c.wants_joint_reference(), "{name}: joint reference");
        assert_eq!(needs.force_sensor, c.needs_force_sensor(), "{name}: force sensor");
        assert_eq!(needs.environment, c.needs_environment(), "{name}: environment");
        assert_eq!(needs.command, c.command(), "{name}: command");
        let no_ik = matches!(sc.controller.law, LawConfig::Adaptive(_) | LawConfig::NearMinTime(_));
        assert_eq!(needs.ik_seed, !no_ik, "{name}: ik seed");
    }
    // A needs field that depends on the config: RMFC reads the sensor only with force convergence.
    let (sc, _) = load("puma560_rmfc_plain");
    assert!(!sc.controller.needs().force_sensor);
    let (sc, _) = load("puma560_rmfc_contact");
    assert!(sc.controller.needs().force_sensor && sc.controller.needs().environment);
    let (sc, _) = load("puma560_3j_pd_servo");
    assert_eq!(sc.controller.needs().command, Command::Voltage);
}

/// The declared needs are checked when the scenario is loaded (before any controller is built or
/// any sample run): a law that reads the wrist sensor, pushes on an environment or commands
/// voltages is refused without them, naming the scenario field.
#[test]
fn declared_needs_are_checked_at_load() {
    for (name, field) in
        [("puma560_rmfc", "force_sensor"), ("puma560_rmfc_contact", "environment"), ("puma560_3j_pd_servo", "actuator")]
    {
        let path = crate::sim::scenario_path(name);
        let (sc, model) = load(name);
        let mut edited = sc.clone();
        match field {
            "force_sensor" => edited.force_sensor = None,
            "environment" => edited.environment = None,
            _ => edited.actuator = flexarm_sim::Actuator::Ideal,
        }
        let e = edited.validate(&model).unwrap_err();
        assert!(matches!(&e, SimError::BadField { field: f, .. } if f == field), "{name}: {e}");
        // And from the text, at load.
        let e = Scenario::load_str(&edited.to_ron(), &path).unwrap_err();
        assert!(matches!(&e, SimError::BadField { field: f, .. } if f == field), "{name}: {e}");
    }
}

/// The check that a controller is one file and one registry line: the toy controller
/// (`crates/flexarm-control/src/toy.rs`, `Toy(ToyConfig)` in `registry!`, behind the test-only
/// feature `toy-controller`) is named nowhere else, yet it is a `LawConfig` kind, its fixture
/// scenario is among the files the "every controller" tests iterate (every precision, diagnostics,
/// allocation, non-finite measurements, round trip, declared needs), and it tracks its move.
#[test]
fn the_toy_controller_is_one_file_and_one_registry_line() {
    assert!(LawConfig::KINDS.contains(&"Toy"));
    assert!(known_scenarios().iter().any(|n| n == "toy_pd"), "the iterated files include the toy's");
    assert_eq!(one_scenario_per_controller().get("Toy").map(String::as_str), Some("toy_pd"));
    let (sc, model) = load("toy_pd");
    assert_eq!(sc.controller.kind(), "Toy");
    let tr = flexarm_sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none());
    assert_eq!(tr.diag_names, vec!["joint_error_norm".to_string()]);
    // A PD with gravity feedforward: within a few mrad along the move, and settled after it.
    let err = (0..tr.len()).map(|k| tr.diag[k]).fold(0.0, f64::max);
    let last = tr.diag[tr.len() - 1];
    assert!(err < 0.05 && last < 1e-3, "max joint error {err} rad, final {last} rad");
    // Refusals name the field like every other controller's.
    let bad = ControllerSpec::from(flexarm_control::toy::ToyConfig { kp: -1.0, kv: 1.0, rates: Default::default() });
    match bad.build(&model, sc.T, &sc.seed(&model)) {
        Err(flexarm_control::ControlError::BadField { field, .. }) => assert_eq!(field, "controller.kp"),
        other => panic!("{:?}", other.map(|_| ())),
    }
}

/// A loaded case runs once built: on every scenario file, `Case::run` gives the trace the older
/// entry points give (bit for bit: states, torques, diagnostics), and a second `run` of the same
/// case (the controller reset, not rebuilt) gives it again.
#[test]
fn a_case_is_loaded_once_and_runs_like_the_older_entry_points() {
    for name in known_scenarios() {
        let path = crate::sim::scenario_path(&name);
        let case = flexarm_sim::Case::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (mut sc, model, plant) = load_with_plant(&name);
        assert_eq!(case.scenario(), &sc);
        assert_eq!(case.plant().is_some(), plant.is_some());
        // The same case without its hold after the path (a shorter run, the same code).
        sc.hold_after = 0.0;
        let mut case = flexarm_sim::Case::new(sc.clone(), model.clone(), plant.clone()).unwrap();
        let old = flexarm_sim::run_scenario_with(&model, plant.as_ref(), &sc).unwrap();
        let first = case.run().unwrap();
        let (second, seconds) = case.run_timed().unwrap();
        // The trace is deterministic data: two runs are equal as a whole (the timing is apart).
        assert!(second == first || second.diag.iter().any(|v| v.is_nan()), "{name}: two runs differ");
        assert!(seconds > 0.0 && seconds.is_finite(), "{name}: timed {seconds} s");
        for (what, tr) in [("first", &first), ("second", &second)] {
            assert_eq!(tr.x, old.x, "{name}: {what} run's states");
            assert_eq!(tr.tau, old.tau, "{name}: {what} run's torques");
            let first_diff = tr.diag.iter().zip(&old.diag).position(|(a, b)| a.to_bits() != b.to_bits());
            assert!(
                first_diff.is_none() && tr.diag.len() == old.diag.len(),
                "{name}: {what} run's diagnostics differ at {first_diff:?} of {} ({:?} against {:?}; names {:?})",
                tr.diag.len(),
                first_diff.map(|i| tr.diag[i]),
                first_diff.map(|i| old.diag[i]),
                tr.diag_names
            );
            assert_eq!(tr.divergence, old.divergence, "{name}");
        }
    }
    // Its refusals are the loader's.
    let path = crate::sim::scenario_path("collocated");
    let text = std::fs::read_to_string(&path).unwrap().replace("T: 0.005", "T: -0.005");
    assert!(flexarm_sim::Case::load_str(&text, &path).is_err());
}

/// The registry names each built law: its kind in snake_case, or the variant its config selects
/// (the names of traces and of the comparison table, which summary.json keys).
#[test]
fn the_registry_names_each_law_by_its_kind_or_its_variant() {
    for (scenario, name) in [
        ("collocated", "collocated"),
        ("collocated_static", "collocated_static"),
        ("noncollocated", "composite"),
        ("two_link_beam_arm_composite_redefined", "composite_redefined"),
        ("two_link_beam_arm_composite_fine", "composite_washout"),
        ("two_link_beam_arm_adaptive_fine", "adaptive_robust"),
        ("adaptive", "adaptive"),
        ("adaptive_literal", "adaptive_literal"),
        ("adaptive_robust", "adaptive_robust"),
        ("computed_torque_simplified", "computed_torque_simplified"),
        ("puma560_rmrc", "rmrc"),
        ("puma560_position_rmrc_redundant", "rmrc_redundant"),
        ("puma560_3j_adaptive_perturbation", "adaptive_perturbation"),
        ("puma560_resolved_motion_adaptive", "resolved_motion_adaptive"),
        ("puma560_pd_servo", "pd_servo"),
        ("puma560_3j_ar_self_tuning", "ar_self_tuning"),
    ] {
        let case = flexarm_sim::Case::load(crate::sim::scenario_path(scenario)).unwrap();
        assert_eq!(case.controller().name(), name, "{scenario}");
        assert_eq!(case.controller().period(), case.scenario().T, "{scenario}");
        assert_eq!(case.scenario().controller.law.name(case.model()), name, "{scenario}");
    }
}
