//! Criterion benchmarks of one control step on the paper's arm: the adaptive step (kinematics +
//! RLSE + inversion + control law) in f64 and f32, and the collocated and composite steps.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::adaptive::{AdaptiveConfig, AdaptiveCore, model_theta};
use flexarm_control::collocated::{Collocated, CollocatedConfig};
use flexarm_control::composite::{Composite, CompositeConfig};
use flexarm_control::scalar::InScalar;
use flexarm_control::{Controller, Desired, Measurement};
use flexarm_dynamics::{self as dy, Data, Real};
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

fn adaptive<T: Real>(c: &mut Criterion, label: &str) {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let x = DVector::from_column_slice(&[-0.8, 1.6, -0.1]);
    let theta0 = model_theta(&model, &x, &DVector::zeros(3), 0.005).unwrap();
    let mut core = AdaptiveCore::<T>::new(
        2,
        1,
        model.stiffness(),
        model.spring_damping(),
        &AdaptiveConfig::bodur_sezer_1993(),
        0.005,
        theta0.map(nalgebra::convert),
    )
    .unwrap();
    let mut data = Data::<T>::new(&model);
    let mut xt: DVector<T> = x.map(nalgebra::convert);
    let pd = DVector::<T>::from_fn(2, |i, _| nalgebra::convert(0.7 - 0.7 * i as f64));
    let mut eps = DVector::<T>::zeros(1);
    let mut p = DVector::<T>::zeros(2);
    let mut k = 0usize;
    let small: T = nalgebra::convert(1e-6);
    c.bench_function(label, |b| {
        b.iter(|| {
            k += 1;
            xt[2] += small;
            p.copy_from(dy::end_point(&model, &mut data, black_box(&xt)));
            eps[0] = xt[2];
            black_box(core.step(k, &p, &eps, &pd, &pd, &pd)[0])
        })
    });
}

fn steps(c: &mut Criterion) {
    adaptive::<f64>(c, "adaptive_step_paper_arm/f64");
    adaptive::<f32>(c, "adaptive_step_paper_arm/f32");
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut y = Measurement::zeros(2, 1, 2);
    y.q.copy_from(&DVector::from_column_slice(&[-0.8, 1.6]));
    y.p.copy_from(&DVector::from_column_slice(&[0.7, 0.0]));
    let (p0, p1) = (DVector::from_column_slice(&[0.7, 0.0]), DVector::from_column_slice(&[0.7, 0.001]));
    let d = Desired::task(&p1, &p0, &p0);
    // Through the f64 Controller interface, as the simulator calls them.
    let law = Collocated::<f64>::new(&model, &CollocatedConfig::bodur_sezer_1993(false), 0.005, &[0.0, 1.0]);
    let mut col = InScalar::new(law, 2, 1, 2);
    let mut k = 0;
    c.bench_function("collocated_step_paper_arm", |b| {
        b.iter(|| {
            k += 1;
            black_box(col.step(k, &y, &d)[0])
        })
    });
    let law = Composite::<f64>::new(&model, &CompositeConfig::bodur_sezer_1993(), 0.005, &[0.0, 1.0]).unwrap();
    let mut comp = InScalar::new(law, 2, 1, 2);
    c.bench_function("composite_step_paper_arm", |b| {
        b.iter(|| {
            k += 1;
            black_box(comp.step(k, &y, &d)[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    targets = steps
}
criterion_main!(benches);
