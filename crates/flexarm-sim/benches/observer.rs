//! Criterion benchmarks of the state observer (`flexarm_sim::observer`) on the paper's arm: one
//! correction and prediction of the extended Kalman filter and of the Luenberger observer
//! (replaying `noncollocated_robust.ron`'s raw measurements and torques), and that scenario's whole
//! closed loop, the composite law reading through the filter.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::Measurement;
use flexarm_sim::observer::{Observer, for_scenario};
use flexarm_sim::{Case, Scenario, edit};
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

fn path() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/scenarios/noncollocated_robust.ron")
}

/// The run's raw measurements and applied torques.
fn recorded(text: &str) -> (Vec<Measurement<f64>>, Vec<DVector<f64>>) {
    let mut case = Case::load_str(text, path()).unwrap();
    let tr = case.run().unwrap();
    let mut st = case.stepper().unwrap();
    let n = tr.n;
    let (mut ys, mut taus) = (Vec::new(), Vec::new());
    for k in 0..tr.len() {
        assert!(st.observe());
        ys.push(st.measurement().clone());
        let tau = DVector::from_column_slice(&tr.tau[k * n..(k + 1) * n]);
        let w = tr.diag_names.len();
        assert!(st.apply(&tau, Default::default(), &tr.diag[k * w..(k + 1) * w]));
        taus.push(tau);
    }
    (ys, taus)
}

fn replay(c: &mut Criterion, name: &str, text: &str) {
    let (sc, model) = Scenario::load_str(text, path()).unwrap();
    let (ys, taus) = recorded(text);
    let mut obs: Observer = for_scenario(&model, &sc).unwrap().unwrap();
    let mut y = ys[0].clone();
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            let i = k % ys.len();
            y.q.copy_from(&ys[i].q);
            y.delta.copy_from(&ys[i].delta);
            y.p.copy_from(&ys[i].p);
            obs.correct(i, &mut y);
            obs.predict(black_box(&taus[i]));
            k += 1;
            black_box(y.p[0])
        })
    });
}

fn observers(c: &mut Criterion) {
    let text = std::fs::read_to_string(path()).unwrap();
    replay(c, "observer_paper_arm/kalman_correct_predict", &text);
    let l = edit::apply(&text, "observer", "Some(Luenberger((pole: Discrete(0.8))))").unwrap();
    replay(c, "observer_paper_arm/luenberger_correct_predict", &l);
    let (sc, model) = Scenario::load_str(&text, path()).unwrap();
    c.bench_function("noncollocated_robust_closed_loop_6s", |b| {
        b.iter(|| black_box(flexarm_sim::run_scenario(&model, &sc).unwrap().len()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3)).sample_size(20);
    targets = observers
}
criterion_main!(benches);
