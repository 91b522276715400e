//! What the `Controller` interface costs over the law itself (issue 34): for each law, one step of
//! the law called directly in f64 (`core`) and the same law built from its spec by the registry and
//! stepped through `Box<dyn Controller>`, as the simulator, `Deployed`, Python and the C ABI call it
//! (`controller`), on the same measurement and reference. The paper's arm for the paper's laws, the
//! PUMA 560 (three or six joints) for Fu's.

#![allow(non_snake_case)]

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::collocated::{Collocated, CollocatedConfig};
use flexarm_control::composite::{Composite, CompositeConfig};
use flexarm_control::computed_torque::{
    ComputedTorque, ComputedTorqueConfig, ComputedTorqueNe, ComputedTorqueNeConfig,
};
use flexarm_control::fu_adaptive::{ArSelfTuning, ArSelfTuningConfig, Mrac, MracConfig};
use flexarm_control::joint_target::Rates;
use flexarm_control::near_min_time::{NearMinTime, NearMinTimeConfig};
use flexarm_control::nonlinear_decoupled::{NonlinearDecoupled, NonlinearDecoupledConfig};
use flexarm_control::perturbation::{AdaptivePerturbation, AdaptivePerturbationConfig, Space};
use flexarm_control::resolved_motion::{Rmac, RmacConfig, Rmfc, RmfcConfig, Rmrc, RmrcConfig};
use flexarm_control::variable_structure::{VariableStructure, VariableStructureConfig};
use flexarm_control::{ControllerSpec, Desired, JointDesired, Law, Measurement};
use flexarm_model::Model;
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

#[allow(clippy::too_many_arguments)]
fn both<L: Law<f64>>(
    c: &mut Criterion,
    label: &str,
    mut core: L,
    spec: ControllerSpec,
    model: &Model,
    T: f64,
    seed: &[f64],
    y: &Measurement<f64>,
    d: &Desired<'_, f64>,
) {
    let mut ctl = spec.build(model, T, seed).expect("a valid controller");
    // The same law both ways: the same torque on the first step.
    assert_eq!(core.step(0, y, d), ctl.step(0, y, d), "{label}: the two builds differ");
    let mut k = 0;
    c.bench_function(&format!("interface/{label}/core"), |b| {
        b.iter(|| {
            k += 1;
            black_box(core.step(k, black_box(y), d)[0])
        })
    });
    c.bench_function(&format!("interface/{label}/controller"), |b| {
        b.iter(|| {
            k += 1;
            black_box(ctl.step(k, black_box(y), d)[0])
        })
    });
}

fn paper_arm(c: &mut Criterion) {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let (T, seed) = (0.005, [0.0, 1.0]);
    let mut y = Measurement::zeros(2, 1, 2);
    y.q.copy_from_slice(&[-0.8, 1.6]);
    y.p.copy_from_slice(&[0.7, 0.0]);
    let (p0, p1) = (DVector::from_column_slice(&[0.7, 0.0]), DVector::from_column_slice(&[0.7, 0.001]));
    let d = Desired::task(&p1, &p0, &p0);
    let col = CollocatedConfig::bodur_sezer_1993(false);
    both(c, "collocated", Collocated::<f64>::new(&model, &col, T, &seed), col.into(), &model, T, &seed, &y, &d);
    let comp = CompositeConfig::bodur_sezer_1993();
    let core = Composite::<f64>::new(&model, &comp, T, &seed).unwrap();
    both(c, "composite", core, comp.into(), &model, T, &seed, &y, &d);
}

fn puma(c: &mut Criterion) {
    let (T, q0) = (0.002, [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2]);
    let q_f = [0.8, 1.1853981633974483, 2.541592653589793, 0.5, 1.2, 0.5];
    for n in [6usize, 3] {
        let model = if n == 6 { flexarm_model::sample::puma560() } else { flexarm_model::sample::puma560_3j() };
        let dim = model.task_space().dim();
        let mut y = Measurement::zeros(n, 0, dim);
        y.q.copy_from_slice(&q0[..n]);
        y.qdot.copy_from_slice(&[0.01, -0.02, 0.03, 0.0, 0.01, -0.01][..n]);
        y.wrench = DVector::zeros(6);
        let mut j = JointDesired::zeros(n);
        for i in 0..n {
            j.now[i] = q0[i] + 0.001;
            j.next[i] = q0[i] + 0.002;
            j.prev[i] = q0[i];
            j.qd[i] = 0.5;
            j.qdd[i] = 0.1;
        }
        let mut data = flexarm_dynamics::Data::<f64>::new(&model);
        let p0 = flexarm_dynamics::end_point(&model, &mut data, &DVector::from_column_slice(&q0[..n])).clone();
        let p1 = p0.map(|v| v + 1e-3);
        let d = Desired { next: &p1, now: &p0, prev: &p0, joint: Some(&j) };
        let seed = &q0[..n];
        let m = &model;
        let rates = Rates::Tachometer;
        let l = |name: &str| format!("{name}_puma560_{n}j");
        if n == 6 {
            let ct = ComputedTorqueConfig { s: -20.0, simplified: false, ik: flexarm_dynamics::IkOptions::standard() };
            both(c, &l("computed_torque"), ComputedTorque::<f64>::new(m, &ct, T, seed), ct.into(), m, T, seed, &y, &d);
            let ne = ComputedTorqueNeConfig { s: -20.0, rates };
            both(
                c,
                &l("computed_torque_ne"),
                ComputedTorqueNe::<f64>::new(m, &ne, T, seed),
                ne.into(),
                m,
                T,
                seed,
                &y,
                &d,
            );
            let nmt =
                NearMinTimeConfig { target: q_f.to_vec(), u_max: vec![60.0, 120.0, 60.0, 10.0, 10.0, 10.0], rates };
            both(c, &l("near_min_time"), NearMinTime::<f64>::new(m, &nmt, T), nmt.into(), m, T, seed, &y, &d);
            let vs = VariableStructureConfig {
                c: vec![10.0; 6],
                rho: vec![5.0; 6],
                eta: vec![5.0; 6],
                phi: 0.05,
                tracking: true,
                rates,
            };
            both(
                c,
                &l("variable_structure"),
                VariableStructure::<f64>::new(m, &vs, T, seed),
                vs.into(),
                m,
                T,
                seed,
                &y,
                &d,
            );
            let nd = NonlinearDecoupledConfig {
                alpha0: vec![400.0; 6],
                alpha1: vec![40.0; 6],
                lambda: vec![400.0; 6],
                input: Default::default(),
                rates,
            };
            both(
                c,
                &l("nonlinear_decoupled"),
                NonlinearDecoupled::<f64>::new(m, &nd, T, seed),
                nd.into(),
                m,
                T,
                seed,
                &y,
                &d,
            );
            let rmrc = RmrcConfig {
                weighting: vec![],
                damping: 0.0,
                feedback: Default::default(),
                null_space: flexarm_control::resolved_motion::NullSpace::None,
                servo_pole: -20.0,
                max_condition: 1e8,
            };
            both(c, &l("rmrc"), Rmrc::<f64>::new(m, &rmrc, T), rmrc.into(), m, T, seed, &y, &d);
            let rmac = RmacConfig { k1: 40.0, k2: 400.0, max_condition: 1e8 };
            both(c, &l("rmac"), Rmac::<f64>::new(m, &rmac, T), rmac.into(), m, T, seed, &y, &d);
            let rmfc = RmfcConfig {
                kv: 40.0,
                kp: 400.0,
                mass: 2.0,
                inertia: [0.01, 0.01, 0.01],
                convergence: Some(flexarm_control::resolved_motion::ForceConvergence { threshold: 0.0, iterations: 2 }),
                contact: None,
            };
            both(c, &l("rmfc"), Rmfc::<f64>::new(m, &rmfc, T), rmfc.into(), m, T, seed, &y, &d);
            let ar =
                ArSelfTuningConfig { order: 2, forgetting: 0.99, p0: 100.0, gamma: vec![0.0; 6], excitation: None };
            both(c, &l("ar_self_tuning"), ArSelfTuning::<f64>::new(m, &ar, T, seed), ar.into(), m, T, seed, &y, &d);
        } else {
            let mrac = MracConfig {
                omega_n: vec![10.0; 3],
                zeta: vec![1.0; 3],
                weights: (1.0, 0.1, 0.0),
                rate: 1.0,
                rates: Default::default(),
            };
            both(c, &l("mrac"), Mrac::<f64>::new(m, &mrac, T, seed), mrac.into(), m, T, seed, &y, &d);
        }
        let ap = AdaptivePerturbationConfig {
            forgetting: 0.98,
            alpha: 1000.0,
            q: [vec![1e6; n], vec![1.0; n]].concat(),
            r: vec![1e-4; n],
            discretisation: Default::default(),
            covariance: Default::default(),
            dither: None,
            affine: false,
            space: Space::Joint,
        };
        let core = AdaptivePerturbation::<f64>::new(m, &ap, T, seed);
        both(c, &l("adaptive_perturbation"), core, ap.into(), m, T, seed, &y, &d);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(2)).sample_size(40);
    targets = paper_arm, puma
}
criterion_main!(benches);
