//! Criterion benchmarks of whole runs: the adaptive closed loop of Fig. 7 (4 s + 2 s, T = 5 ms,
//! h = 1 ms) and the open-loop 4-s run of the paper's arm (4000 RK4 steps of 1 ms), the anchor
//! measured with Pinocchio (18.7 ms) and MuJoCo (30.7 ms) on this machine kind.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_sim::{self as sim, Plant, Scenario};
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

fn runs(c: &mut Criterion) {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/scenarios");
    let (sc, model) = Scenario::load(dir.join("adaptive.ron")).unwrap();
    c.bench_function("adaptive_closed_loop_6s", |b| {
        b.iter(|| black_box(sim::run_scenario(&model, &sc).unwrap().len()))
    });
    let (scn, modeln) = Scenario::load(dir.join("noncollocated.ron")).unwrap();
    c.bench_function("noncollocated_closed_loop_6s", |b| {
        b.iter(|| black_box(sim::run_scenario(&modeln, &scn).unwrap().len()))
    });
    let tau = DVector::from_column_slice(&[10.0, 2.0]);
    c.bench_function("open_loop_4s_4000_rk4_steps", |b| {
        b.iter(|| {
            let mut plant = Plant::new(&model);
            plant.x.copy_from_slice(&[-0.8, 1.6, 0.0]);
            plant.hold(black_box(&tau), 0.001, 4000);
            black_box(plant.x[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3)).sample_size(20);
    targets = runs
}
criterion_main!(benches);
