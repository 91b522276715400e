//! Criterion benchmarks of the dynamics kernels on the paper's arm, PUMA 560 and PUMA 560 split
//! into 12 joints, beside the Rust crate dynibo on the same URDF in the same run.
//!
//! `cargo bench -p flexarm-dynamics --bench kernels`; results go into docs/benchmarks.md.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_dynamics as dy;
use flexarm_model::{Model, sample};
use nalgebra::DVector;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

fn state(nv: usize, seed: f64) -> DVector<f64> {
    DVector::from_fn(nv, |i, _| ((i as f64 + 1.0) * 0.37 + seed).sin())
}

fn bench_model(c: &mut Criterion, label: &str, model: &Model, urdf: &str, tip: &str) {
    let nv = model.nv();
    let x = state(nv, 0.1);
    let v = state(nv, 0.7);
    let a = state(nv, 1.3);
    let tau = state(model.n(), 2.1);
    let mut data = dy::Data::<f64>::new(model);
    let mut g = c.benchmark_group(label);
    g.bench_function("flexarm/fk_end_point", |b| {
        b.iter(|| {
            dy::forward_kinematics(model, &mut data, black_box(&x));
            black_box(data.end_pos[0])
        })
    });
    g.bench_function("flexarm/task_point", |b| b.iter(|| black_box(dy::end_point(model, &mut data, black_box(&x)))[0]));
    g.bench_function("flexarm/jacobian", |b| {
        b.iter(|| black_box(dy::frame_jacobian(model, &mut data, black_box(&x)))[0])
    });
    g.bench_function("flexarm/task_jacobian", |b| {
        b.iter(|| black_box(dy::jacobian(model, &mut data, black_box(&x)))[0])
    });
    g.bench_function("flexarm/rnea", |b| {
        b.iter(|| black_box(dy::rnea(model, &mut data, black_box(&x), black_box(&v), black_box(&a)))[0])
    });
    g.bench_function("flexarm/crba", |b| b.iter(|| black_box(dy::inertia(model, &mut data, black_box(&x)))[0]));
    g.bench_function("flexarm/bias", |b| {
        b.iter(|| black_box(dy::bias(model, &mut data, black_box(&x), black_box(&v)))[0])
    });
    g.bench_function("flexarm/forward_dynamics", |b| {
        b.iter(|| black_box(dy::forward_dynamics(model, &mut data, black_box(&x), black_box(&v), black_box(&tau)))[0])
    });
    g.bench_function("flexarm/jdot_v", |b| {
        b.iter(|| black_box(dy::jdot_v(model, &mut data, black_box(&x), black_box(&v)))[0])
    });
    g.bench_function("flexarm/coriolis_matrix", |b| {
        b.iter(|| black_box(dy::coriolis_matrix(model, &mut data, black_box(&x), black_box(&v)))[0])
    });
    if model.task_space().dim() == model.n() {
        // A well-conditioned configuration for the cartesian model.
        let mut xc = x.clone();
        xc[1] += 1.0;
        assert!(dy::cartesian_model(model, &mut data, &xc, &v, 1e12).is_ok());
        g.bench_function("flexarm/cartesian_model", |b| {
            b.iter(|| {
                let r = dy::cartesian_model(model, &mut data, black_box(&xc), black_box(&v), 1e12);
                black_box(r.map(|cm| cm.c_p[0]).unwrap_or(0.0))
            })
        });
    }
    let mut rb = dynibo::Robot::from_urdf(urdf).expect("dynibo loads the URDF");
    let tipid = rb.link_id(tip).expect("tip link");
    let ng = rb.generalized_count();
    assert_eq!(ng, nv);
    let (q, qd, qdd): (Vec<f64>, Vec<f64>, Vec<f64>) =
        (x.iter().copied().collect(), v.iter().copied().collect(), a.iter().copied().collect());
    let tau_full: Vec<f64> = (0..ng).map(|i| (i as f64 * 0.3).cos()).collect();
    let zero = vec![0.0; ng];
    let mut out = vec![0.0; ng];
    let mut jac = vec![0.0; 6 * ng];
    let mut mm = vec![0.0; ng * ng];
    g.bench_function("dynibo/fk_end_point", |b| {
        b.iter(|| black_box(rb.forward_kinematics(black_box(&q), tipid).unwrap()))
    });
    g.bench_function("dynibo/jacobian", |b| b.iter(|| rb.jacobian(black_box(&q), tipid, &mut jac).unwrap()));
    g.bench_function("dynibo/rnea", |b| {
        b.iter(|| rb.inverse_dynamics(black_box(&q), &qd, &qdd, &[], &mut out).unwrap())
    });
    g.bench_function("dynibo/crba", |b| b.iter(|| rb.mass_matrix(black_box(&q), &mut mm).unwrap()));
    g.bench_function("dynibo/bias", |b| {
        b.iter(|| rb.inverse_dynamics(black_box(&q), &qd, &zero, &[], &mut out).unwrap())
    });
    g.bench_function("dynibo/forward_dynamics", |b| {
        b.iter(|| rb.forward_dynamics(black_box(&q), &qd, &tau_full, &[], &mut out).unwrap())
    });
    g.finish();
}

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

fn kernels(c: &mut Criterion) {
    let dir = models_dir();
    let path = |n: &str| dir.join(n).to_string_lossy().into_owned();
    bench_model(c, "bodur_sezer_2link", &sample::bodur_sezer_2link(), &path("bodur_sezer_2link.urdf"), "tip");
    bench_model(c, "puma560", &sample::puma560(), &path("puma560.urdf"), "tool");
    bench_model(c, "puma560_flex", &sample::puma560_flex(), &path("puma560_flex.urdf"), "tool");
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    targets = kernels
}
criterion_main!(benches);
