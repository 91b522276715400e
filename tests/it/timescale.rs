//! Pins the two-time-scale decomposition (§3, Appendix) and the composite control (Fig. 6):
//! placed poles of the design subsystems, the minimum-norm fast gains, the quasi-static deflection
//! against the full model, the rigid limit, residual vibration against the collocated law, errors.

use crate::common::*;
use crate::sim::{load, max_err_pct};
use flexarm_control::Law;
use flexarm_control::composite::{Composite, CompositeConfig};
use flexarm_control::poles::Pole;
use flexarm_dynamics as dy;
use flexarm_sim::{self as sim, ControllerSpec};
use flexarm_timescale::{self as ts, DiscreteModel, FastWorkspace, TimescaleError};
use nalgebra::{DMatrix, DVector};

/// The paper's arm at the start of the circle (elbow up), at rest.
fn start_state() -> (flexarm_model::Model, DVector<f64>) {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let mut data = dy::Data::<f64>::new(&model);
    let mut x = dv(&[0.0, 1.0, 0.0]);
    let mut ws = dy::IkWorkspace::new(&model);
    dy::inverse_kinematics(&model, &mut data, &mut ws, &dv(&[0.7, 0.0]), &mut x, &dy::IkOptions::standard()).unwrap();
    (model, x)
}

fn design(model: &flexarm_model::Model, x: &DVector<f64>, v: &DVector<f64>, T: f64) -> DiscreteModel<f64> {
    let mut data = dy::Data::<f64>::new(model);
    let cm = dy::cartesian_model(model, &mut data, x, v, 1e8).unwrap();
    let mut dm = DiscreteModel::<f64>::new(model, T);
    dm.update(cm).unwrap();
    dm
}

fn close(ev: &[(f64, f64)], z: f64, tol: f64) -> bool {
    ev.iter().all(|e| (e.0 - z).hypot(e.1) < tol)
}

/// The closed-loop slow (3.11)->(3.13) and fast (3.7)->(3.9) design subsystems have exactly the placed poles.
#[test]
fn design_subsystems_have_the_placed_poles() {
    let (model, x) = start_state();
    for (T, v) in [(0.005, dv(&[0.3, -0.2, 0.5])), (0.002, dv(&[0.0, 0.0, 0.0]))] {
        let dm = design(&model, &x, &v, T);
        for (zs, zf) in [(0.9, 0.7), (0.8, 0.5), (0.95, 0.3)] {
            let (mut K1, mut K2) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
            ts::slow_gains(&dm.A.view((0, 0), (2, 2)), &dm.B_pp, T, -2.0 * zs, zs * zs, &mut K1, &mut K2);
            let (mut H1, mut H2) = (DMatrix::zeros(2, 1), DMatrix::zeros(2, 1));
            ts::fast_gains(&dm, -2.0 * zf, zf * zf, &mut FastWorkspace::new(2, 1), &mut H1, &mut H2).unwrap();
            // A double pole is sensitive: a perturbation eps moves it by sqrt(eps); 1e-6 covers round-off 1e-12.
            let slow = ts::eigenvalues(&ts::slow_closed_loop(&dm, &K1, &K2).unwrap());
            assert!(close(&slow, zs, 1e-6), "slow {slow:?} vs {zs}");
            let fast = ts::eigenvalues(&ts::fast_closed_loop(&dm, &H1, &H2).unwrap());
            assert!(close(&fast, zf, 1e-6), "fast {fast:?} vs {zf}");
            // Minimum norm for m < n: K lies in the row space of E_ep, i.e. K = E_ep^T y.
            let E_ep = dm.E.view((2, 0), (1, 2)).into_owned();
            let y = (&E_ep * E_ep.transpose()).try_inverse().unwrap() * &E_ep * &H1;
            assert!((E_ep.transpose() * y - &H1).abs().max() < 1e-9 * H1.abs().max());
        }
    }
}

/// E A = I (3.4), and the explicit state-space form (A3) reproduces the implicit (A2) / (2.7).
#[test]
fn inverse_and_state_space_are_consistent() {
    let (model, x) = start_state();
    let T = 0.005;
    let dm = design(&model, &x, &dv(&[0.2, 0.1, -0.3]), T);
    assert!((&dm.E * &dm.A - DMatrix::identity(3, 3)).abs().max() < 1e-12);
    let (F, G, H) = dm.state_space();
    // Take xi_k and tau; Delta xi = F xi + G (tau - c_p) + H c_e must satisfy (2.7) with xi_(k-1) = xi - Delta xi.
    let xi = dv(&[0.7, 0.01, 0.2, -0.1, 40.0, 3.0]);
    let tau = dv(&[10.0, -4.0]);
    let d = &F * &xi + &G * (&tau - &dm.c_p) + &H * &dm.c_e;
    // Rows of (A2): A_pp dx2 + T A_pe dz2 = -T B_pp x2 - T^2 B_pe z2 + T (tau - c_p), and
    // A_ep dx2 + T A_ee dz2 = -T K'_s z1 - T^2 K_d z2 - T c_e.
    let (dx2, dz2) = (d.rows(2, 2).into_owned(), d.rows(5, 1).into_owned());
    let (x2, z1, z2) = (xi.rows(2, 2).into_owned(), xi.rows(4, 1).into_owned(), xi.rows(5, 1).into_owned());
    let r1 = dm.A.view((0, 0), (2, 2)) * &dx2
        + dm.A.view((0, 2), (2, 1)) * &dz2 * T
        + &dm.B_pp * &x2 * T
        + &dm.B_pe * &z2 * (T * T)
        - (&tau - &dm.c_p) * T;
    let r2 = dm.A.view((2, 0), (1, 2)) * &dx2
        + dm.A.view((2, 2), (1, 1)) * &dz2 * T
        + z1 * (T * dm.K_s_prime(0))
        + &dm.c_e * T;
    assert!(r1.abs().max() < 1e-9 && r2.abs().max() < 1e-9, "{r1} {r2}");
    assert!((d.rows(0, 2) - &x2 * T).abs().max() < 1e-15);
}

/// The quasi-constant deflection (3.5) equals the full model's static deflection at equilibrium.
#[test]
fn quasi_static_deflection_matches_the_full_models_static_deflection() {
    let (sc, model) = load("noncollocated");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    // The run starts at rest in static equilibrium: tau_0 balances gravity with delta_0 = static sag.
    let x0 = DVector::from_column_slice(&tr.x[..3]);
    let dm = design(&model, &x0, &dv(&[0.0; 3]), sc.T);
    let tau0 = DVector::from_column_slice(&tr.tau[..2]);
    let mut out = DVector::zeros(1);
    ts::quasi_static_deflection(&dm, &tau0, &dv(&[0.0, 0.0]), &mut ts::SlowWorkspace::new(2), &mut out).unwrap();
    assert!((out[0] - x0[2]).abs() < 1e-6 * x0[2].abs(), "(3.5) gives {} vs static {}", out[0], x0[2]);
    // And a different torque gives a different deflection through the coupling A_ep A_pp^-1.
    let mut out2 = DVector::zeros(1);
    ts::quasi_static_deflection(
        &dm,
        &(&tau0 + dv(&[5.0, 0.0])),
        &dv(&[0.0, 0.0]),
        &mut ts::SlowWorkspace::new(2),
        &mut out2,
    )
    .unwrap();
    assert!((out2[0] - out[0]).abs() > 1e-4);
}

/// Fig. 6: the composite control tracks within a few % and leaves far less residual vibration than
/// the collocated control in the same scenario.
#[test]
fn composite_tracks_and_kills_residual_vibration() {
    let (sc, model) = load("noncollocated");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none());
    let (ex, ey) = (max_err_pct(&tr, 0, 0.0, 4.0, 0.2), max_err_pct(&tr, 1, 0.0, 4.0, 0.2));
    assert!(ex < 3.0 && ey < 3.0, "composite errors {ex:.2} %, {ey:.2} %");
    let resid = |tr: &sim::Trace| {
        let d: Vec<f64> = (0..tr.len()).filter(|&k| tr.t[k] > 4.0).map(|k| tr.delta(k, 0)).collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
    };
    let (scc, _) = load("collocated_static");
    let trc = sim::run_scenario(&model, &scc).unwrap();
    let (rn, rc) = (resid(&tr), resid(&trc));
    assert!(rn * 2.0 < rc, "residual vibration: composite {rn:e} vs collocated {rc:e}");
}

/// For very stiff fictitious joints the composite control approaches rigid computed torque: the
/// deflection shrinks like 1/K_s and the tracking error falls towards the rigid arm's. The fast mode's
/// natural frequency grows like sqrt(K_s), so the sampling period shrinks and the fast poles scale
/// with it (fast s = -60 sqrt(K_s / 400)). Holding the fast poles at s = -60 while K_s grows makes
/// the fast gains (3.8) grow like K_s and, with parameters along the desired trajectory, degrades the
/// loop (29 % at K_s = 4e4, T = 1 ms; see the issue note); that case is not what "rigid limit" means.
#[test]
fn composite_in_the_rigid_limit() {
    let (mut sc, model) = load("noncollocated");
    let err = |tr: &sim::Trace| max_err_pct(tr, 0, 0.0, 6.0, 0.2).max(max_err_pct(tr, 1, 0.0, 6.0, 0.2));
    let mut rows = Vec::new();
    for (ks, T) in [(400.0f64, 0.005), (4e3, 0.002), (4e4, 0.001)] {
        let stiff = model.with_stiffness(&[ks]).unwrap();
        sc.T = T;
        sc.h = T / 5.0;
        let fast = -60.0 * (ks / 400.0).sqrt();
        sc.controller = ControllerSpec {
            ik_seed: vec![0.0, 1.0],
            ..ControllerSpec::from(flexarm_control::composite::CompositeConfig {
                slow: Pole::Continuous(-20.0),
                fast: Pole::Continuous(fast),
                parameters: flexarm_control::composite::ParameterSource::DesiredTrajectory,
                output_weight: 1.0,
                washout: 0.0,
                ik: flexarm_dynamics::IkOptions::standard(),
            })
        };
        let tr = sim::run_scenario(&stiff, &sc).unwrap();
        assert!(tr.divergence.is_none(), "K_s = {ks}: {:?}", tr.divergence);
        let d: Vec<f64> = (0..tr.len()).map(|k| tr.delta(k, 0).abs()).collect();
        rows.push((ks, err(&tr), d.iter().copied().fold(0.0, f64::max)));
    }
    let (first, last) = (rows[0], rows[2]);
    // Peak deflection ~ gravity sag ~ 1/K_s (within 50 %).
    assert!((last.2 * last.0 / (first.2 * first.0) - 1.0).abs() < 0.5, "deflection ~ 1/K_s: {rows:?}");
    assert!(last.1 * 4.0 < first.1, "error falls as K_s grows: {rows:?}");
    assert!(last.1 < 0.5, "K_s = 4e4 tracks within 0.5 % of the radius: {rows:?}");
}

#[test]
fn design_errors() {
    let (model, _) = start_state();
    let bad = CompositeConfig { slow: Pole::Discrete(1.2), ..CompositeConfig::bodur_sezer_1993() };
    assert!(matches!(
        Composite::<f64>::new(&model, &bad, 0.005, &[0.0, 1.0]).unwrap_err(),
        TimescaleError::UnstablePole { which: "slow", .. }
    ));
    let bad = CompositeConfig { fast: Pole::Continuous(300.0), ..CompositeConfig::bodur_sezer_1993() };
    assert!(matches!(
        Composite::<f64>::new(&model, &bad, 0.005, &[0.0, 1.0]).unwrap_err(),
        TimescaleError::UnstablePole { which: "fast", .. }
    ));
    // m > n: the paper's arm with its elbow declared a spring too has n = 1 actuator, m = 2 springs.
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let ron = ron
        .replace(
            "fictitious: [(joint: \"delta1\", stiffness: 400.0, damping: 0.0)],",
            "fictitious: [(joint: \"delta1\", stiffness: 400.0), (joint: \"q2\", stiffness: 300.0)],",
        )
        .replace("(joint: \"q2\", reflected_inertia: 1.30),", "");
    let under = flexarm_model::Model::from_strs(&ron, urdf, flexarm_model::Sources { ron: "u.ron", urdf: "u.urdf" })
        .expect("an arm with one actuator and two springs loads");
    assert_eq!((under.n(), under.m()), (1, 2));
    let config = CompositeConfig::bodur_sezer_1993();
    assert!(matches!(
        Composite::<f64>::new(&under, &config, 0.005, &[0.0]).unwrap_err(),
        TimescaleError::Underactuated { n: 1, m: 2 }
    ));
    let adaptive = flexarm_control::adaptive::Adaptive::<f64>::new(
        &under,
        &flexarm_control::adaptive::AdaptiveConfig::bodur_sezer_1993(),
        0.005,
        None,
    );
    assert!(matches!(adaptive.unwrap_err(), TimescaleError::Underactuated { n: 1, m: 2 }));
    assert!(matches!(ts::check_pole("fast", -1.0), Err(TimescaleError::UnstablePole { .. })));
    // The scenario path reports the design error.
    let (mut sc, m2) = load("noncollocated");
    sc.controller = ControllerSpec {
        ik_seed: vec![0.0, 1.0],
        ..ControllerSpec::from(flexarm_control::composite::CompositeConfig {
            slow: Pole::Discrete(1.5),
            fast: Pole::Continuous(-60.0),
            parameters: flexarm_control::composite::ParameterSource::DesiredTrajectory,
            output_weight: 1.0,
            washout: 0.0,
            ik: flexarm_dynamics::IkOptions::standard(),
        })
    };
    let e = sim::run_scenario(&m2, &sc).unwrap_err();
    assert!(e.to_string().contains("unit circle"), "{e}");
}

/// The paper's two readings of the poles: the formula's values are stable in the frozen analysis
/// along the run; the printed z values at T = 5 ms make the loop unstable somewhere on the path.
#[test]
fn quoted_poles_reading_is_unstable() {
    let (sc, model) = load("noncollocated");
    let tr = sim::run_scenario(&model, &sc).unwrap();
    let nv = 3;
    let (mut worst_formula, mut worst_quoted): (f64, f64) = (0.0, 0.0);
    for k in (0..tr.len()).step_by(100) {
        let x = DVector::from_column_slice(&tr.x[k * nv..(k + 1) * nv]);
        let v = DVector::from_column_slice(&tr.v[k * nv..(k + 1) * nv]);
        let a = ts::analysis::analyse_state(&model, &x, &v, 0.005, 1.0 / 1.1, 1.0 / 1.3).unwrap();
        worst_formula = worst_formula.max(a.spectral_radius).max(a.sampled_spectral_radius);
        let b = ts::analysis::analyse_state(&model, &x, &v, 0.005, 0.8333, 0.6250).unwrap();
        println!(
            "t {:.1}: formula {:.4} / {:.4}, quoted {:.4} / {:.4}",
            tr.t[k], a.spectral_radius, a.sampled_spectral_radius, b.spectral_radius, b.sampled_spectral_radius
        );
        worst_quoted = worst_quoted.max(b.sampled_spectral_radius);
    }
    assert!(worst_formula < 1.0, "formula poles: spectral radius {worst_formula}");
    assert!(worst_quoted > 1.0, "quoted poles: spectral radius {worst_quoted}");
    let (scq, _) = load("noncollocated_quoted_poles");
    assert!(sim::run_scenario(&model, &scq).unwrap().divergence.is_some());
}

#[test]
fn composite_step_allocates_nothing() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    for parameters in [
        flexarm_control::composite::ParameterSource::DesiredTrajectory,
        flexarm_control::composite::ParameterSource::MeasuredState,
    ] {
        let law = Composite::<f64>::new(
            &model,
            &CompositeConfig { parameters, ..CompositeConfig::bodur_sezer_1993() },
            0.005,
            &[0.0, 1.0],
        )
        .unwrap();
        let mut c = flexarm_control::scalar::InScalar::new(law, 2, 1, 2);
        let mut y = flexarm_control::Measurement::zeros(2, 1, 2);
        y.q.copy_from(&dv(&[-0.8, 1.6]));
        y.p.copy_from(&dv(&[0.7, 0.0]));
        let (p0, p1) = (dv(&[0.7, 0.0]), dv(&[0.7, 0.001]));
        let d = flexarm_control::Desired::task(&p1, &p0, &p0);
        let _ = c.step(0, &y, &d);
        let (count, _) = crate::alloc::allocations(|| {
            for k in 1..500 {
                y.p[1] += 1e-5;
                let _ = c.step(k, &y, &d);
            }
        });
        assert_eq!(count, 0, "{parameters:?}: composite step allocated {count} times");
    }
}

/// The composite law with its parameters along the measured state (`MeasuredState`: `x` as
/// measured, `v` the backward difference of two samples) tracks the paper's circle as the
/// paper's choice (along the desired trajectory) does: both within 2.5 % of the radius after the
/// first second (1.6 % and 1.5 % when written), and within 0.5 % of each other's path (0.16 %). A wrong rate (e.g. a quotient for the
/// difference: about 1/T rad/s at rest) puts Coriolis terms of that size into (2.7) and loses it.
#[test]
fn composite_along_the_measured_state_tracks_as_along_the_desired_path() {
    use flexarm_control::composite::ParameterSource;
    let (sc, model) = crate::sim::load("noncollocated");
    let desired = sim::run_scenario(&model, &sc).unwrap();
    let mut measured_sc = sc.clone();
    match &mut measured_sc.controller.law {
        flexarm_control::spec::LawConfig::Composite(flexarm_control::composite::CompositeConfig {
            parameters, ..
        }) => *parameters = ParameterSource::MeasuredState,
        other => panic!("noncollocated is not composite: {other:?}"),
    }
    let measured = sim::run_scenario(&model, &measured_sc).unwrap();
    assert!(measured.divergence.is_none() && desired.divergence.is_none());
    let mut apart: f64 = 0.0;
    for i in 0..2 {
        let (a, b) =
            (crate::sim::max_err_pct(&desired, i, 1.0, 6.0, 0.2), crate::sim::max_err_pct(&measured, i, 1.0, 6.0, 0.2));
        println!("axis {i}: desired-path parameters {a:.3} %, measured-state parameters {b:.3} %");
        assert!(a < 2.5 && b < 2.5, "axis {i}: {a} % / {b} %");
        for k in 0..desired.len().min(measured.len()) {
            apart = apart.max((desired.error(k, i) - measured.error(k, i)).abs() / 0.2 * 100.0);
        }
    }
    println!("paths apart by at most {apart:.3} % of the radius");
    assert!(apart < 0.5, "the two parameter sources' paths differ by {apart} % of the radius");
}
