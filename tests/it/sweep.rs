//! Sweeps (`flexarm_sim::sweep`): deterministic at any thread count, each row the run of its
//! sample's scenario; the plant variations a sweep uses (`stiffness_scale`, `plant_change`)
//! against the models and runs they stand for.

use flexarm_sim::sweep::{Factor, Samples, sample_scenario, sweep};
use flexarm_sim::{ModelVariation, Payload, PlantChange, RunMetrics, Scenario};

fn scenario(name: &str) -> (Scenario, flexarm_model::Model) {
    let (mut sc, model) =
        Scenario::load(format!("{}/../models/scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"))).unwrap();
    sc.trajectory.duration = 1.0;
    sc.hold_after = 0.5;
    (sc, model)
}

fn random(count: usize) -> Samples {
    Samples::Random {
        factors: vec![
            (Factor::StiffnessScale, 0.7, 1.3),
            (Factor::TipPayload, 0.0, 0.5),
            (Factor::SensorNoise, 0.0, 2e-4),
        ],
        count,
        seed: 7,
    }
}

#[test]
fn a_sweep_gives_bitwise_equal_rows_at_any_thread_count_and_each_row_is_its_run() {
    let (sc, model) = scenario("adaptive");
    let samples = random(6);
    let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| sweep(&model, None, &sc, &samples));
    let two = pool(2).install(|| sweep(&model, None, &sc, &samples));
    // Debug prints the shortest round-trip form of every f64: equal strings, equal bits.
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert_eq!(one.len(), 6);
    let factors = samples.factors();
    for row in &one {
        assert!(row.error.is_none(), "{:?}", row.error);
        let (v, seed) = samples.sample(row.index);
        assert_eq!((v.clone(), seed), (row.values.clone(), row.seed));
        assert!((0.7..=1.3).contains(&v[0]) && (0.0..=0.5).contains(&v[1]) && (0.0..=2e-4).contains(&v[2]));
        let s = sample_scenario(&sc, &factors, &v, seed).unwrap();
        assert_eq!(s.plant.stiffness_scale, Some(v[0]));
        assert_eq!(s.sensors.delta.noise_std, v[2]);
        let tr = flexarm_sim::run_scenario(&model, &s).unwrap();
        let mut m = RunMetrics::of(&tr, &s.trajectory, model.task_space());
        m.us_per_step = f64::NAN;
        assert_eq!(format!("{m:?}"), format!("{:?}", row.metrics.as_ref().unwrap()));
    }
    // Different samples differ.
    assert_ne!(one[0].values, one[1].values);
    assert_ne!(one[0].seed, one[1].seed);
}

#[test]
fn a_grid_runs_every_combination_last_factor_fastest_and_a_bad_sample_is_a_row_with_its_error() {
    let g = Samples::Grid(vec![(Factor::StiffnessScale, vec![0.5, 1.0]), (Factor::TipPayload, vec![0.0, 0.1, 0.2])]);
    assert_eq!(g.len(), 6);
    let vals: Vec<Vec<f64>> = (0..6).map(|i| g.sample(i).0).collect();
    assert_eq!(vals[0], vec![0.5, 0.0]);
    assert_eq!(vals[1], vec![0.5, 0.1]);
    assert_eq!(vals[5], vec![1.0, 0.2]);
    let (sc, model) = scenario("collocated");
    let bad = Samples::Grid(vec![(Factor::StiffnessScale, vec![-1.0])]);
    let rows = sweep(&model, None, &sc, &bad);
    assert!(rows[0].metrics.is_none());
    assert!(rows[0].error.as_deref().unwrap().contains("plant.stiffness_scale"), "{:?}", rows[0].error);
    let field = Samples::Grid(vec![(
        Factor::Field { path: "controller.pole".into(), template: "Continuous({})".into() },
        vec![-10.0],
    )]);
    let s = sample_scenario(&sc, &field.factors(), &[-10.0], 1).unwrap();
    assert_eq!(s.controller, {
        let mut c = sc.controller.clone();
        if let flexarm_control::spec::LawConfig::Collocated(flexarm_control::collocated::CollocatedConfig {
            pole,
            ..
        }) = &mut c.law
        {
            *pole = flexarm_control::poles::Pole::Continuous(-10.0);
        }
        c
    });
}

/// `plant.stiffness_scale` is the plant with its `K_s` scaled (the same run as on that model);
/// a `plant_change` at t = 0.5 s leaves the run untouched before it and makes the arm sag after it.
#[test]
fn stiffness_scale_and_plant_change_are_the_plants_they_describe() {
    let (mut sc, model) = scenario("noncollocated");
    sc.plant.stiffness_scale = Some(1.2);
    let scaled = flexarm_sim::run_scenario(&model, &sc).unwrap();
    let stiffer = model.with_stiffness(&[model.stiffness()[0] * 1.2]).unwrap();
    let mut plain = sc.clone();
    plain.plant = ModelVariation::default();
    let on_stiffer = flexarm_sim::run_reduced(&model, &stiffer, &plain).unwrap();
    assert_eq!(scaled.x, on_stiffer.x);
    let payload = ModelVariation {
        payload: Some(Payload { mass: 0.5, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) }),
        ..Default::default()
    };
    let base = flexarm_sim::run_scenario(&model, &plain).unwrap();
    let mut mid = plain.clone();
    mid.plant_change = Some(PlantChange { at: 0.5, plant: payload });
    let c = flexarm_sim::run_scenario(&model, &mid).unwrap();
    let nv = model.nv();
    let k = (0.5 / sc.T).round() as usize;
    assert_eq!(c.x[..=k * nv], base.x[..=k * nv], "identical up to the change");
    assert_ne!(c.x[(k + 1) * nv..(k + 2) * nv], base.x[(k + 1) * nv..(k + 2) * nv], "the payload acts after it");
    // After the change the plant carries 0.5 kg more at the end point: the arm sags further.
    let last = |t: &flexarm_sim::Trace| t.p[(t.len() - 1) * t.dim + 1];
    assert!(last(&c) < last(&base), "{} vs {}", last(&c), last(&base));
    let mut bad = plain.clone();
    bad.plant_change = Some(PlantChange { at: f64::NAN, plant: ModelVariation::default() });
    let e = flexarm_sim::run_scenario(&model, &bad).unwrap_err().to_string();
    assert!(e.contains("plant_change.at"), "{e}");
}

/// A grid sample's seed is SplitMix64 of its index (Steele, Lea & Flood 2014): the published
/// first two outputs of the generator started at 0 (0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4) are
/// the seeds of samples 0 and 0x9e3779b97f4a7c15 (its state after one step). Random samples lie in
/// their ranges, repeat for a seed and differ between seeds.
#[test]
fn sweep_seeds_are_splitmix64() {
    let g = Samples::Grid(vec![(Factor::StiffnessScale, vec![0.5, 1.0])]);
    assert_eq!(g.sample(0).1, 0xe220_a839_7b1d_cdaf);
    assert_eq!(g.sample(0x9e37_79b9_7f4a_7c15).1, 0x6e78_9e6a_a1b9_65f4);
    let r = |seed| Samples::Random {
        factors: vec![(Factor::StiffnessScale, 0.5, 1.5), (Factor::TipPayload, 0.0, 0.2)],
        count: 100,
        seed,
    };
    let (a, b) = (r(7), r(8));
    let mut distinct = std::collections::HashSet::new();
    for i in 0..100 {
        let (va, sa) = a.sample(i);
        assert_eq!((va.clone(), sa), a.sample(i), "repeatable");
        assert!((0.5..=1.5).contains(&va[0]) && (0.0..=0.2).contains(&va[1]), "{va:?}");
        assert_ne!(va, b.sample(i).0, "sample {i} does not depend on the seed");
        distinct.insert(sa);
    }
    assert_eq!(distinct.len(), 100, "run seeds repeat");
}
