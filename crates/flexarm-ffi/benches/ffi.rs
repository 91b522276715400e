//! The C ABI's cost over the law's own step: `flexarm_controller_step` against
//! `Deployed::step` on the same controller and measurement (computed torque on the paper's arm,
//! a cheap law, so that the difference shows). Goal: <= 50 ns (docs/embedding.md).
#![allow(missing_docs)]
// The bench calls the C ABI as a host does.
#![allow(unsafe_code)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn scenario() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/scenarios/computed_torque.ron")
}

fn bench(c: &mut Criterion) {
    let path = scenario();
    let (sc, model, _) = flexarm_sim::Scenario::load_with_plant(&path).unwrap();
    let mut direct = flexarm_sim::Deployed::new(&model, &sc).unwrap();
    let mut tr_case = flexarm_sim::Case::load(&path).unwrap();
    let tr = tr_case.run().unwrap();
    let k = 100;
    let nv = tr.n + tr.m;
    let x = &tr.x[k * nv..(k + 1) * nv];
    let v = &tr.v[k * nv..(k + 1) * nv];
    let p = &tr.p_meas[k * tr.dim..(k + 1) * tr.dim];
    let (n, m) = (tr.n, tr.m);
    let mut g = c.benchmark_group("ffi_step_paper_arm_computed_torque");
    g.bench_function("rust_deployed", |b| {
        b.iter(|| {
            direct.y.q.as_mut_slice().copy_from_slice(&x[..n]);
            direct.y.delta.as_mut_slice().copy_from_slice(&x[n..]);
            direct.y.p.as_mut_slice().copy_from_slice(p);
            direct.y.qdot.as_mut_slice().copy_from_slice(&v[..n]);
            black_box(direct.step(black_box(k)).map(|u| u[0]))
        })
    });
    let cpath = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    let mut h = std::ptr::null_mut();
    // SAFETY: a valid C string and out pointer.
    assert_eq!(unsafe { flexarm_ffi::flexarm_controller_load(cpath.as_ptr(), &mut h) }, flexarm_ffi::FLEXARM_OK);
    let mut u = vec![0.0; n];
    let delta = &x[n..n + m];
    g.bench_function("c_abi", |b| {
        b.iter(|| {
            // SAFETY: a live handle and arrays of the handle's sizes.
            let y = flexarm_ffi::FlexarmMeasurement {
                q: x.as_ptr(),
                q_len: n,
                delta: delta.as_ptr(),
                delta_len: m,
                p: p.as_ptr(),
                p_len: p.len(),
                qdot: v.as_ptr(),
                qdot_len: n,
                wrench: std::ptr::null(),
                wrench_len: 0,
            };
            let s = unsafe { flexarm_ffi::flexarm_controller_step(h, black_box(k), &y, u.as_mut_ptr(), n) };
            black_box((s, u[0]))
        })
    });
    g.finish();
    // SAFETY: the live handle, freed once.
    unsafe { flexarm_ffi::flexarm_controller_free(h) };
}

criterion_group!(benches, bench);
criterion_main!(benches);
