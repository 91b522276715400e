//! Criterion benchmarks of one control step on the paper's arm: the adaptive step (kinematics +
//! RLSE + inversion + control law) in f64 and f32, and the collocated and composite steps; Fu's
//! joint-space laws on the PUMA 560.

use criterion::{Criterion, criterion_group, criterion_main};
use flexarm_control::adaptive::{
    Adaptive, AdaptiveConfig, AdaptiveCore, RegressionFilter, RobustEstimation, model_theta,
};
use flexarm_control::collocated::{Collocated, CollocatedConfig};
use flexarm_control::composite::{Composite, CompositeConfig};
use flexarm_control::scalar::InScalar;
use flexarm_control::{Desired, Law, Measurement};
use flexarm_dynamics::{self as dy, Data};
use flexarm_numeric::Real;
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Duration;

fn adaptive<T: Real>(c: &mut Criterion, label: &str) {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let x = DVector::from_column_slice(&[-0.8, 1.6, -0.1]);
    adaptive_on::<T>(c, label, &model, x);
}

/// A closed-loop run of the adaptive core in `T` from `x` (rest), recorded for the benchmarks to
/// replay: the plant is `forward_dynamics` integrated by semi-implicit Euler (400 substeps a
/// sample), the reference a 10-cm cosine move in x over 2 s then a hold, the paper's excitation on.
/// Returns the prior, the states (1200 samples) and the references (one more).
struct Recording<T: Real> {
    theta0: nalgebra::DMatrix<f64>,
    states: Vec<DVector<T>>,
    refs: Vec<DVector<T>>,
}

const T_S: f64 = 0.005;

fn record<T: Real>(label: &str, model: &flexarm_model::Model, x: &DVector<f64>) -> Recording<T> {
    let (n, m) = (model.n(), model.m());
    let samples = 1200usize;
    let theta0 = model_theta(model, x, &DVector::zeros(n + m), T_S).unwrap();
    let config = AdaptiveConfig::bodur_sezer_1993();
    let mut core = AdaptiveCore::<T>::new(
        n,
        m,
        model.stiffness(),
        model.spring_damping(),
        &config,
        T_S,
        theta0.map(nalgebra::convert),
    )
    .unwrap();
    let mut data = Data::<f64>::new(model);
    let p0 = dy::end_point(model, &mut data, x).clone();
    let pd_at = |k: usize| {
        let s = (k as f64 * T_S / 2.0).min(1.0);
        let mut pd = p0.clone();
        pd[0] += 0.05 * (1.0 - (std::f64::consts::PI * s).cos());
        pd.map(|v| nalgebra::convert::<f64, T>(v))
    };
    let (mut xs, mut vs) = (x.clone(), DVector::zeros(n + m));
    let mut states: Vec<DVector<T>> = Vec::with_capacity(samples);
    let h = T_S / 400.0;
    for k in 0..samples {
        let p: DVector<T> = dy::end_point(model, &mut data, &xs).map(nalgebra::convert);
        let eps: DVector<T> = xs.rows(n, m).map(nalgebra::convert);
        let (prev, now, next) = (pd_at(k.saturating_sub(1)), pd_at(k), pd_at(k + 1));
        let tau: DVector<f64> =
            core.step(k, &p, &eps, &next, &now, &prev).map(|v| nalgebra::try_convert(v).unwrap_or(f64::NAN));
        states.push(xs.map(nalgebra::convert));
        for _ in 0..400 {
            let a = dy::forward_dynamics(model, &mut data, &xs, &vs, &tau).clone();
            vs += &a * h;
            xs += &vs * h;
        }
        assert!(xs.iter().all(|v| v.is_finite() && v.abs() < 10.0), "{label}: the recorded run diverged at sample {k}");
    }
    Recording { theta0, states, refs: (0..=samples).map(pd_at).collect() }
}

/// The adaptive step on `model`, replaying [`record`]'s run: the benchmark feeds sample after
/// sample to a core in the same state as in the run (restarted at each wrap), so it does exactly
/// the run's work: the end point from the recorded state, then the step.
fn adaptive_on<T: Real>(c: &mut Criterion, label: &str, model: &flexarm_model::Model, x: DVector<f64>) {
    let (n, m) = (model.n(), model.m());
    let Recording { theta0, states: rec, refs } = record::<T>(label, model, &x);
    let samples = rec.len();
    let config = AdaptiveConfig::bodur_sezer_1993();
    let new_core = |th: &nalgebra::DMatrix<f64>| {
        AdaptiveCore::<T>::new(n, m, model.stiffness(), model.spring_damping(), &config, T_S, th.map(nalgebra::convert))
            .unwrap()
    };
    let dim = model.task_space().dim();
    let mut dt = Data::<T>::new(model);
    let (mut p, mut eps) = (DVector::<T>::zeros(dim), DVector::<T>::zeros(m));
    let mut core = new_core(&theta0);
    let mut k = 0usize;
    c.bench_function(label, |b| {
        b.iter(|| {
            if k == samples {
                core.restart(&theta0.map(nalgebra::convert));
                k = 0;
            }
            let xk = black_box(&rec[k]);
            p.as_mut_slice().copy_from_slice(dy::end_point(model, &mut dt, xk).as_slice());
            eps.as_mut_slice().copy_from_slice(&xk.as_slice()[n..n + m]);
            let (prev, now, next) = (&refs[k.saturating_sub(1)], &refs[k], &refs[k + 1]);
            let t = black_box(core.step(k, &p, &eps, next, now, prev)[0]);
            k += 1;
            t
        })
    });
}

/// The paper's adaptive law and its robust variant (`models/scenarios/adaptive_robust.ron`'s
/// estimator: model reference, filter, projection, trace bound), both through the `Controller`
/// interface the simulator calls, on the recorded states of [`record`]'s run (measurements:
/// `q`, `delta` and the end point from the state). Restarted at each wrap of the recording; the
/// restart's prior (the model at the first sample, which allocates once) is outside the timing
/// only in the sense that it is one sample in 1200.
fn robust_on(c: &mut Criterion) {
    let model = &flexarm_model::sample::bodur_sezer_2link();
    let x = DVector::from_column_slice(&[-0.8, 1.6, -0.1]);
    let rec = record::<f64>("adaptive_interface_paper_arm", model, &x).states;
    let (n, m, t_s) = (model.n(), model.m(), T_S);
    let dim = model.task_space().dim();
    let robust = RobustEstimation {
        model_reference: true,
        filter: Some(RegressionFilter { pole: flexarm_control::poles::Pole::Continuous(-100.0), order: 1 }),
        projection: Some(0.03),
        max_trace: Some(100.0),
        ..RobustEstimation::default()
    };
    let paper = AdaptiveConfig::bodur_sezer_1993();
    let variant = AdaptiveConfig { robust, forgetting: 0.9995, reset_above: 1e9, ..paper.clone() };
    let mut data = Data::<f64>::new(model);
    let ys: Vec<Measurement<f64>> = rec
        .iter()
        .map(|x| {
            let mut y = Measurement::zeros(n, m, dim);
            y.q.copy_from(&x.rows(0, n));
            y.delta.copy_from(&x.rows(n, m));
            y.p.copy_from(dy::end_point(model, &mut data, x));
            y
        })
        .collect();
    for (label, config) in [("adaptive_interface_paper_arm/f64", paper), ("adaptive_robust_paper_arm/f64", variant)] {
        let mut ctl = Adaptive::<f64>::new(model, &config, t_s, None).unwrap();
        let mut k = 0usize;
        c.bench_function(label, |b| {
            b.iter(|| {
                if k == ys.len() - 1 {
                    ctl.reset();
                    k = 0;
                }
                let y = black_box(&ys[k]);
                let d = Desired { next: &ys[k + 1].p, now: &y.p, prev: &ys[k.saturating_sub(1)].p, joint: None };
                let t = black_box(ctl.step(k, y, &d)[0]);
                k += 1;
                t
            })
        });
    }
}

/// The adaptive step at (n, m) = (6, 6), Table 2's largest size, on the generated spatial chain
/// `generate::chain(6, 6)`. This law does not stabilise that chain (its fast gains from `E_ep^-1`
/// are about 1e9), so there is no closed loop to replay: the step runs at a fixed state (the
/// deflections constant, the desired point the measured one, the excitation on), restarted from
/// its prior every 40 samples and after a rejected sample, as `cargo xtask reproduce` times Table 2.
#[allow(clippy::print_stdout)] // the share of timed samples that ran the update, beside criterion's line
fn adaptive_6_6(c: &mut Criterion) {
    let model = flexarm_model::generate::chain(6, 6).unwrap();
    let (n, m) = (model.n(), model.m());
    let x = DVector::from_fn(n + m, |i, _| {
        if i < n { 0.3 + 0.4 * (i as f64 + 1.0).sin() + if i == 1 { 0.6 } else { 0.0 } } else { 0.01 }
    });
    let theta0 = model_theta(&model, &x, &DVector::zeros(n + m), 0.005).unwrap();
    let config = AdaptiveConfig::bodur_sezer_1993();
    let mut core =
        AdaptiveCore::<f64>::new(n, m, model.stiffness(), model.spring_damping(), &config, 0.005, theta0.clone())
            .unwrap();
    let mut data = Data::<f64>::new(&model);
    let pd = dy::end_point(&model, &mut data, &x).clone();
    let (mut p, mut eps) = (DVector::<f64>::zeros(pd.len()), DVector::<f64>::zeros(m));
    let (mut k, mut steps) = (0usize, 0usize);
    c.bench_function("adaptive_step_6_6/f64", |b| {
        b.iter(|| {
            if k == 40 || core.report.estimator_rejected {
                core.restart(&theta0);
                k = 0;
            }
            p.as_mut_slice().copy_from_slice(dy::end_point(&model, &mut data, black_box(&x)).as_slice());
            eps.as_mut_slice().copy_from_slice(&x.as_slice()[n..n + m]);
            let t = black_box(core.step(k, &p, &eps, &pd, &pd, &pd)[0]);
            k += 1;
            steps += 1;
            t
        })
    });
    let updates = core.rls.updates();
    println!(
        "adaptive_step_6_6/f64: the estimator updated on {:.0} % of the timed samples",
        100.0 * updates as f64 / steps.max(1) as f64
    );
}

fn steps(c: &mut Criterion) {
    adaptive::<f64>(c, "adaptive_step_paper_arm/f64");
    adaptive::<f32>(c, "adaptive_step_paper_arm/f32");
    robust_on(c);
    adaptive_6_6(c);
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

/// Fu's joint-space laws on the six-joint PUMA 560, through the f64 `Controller` interface as the
/// simulator calls them, at a pose of the shipped move with the reference a little ahead.
fn fu_steps(c: &mut Criterion) {
    use flexarm_control::joint_target::Rates;
    use flexarm_control::pd_servo::{Derivative, MotorConstants, Resonance};
    use flexarm_control::{ControllerSpec, JointDesired, Precision};
    let model = flexarm_model::sample::puma560();
    let q0 = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2];
    let q_f = [0.8, 1.1853981633974483, 2.541592653589793, 0.5, 1.2, 0.5];
    let gear = [0.015971, 0.009275, 0.018620, 0.013152, 0.013904, 0.013040];
    let mut y = Measurement::zeros(6, 0, 6);
    y.q.copy_from_slice(&q0);
    y.qdot.copy_from_slice(&[0.01, -0.02, 0.03, 0.0, 0.01, -0.01]);
    let mut j = JointDesired::zeros(6);
    for i in 0..6 {
        j.now[i] = q0[i] + 0.001;
        j.next[i] = q0[i] + 0.002;
        j.prev[i] = q0[i];
        j.qd[i] = 0.5;
        j.qdd[i] = 0.1;
    }
    let pd = DVector::zeros(6);
    let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
    let rates = Rates::Tachometer;
    let precision = Precision::F64;
    let rmrc = |null_space| {
        ControllerSpec::from(flexarm_control::resolved_motion::RmrcConfig {
            weighting: vec![],
            damping: 0.0,
            feedback: Default::default(),
            null_space,
            servo_pole: -20.0,
            max_condition: 1e8,
        })
        .with_precision(precision)
    };
    let specs = [
        (
            "fu_pd_servo_gravity_ff_puma560",
            ControllerSpec::from(flexarm_control::pd_servo::PdServoConfig {
                omega_n: vec![],
                zeta: 1.0,
                motors: gear.iter().map(|&n| MotorConstants { K_a: 0.26, K_b: 0.26, R_a: 1.6, n }).collect(),
                resonance: Resonance::Stiffness(vec![20000.0, 20000.0, 5000.0, 500.0, 200.0, 100.0]),
                allow_resonance: false,
                gravity_feedforward: true,
                derivative: Derivative::Error,
                setpoint_period: None,
                sampling_rule: false,
                rates,
            })
            .with_precision(precision),
        ),
        (
            "fu_computed_torque_ne_puma560",
            ControllerSpec::from(flexarm_control::computed_torque::ComputedTorqueNeConfig { s: -20.0, rates })
                .with_precision(precision),
        ),
        (
            "fu_computed_torque_crba_puma560",
            ControllerSpec::from(flexarm_control::computed_torque::ComputedTorqueConfig {
                s: -20.0,
                simplified: false,
                ik: flexarm_dynamics::IkOptions::standard(),
            })
            .with_precision(precision),
        ),
        (
            "fu_near_min_time_bang_puma560",
            ControllerSpec::from(flexarm_control::near_min_time::NearMinTimeConfig {
                target: q_f.to_vec(),
                u_max: vec![60.0, 120.0, 60.0, 10.0, 10.0, 10.0],
                rates,
            })
            .with_precision(precision),
        ),
        (
            "fu_variable_structure_puma560",
            ControllerSpec::from(flexarm_control::variable_structure::VariableStructureConfig {
                c: vec![10.0; 6],
                rho: vec![5.0; 6],
                eta: vec![5.0; 6],
                phi: 0.05,
                tracking: true,
                rates,
            })
            .with_precision(precision),
        ),
        (
            "fu_nonlinear_decoupled_puma560",
            ControllerSpec::from(flexarm_control::nonlinear_decoupled::NonlinearDecoupledConfig {
                alpha0: vec![400.0; 6],
                alpha1: vec![40.0; 6],
                lambda: vec![400.0; 6],
                input: Default::default(),
                rates,
            })
            .with_precision(precision),
        ),
    ];
    let mut specs = specs.to_vec();
    use flexarm_control::resolved_motion::NullSpace;
    specs.push(("fu_rmrc_square_puma560", rmrc(NullSpace::None)));
    specs.push((
        "fu_rmac_puma560",
        ControllerSpec::from(flexarm_control::resolved_motion::RmacConfig { k1: 40.0, k2: 400.0, max_condition: 1e8 })
            .with_precision(precision),
    ));
    specs.push((
        "fu_rmfc_two_iterations_puma560",
        ControllerSpec::from(flexarm_control::resolved_motion::RmfcConfig {
            kv: 40.0,
            kp: 400.0,
            mass: 2.0,
            inertia: [0.01, 0.01, 0.01],
            convergence: Some(flexarm_control::resolved_motion::ForceConvergence { threshold: 0.0, iterations: 2 }),
            contact: None,
        })
        .with_precision(precision),
    ));
    for (label, spec) in specs {
        let mut ctl = spec.build(&model, 0.002, &q0).expect("a valid controller");
        let mut k = 0;
        c.bench_function(label, |b| {
            b.iter(|| {
                k += 1;
                black_box(ctl.step(k, black_box(&y), &d)[0])
            })
        });
    }
}

/// Redundant RMRC (5.7-23) with the rest-posture null-space cost: the PUMA 560 with task Position.
fn fu_redundant(c: &mut Criterion) {
    use flexarm_control::ControllerSpec;
    use flexarm_control::resolved_motion::NullSpace;
    let text = include_str!("../../../models/puma560_position.ron");
    let urdf = include_str!("../../../models/puma560.urdf");
    let model = flexarm_model::Model::from_strs(
        text,
        urdf,
        flexarm_model::Sources { ron: "puma560_position.ron", urdf: "puma560.urdf" },
    )
    .expect("the shipped model");
    let q0 = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2];
    let spec = ControllerSpec::from(flexarm_control::resolved_motion::RmrcConfig {
        weighting: vec![],
        damping: 0.0,
        feedback: Default::default(),
        null_space: NullSpace::RestPosture { rest: q0.to_vec(), gain: 2.0 },
        servo_pole: -20.0,
        max_condition: 1e8,
    });
    let mut ctl = spec.build(&model, 0.002, &q0).expect("a valid controller");
    let mut y = Measurement::zeros(6, 0, 3);
    y.q.copy_from_slice(&q0);
    let (p0, p1) = (DVector::from_column_slice(&[0.5, -0.1, 0.3]), DVector::from_column_slice(&[0.5, -0.1, 0.301]));
    let d = Desired::task(&p1, &p0, &p0);
    let mut k = 0;
    c.bench_function("fu_rmrc_redundant_null_space_puma560", |b| {
        b.iter(|| {
            k += 1;
            black_box(ctl.step(k, black_box(&y), &d)[0])
        })
    });
}

/// Fu's adaptive joint laws: MRAC on the three-joint PUMA, AR self-tuning (order 2) on the six-joint one,
/// adaptive perturbation on both (n = 3 and 6).
fn fu_adaptive(c: &mut Criterion) {
    use flexarm_control::{ControllerSpec, JointDesired};
    let q6 = [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 0.3, 0.5, 0.2];
    for (label, model, spec) in [
        (
            "fu_mrac_puma560_3j",
            flexarm_model::sample::puma560_3j(),
            ControllerSpec::from(flexarm_control::fu_adaptive::MracConfig {
                omega_n: vec![10.0; 3],
                zeta: vec![1.0; 3],
                weights: (1.0, 0.1, 0.0),
                rate: 1.0,
                rates: Default::default(),
            }),
        ),
        (
            "fu_ar_self_tuning_puma560",
            flexarm_model::sample::puma560(),
            ControllerSpec::from(flexarm_control::fu_adaptive::ArSelfTuningConfig {
                order: 2,
                forgetting: 0.99,
                p0: 100.0,
                gamma: vec![0.0; 6],
                excitation: None,
            }),
        ),
    ]
    .into_iter()
    .chain([(3usize, "fu_adaptive_perturbation_puma560_3j"), (6, "fu_adaptive_perturbation_puma560")].map(
        |(n, label)| {
            (
                label,
                if n == 3 { flexarm_model::sample::puma560_3j() } else { flexarm_model::sample::puma560() },
                ControllerSpec::from(flexarm_control::perturbation::AdaptivePerturbationConfig {
                    forgetting: 0.98,
                    alpha: 1000.0,
                    q: [vec![1e6; n], vec![1.0; n]].concat(),
                    r: vec![1e-4; n],
                    discretisation: Default::default(),
                    covariance: Default::default(),
                    dither: None,
                    affine: false,
                    space: flexarm_control::perturbation::Space::Joint,
                }),
            )
        },
    ))
    .chain(std::iter::once((
        "fu_resolved_motion_adaptive_puma560",
        flexarm_model::sample::puma560(),
        ControllerSpec::from(flexarm_control::perturbation::ResolvedMotionAdaptiveConfig(
            flexarm_control::perturbation::AdaptivePerturbationConfig {
                forgetting: 0.98,
                alpha: 1000.0,
                q: [vec![1e6; 6], vec![1.0; 6]].concat(),
                r: vec![1e-4; 6],
                discretisation: Default::default(),
                covariance: Default::default(),
                dither: None,
                affine: false,
                space: flexarm_control::perturbation::Space::Joint,
            },
        )),
    ))) {
        let n = model.n();
        let mut ctl = spec.build(&model, 0.002, &q6[..n]).expect("a valid controller");
        let mut y = Measurement::zeros(n, 0, model.task_space().dim());
        y.q.copy_from_slice(&q6[..n]);
        let mut j = JointDesired::zeros(n);
        j.now.copy_from_slice(&q6[..n]);
        let pd = DVector::zeros(model.task_space().dim());
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let mut k = 0;
        c.bench_function(label, |b| {
            b.iter(|| {
                k += 1;
                black_box(ctl.step(k, black_box(&y), &d)[0])
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(50);
    targets = steps, fu_steps, fu_redundant, fu_adaptive
}
criterion_main!(benches);
