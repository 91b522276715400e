//! Scaling of the dynamics kernels with the number of coordinates: generated rigid chains of
//! n = 3 .. 192 revolute joints (`generate::long_chain_text`), flexarm's FK, RNEA, CRBA,
//! CRBA + Cholesky and ABA beside dynibo on the same URDF in the same run.
//!
//! `cargo bench -p flexarm-dynamics --bench scaling`; fitted exponents in docs/benchmarks.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexarm_dynamics as dy;
use flexarm_model::{Model, Sources, generate};
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

fn state(nv: usize, seed: f64) -> DVector<f64> {
    DVector::from_fn(nv, |i, _| ((i as f64 + 1.0) * 0.37 + seed).sin())
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling");
    for n in [3usize, 6, 12, 24, 48, 96, 192] {
        let (urdf, ron) = generate::long_chain_text(n);
        let model = Model::from_strs(&ron, &urdf, Sources { ron: "long_chain.ron", urdf: "long_chain.urdf" })
            .expect("the generated chain");
        let (x, v, a, tau) = (state(n, 0.1), state(n, 0.7), state(n, 1.3), state(n, 2.1));
        let mut data = dy::Data::<f64>::new(&model);
        g.bench_with_input(BenchmarkId::new("flexarm_fk", n), &n, |b, _| {
            b.iter(|| {
                dy::forward_kinematics(&model, &mut data, black_box(&x));
                black_box(data.end_pos[0])
            })
        });
        g.bench_with_input(BenchmarkId::new("flexarm_rnea", n), &n, |b, _| {
            b.iter(|| black_box(dy::rnea(&model, &mut data, black_box(&x), &v, &a))[0])
        });
        g.bench_with_input(BenchmarkId::new("flexarm_crba", n), &n, |b, _| {
            b.iter(|| black_box(dy::inertia(&model, &mut data, black_box(&x)))[0])
        });
        g.bench_with_input(BenchmarkId::new("flexarm_crba_cholesky", n), &n, |b, _| {
            b.iter(|| black_box(dy::forward_dynamics(&model, &mut data, black_box(&x), &v, &tau))[0])
        });
        g.bench_with_input(BenchmarkId::new("flexarm_aba", n), &n, |b, _| {
            b.iter(|| black_box(dy::aba(&model, &mut data, black_box(&x), &v, &tau))[0])
        });
        let dir = std::env::temp_dir().join("flexarm_scaling");
        std::fs::create_dir_all(&dir).expect("a temp dir");
        let path = dir.join(format!("long_chain_{n}.urdf"));
        std::fs::write(&path, &urdf).expect("write the URDF");
        let mut rb = dynibo::Robot::from_urdf(&path).expect("dynibo loads the chain");
        let tip = rb.link_id("tip").expect("tip");
        let (q, qd, qdd): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (x.iter().copied().collect(), v.iter().copied().collect(), a.iter().copied().collect());
        let t: Vec<f64> = tau.iter().copied().collect();
        let mut out = vec![0.0; n];
        let mut mm = vec![0.0; n * n];
        g.bench_with_input(BenchmarkId::new("dynibo_fk", n), &n, |b, _| {
            b.iter(|| black_box(rb.forward_kinematics(black_box(&q), tip).unwrap()))
        });
        g.bench_with_input(BenchmarkId::new("dynibo_rnea", n), &n, |b, _| {
            b.iter(|| rb.inverse_dynamics(black_box(&q), &qd, &qdd, &[], &mut out).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("dynibo_crba", n), &n, |b, _| {
            b.iter(|| rb.mass_matrix(black_box(&q), &mut mm).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("dynibo_forward_dynamics", n), &n, |b, _| {
            b.iter(|| rb.forward_dynamics(black_box(&q), &qd, &t, &[], &mut out).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1)).sample_size(30);
    targets = scaling
}
criterion_main!(benches);
