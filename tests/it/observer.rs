//! The state observer (`flexarm_sim::observer`, issue 30): refusals by field, the estimate against
//! the true state, the innovations' whiteness on a plant the filter models exactly, the same law
//! through `Deployed` (a host's loop) bitwise, and no allocation per step.

use crate::alloc::allocations;
use crate::sim::scenario_path;
use flexarm_control::Law;
use flexarm_sim::observer::{Observed, for_scenario};
use flexarm_sim::{Case, Deployed, Scenario, edit};

fn text(name: &str) -> String {
    std::fs::read_to_string(scenario_path(name)).unwrap()
}

fn load(t: &str) -> Result<Case, String> {
    Case::load_str(t, scenario_path("noncollocated_robust")).map_err(|e| e.to_string())
}

#[test]
fn bad_observer_settings_are_refused_by_field() {
    let base = text("noncollocated_robust");
    let cases = [
        ("observer", "Some(Kalman((accel_std_q: -1.0, accel_std_delta: 1.0)))", "observer.accel_std_q"),
        ("observer", "Some(Kalman((accel_std_q: 0.1, accel_std_delta: NaN)))", "observer.accel_std_delta"),
        ("observer", "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0, channels: [])))", "observer.channels"),
        ("observer", "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0, channels: [Q, Q])))", "observer.channels"),
        ("observer", "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0, channels: [Delta])))", "observer.channels"),
        (
            "observer",
            "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0, noise_std: Some((q: -2e-4, delta: 0.0, p: 0.0)))))",
            "observer.noise_std.q",
        ),
        (
            "observer",
            "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0, initial_rate_std: 0.0)))",
            "observer.initial_rate_std",
        ),
        // An unstable error pole, and one that would oscillate.
        ("observer", "Some(Luenberger((pole: Discrete(1.2))))", "observer.pole"),
        ("observer", "Some(Luenberger((pole: Continuous(10.0))))", "observer.pole"),
        ("observer", "Some(Luenberger((pole: Discrete(-0.5))))", "observer.pole"),
    ];
    for (path, value, field) in cases {
        let t = edit::apply(&base, path, value).unwrap();
        let e = load(&t).err().unwrap_or_else(|| panic!("{value} was accepted"));
        assert!(e.contains(field), "{value}: {e}");
    }
    // A late channel the filter reads, and a slow one under the fixed Luenberger gain.
    let late = edit::apply(&base, "sensors.p.latency", "2").unwrap();
    let e = load(&late).err().unwrap();
    assert!(e.contains("observer.channels") && e.contains("latency"), "{e}");
    let slow = edit::apply(&base, "sensors.q.every", "2").unwrap();
    let slow = edit::apply(&slow, "observer", "Some(Luenberger((pole: Discrete(0.8))))").unwrap();
    let e = load(&slow).err().unwrap();
    assert!(e.contains("observer.pole") && e.contains("every 2"), "{e}");
    // With dc motors the applied torque is not known.
    let motors = text("puma560_3j_computed_torque_dc_motor");
    let motors = edit::apply(&motors, "observer", "Some(Kalman((accel_std_q: 0.1, accel_std_delta: 1.0)))").unwrap();
    let e = Case::load_str(&motors, scenario_path("puma560_3j_computed_torque_dc_motor")).err().unwrap().to_string();
    assert!(e.contains("observer") && e.contains("dc motors"), "{e}");
    // The shipped file round-trips through the scenario format.
    let (sc, _) = Scenario::load_str(&base, scenario_path("noncollocated_robust")).unwrap();
    let (back, _) = Scenario::load_str(&sc.to_ron(), scenario_path("noncollocated_robust")).unwrap();
    assert_eq!(back, sc);
}

/// The diagnostics' estimate columns of a run: `[x; v]` per sample.
fn estimate(tr: &flexarm_sim::Trace) -> Vec<Vec<f64>> {
    let first = tr.diag_names.iter().position(|n| n == "xhat.q1").expect("the estimate's columns");
    let w = tr.diag_names.len();
    let ns = tr.diag_names.len() - first;
    (0..tr.len()).map(|k| tr.diag[k * w + first..k * w + first + ns].to_vec()).collect()
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    (s / n as f64).sqrt()
}

/// On the nominal plant (the filter's model exactly) the estimate's error is a fraction of the
/// sensors' noise, for the Kalman filter and the Luenberger observer, and with ideal sensors the
/// Luenberger estimate converges to the state.
#[test]
fn the_estimate_is_closer_to_the_state_than_the_sensors() {
    let base = text("noncollocated_robust");
    let sigma = 2e-4;
    for obs in ["kalman", "Some(Luenberger((pole: Discrete(0.8))))"] {
        let t = if obs == "kalman" { base.clone() } else { edit::apply(&base, "observer", obs).unwrap() };
        let mut case = load(&t).unwrap();
        let tr = case.run().unwrap();
        assert!(tr.divergence.is_none(), "{obs}");
        let xh = estimate(&tr);
        let nv = tr.n + tr.m;
        // Positions after the first 0.1 s.
        let err_q =
            rms((20..tr.len()).flat_map(|k| (0..nv).map(move |i| (k, i))).map(|(k, i)| xh[k][i] - tr.x[k * nv + i]));
        let limit = if obs == "kalman" { 0.5 } else { 0.9 };
        assert!(err_q < limit * sigma, "{obs}: the estimate's rms error {err_q:.3e} against the noise {sigma:e}");
        // The rates: differencing the raw positions would give sqrt(2) sigma / T = 0.057 rad/s.
        let err_v = rms((20..tr.len())
            .flat_map(|k| (0..nv).map(move |i| (k, i)))
            .map(|(k, i)| xh[k][nv + i] - tr.v[k * nv + i]));
        assert!(err_v < 0.5 * 2f64.sqrt() * sigma / tr.T, "{obs}: rates' rms error {err_v:.3e}");
    }
    // Torque limits that cut: the filter predicts with the torque the plant applies (clipped), so
    // its estimate stays as close.
    let limited = edit::apply(&base, "torque_limits", "[120.0, 30.0]").unwrap();
    let tr = load(&limited).unwrap().run().unwrap();
    assert!(tr.divergence.is_none() && tr.saturated > 20, "the limits cut on {} samples", tr.saturated);
    let (xh, nv) = (estimate(&tr), tr.n + tr.m);
    let err_q =
        rms((20..tr.len()).flat_map(|k| (0..nv).map(move |i| (k, i))).map(|(k, i)| xh[k][i] - tr.x[k * nv + i]));
    assert!(err_q < 0.5 * sigma, "with torque limits, the estimate's rms error {err_q:.3e}");
    let ideal = edit::apply(&base, "observer", "Some(Luenberger((pole: Discrete(0.8))))").unwrap();
    let mut ideal = ideal;
    for ch in ["q", "delta", "p"] {
        ideal = edit::apply(&ideal, &format!("sensors.{ch}.noise_std"), "0.0").unwrap();
    }
    let tr = load(&ideal).unwrap().run().unwrap();
    let xh = estimate(&tr);
    let nv = tr.n + tr.m;
    let k = tr.len() - 1;
    let worst = (0..2 * nv)
        .map(|i| (xh[k][i] - if i < nv { tr.x[k * nv + i] } else { tr.v[k * nv + i - nv] }).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "noise-free Luenberger estimate off by {worst:e} at the end");
}

/// On the nominal plant held at its start (the filter's model is the plant, the plant has no
/// process noise and barely moves, so the extended filter is a linear one), with a filter designed
/// for the sensors' real noise and almost no process noise, every channel's normalised innovations
/// are white with unit variance (Mehra 1970's test). Designed for ten times the noise, they are not.
#[test]
fn innovations_are_white_on_a_plant_the_filter_models() {
    let mut base = text("noncollocated_robust");
    // A hold: a circle of zero turns (the end point stays at its start).
    base = edit::apply(&base, "trajectory.path.turns", "0.0").unwrap();
    base = edit::apply(&base, "trajectory.duration", "20.0").unwrap();
    let run = |design: f64| {
        let t = edit::apply(
            &base,
            "observer",
            &format!("Some(Kalman((accel_std_q: 1e-4, accel_std_delta: 1e-4, noise_std: Some((q: {design:e}, delta: {design:e}, p: {design:e})))))"),
        )
        .unwrap();
        let mut case = load(&t).unwrap();
        let mut st = case.stepper().unwrap();
        let (sc, model) = (case.scenario().clone(), case.model().clone());
        let mut observed =
            Observed::new(case.controller_mut(), for_scenario(&model, &sc).unwrap().unwrap(), &[], false);
        let mut innov: Vec<Vec<f64>> = Vec::new();
        let mut tau = nalgebra::DVector::zeros(model.n());
        while st.k() < st.samples() && st.observe() {
            let k = st.k();
            tau.copy_from(observed.step(k, st.measurement(), &st.desired()));
            let v = observed.observer().normalised_innovations();
            if innov.is_empty() {
                innov = vec![Vec::new(); v.len()];
            }
            if k >= 200 {
                for (c, e) in v.iter().enumerate() {
                    innov[c].push(*e);
                }
            }
            assert!(st.apply(&tau, observed.report(), &[]));
        }
        innov
    };
    let good = run(2e-4);
    assert_eq!(good.len(), 2 + 1 + 2, "q (2), delta (1) and p (2)");
    for (c, e) in good.iter().enumerate() {
        let n = e.len();
        let bound = 3.0 / (n as f64).sqrt();
        let rho = flexarm_estimation::kalman::autocorrelation(e, 10);
        assert!(rho.iter().all(|r| r.abs() < bound), "channel {c}: {rho:?} beyond +-{bound:.3}");
        let var = e.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.1, "channel {c}: variance {var}");
    }
    let bad = run(2e-3);
    let var = bad[0].iter().map(|v| v * v).sum::<f64>() / bad[0].len() as f64;
    assert!(var < 0.2, "designed for ten times the noise, the innovations' variance {var} should be far below 1");
}

/// A host's loop (`Deployed`, which Python's `Scenario.controller()` and the C ABI wrap) runs the
/// observer with the law: fed the run's raw measurements it gives the run's torques bitwise, and
/// after the first sample it allocates nothing.
#[test]
fn the_observer_runs_with_the_law_in_a_hosts_loop() {
    for name in ["noncollocated_robust", "adaptive_observer_robust"] {
        let mut case = Case::load(scenario_path(name)).unwrap();
        let tr = case.run().unwrap();
        // The raw measurements of the run: the plant stepped with the run's torques.
        let mut st = case.stepper().unwrap();
        let (sc, model) = (case.scenario().clone(), case.model().clone());
        let mut host = Deployed::new(&model, &sc).unwrap();
        let n = model.n();
        let mut raw = Vec::new();
        for k in 0..tr.len() {
            assert!(st.observe());
            raw.push(st.measurement().clone());
            let tau = nalgebra::DVector::from_column_slice(&tr.tau[k * n..(k + 1) * n]);
            assert!(st.apply(
                &tau,
                Default::default(),
                &tr.diag[k * tr.diag_names.len()..(k + 1) * tr.diag_names.len()]
            ));
        }
        let mut step = |k: usize| {
            let y = &raw[k];
            host.y.q.copy_from(&y.q);
            host.y.delta.copy_from(&y.delta);
            host.y.p.copy_from(&y.p);
            host.y.qdot.copy_from(&y.qdot);
            host.step(k).unwrap().as_slice() == &tr.tau[k * n..(k + 1) * n]
        };
        assert!(step(0), "{name}: sample 0");
        let (count, ok) = allocations(|| (1..tr.len()).all(&mut step));
        assert!(ok, "{name}: the host's torques are the run's");
        assert_eq!(count, 0, "{name}: {count} allocations");
        assert_eq!(host.controller().diagnostics(), &tr.diag[(tr.len() - 1) * tr.diag_names.len()..]);
    }
}

/// A channel's calibration error and offset: the reading is `gain * truth + bias` (noise-free),
/// and bad values are refused by field.
#[test]
fn a_channels_gain_and_bias_scale_and_shift_its_reading() {
    let base = text("noncollocated");
    let t = edit::apply(&base, "sensors.delta.gain", "1.02").unwrap();
    let t = edit::apply(&t, "sensors.delta.bias", "1e-3").unwrap();
    let t = edit::apply(&t, "sensors.q.bias", "-2e-4").unwrap();
    let mut case = Case::load_str(&t, scenario_path("noncollocated")).unwrap();
    let mut st = case.stepper().unwrap();
    let n = case.model().n();
    for _ in 0..50 {
        assert!(st.observe());
        let (x, y) = (st.plant().x.clone(), st.measurement().clone());
        assert_eq!(y.delta[0], 1.02 * x[n] + 1e-3);
        for i in 0..n {
            assert_eq!(y.q[i], x[i] - 2e-4);
        }
        let tau = flexarm_control::Law::step(case.controller_mut(), st.k(), &y, &st.desired()).clone();
        assert!(st.apply(&tau, Default::default(), &[]));
    }
    for (field, value, says) in [
        ("sensors.delta.gain", "0.0", "delta.gain"),
        ("sensors.q.gain", "NaN", "q.gain"),
        ("sensors.p.bias", "inf", "p.bias"),
    ] {
        let t = edit::apply(&base, field, value).unwrap();
        let e = Case::load_str(&t, scenario_path("noncollocated")).err().unwrap().to_string();
        assert!(e.contains("sensors") && e.contains(says), "{field} = {value}: {e}");
    }
}

/// Strain gauges read a design's static deflection under a tip force from the plant's bending
/// moment at their stations: the plant's and design's static deflections computed independently
/// (`K^-1 J^T P` through the end point's Jacobian) for beams of 1, 2 and 4 segments on a
/// 16-segment plant, by the Hencky and chord rules, at several stations. Under another shape the
/// reading is the moment at the station, not the model's coordinate (a test of the same map).
#[test]
fn strain_gauges_read_the_designs_static_deflection_from_the_plants_moment() {
    use flexarm_dynamics::{self as dy, Data};
    use flexarm_model::beam::BeamRule;
    use flexarm_model::generate::beam_on_hub;
    use flexarm_sim::reduced::DeltaMap;
    let (EI, rho_A, L, P) = (5.0, 2.0, 1.2, 0.7);
    let static_delta = |m: &flexarm_model::Model| -> Vec<f64> {
        let mut d = Data::<f64>::new(m);
        let J = dy::jacobian(m, &mut d, &nalgebra::DVector::zeros(m.nv())).clone();
        (0..m.m()).map(|i| J[(1, m.n() + i)] * P / m.stiffness()[i]).collect()
    };
    for rule in [BeamRule::Hencky, BeamRule::Chord] {
        let plant = beam_on_hub(16, rule, EI, rho_A, L, 0.0, 0.0).unwrap();
        let plant_delta = static_delta(&plant);
        for (k, stations) in [
            (1usize, vec![0.0]),
            (1, vec![0.4]),
            (2, vec![0.0, 0.5]),
            (2, vec![0.1, 0.7]),
            (4, vec![0.0, 0.25, 0.5, 0.75]),
        ] {
            let design = beam_on_hub(k, rule, EI, rho_A, L, 0.0, 0.0).unwrap();
            let map = DeltaMap::strain_gauges(&design, &plant, &stations).unwrap();
            assert!(map.groups.iter().all(|g| g.len() == 1), "one plant spring per gauge");
            let mut read = vec![0.0; k];
            map.reduce(&plant_delta, &mut read);
            let own = static_delta(&design);
            for j in 0..k {
                assert!((read[j] / own[j] - 1.0).abs() < 1e-12, "{rule:?}, {stations:?}: {read:?} vs {own:?}");
            }
        }
    }
    // One model for both: a gauge at the spring reads the spring.
    let one = beam_on_hub(1, BeamRule::Hencky, EI, rho_A, L, 0.0, 0.0).unwrap();
    assert_eq!(DeltaMap::strain_gauges(&one, &one, &[0.0]).unwrap(), DeltaMap::identity(1));
    // Bending near the tip only is not a tip-load shape: the root gauge of a one-segment design
    // sees none of it (the total-bending map would read all of it).
    let plant = beam_on_hub(4, BeamRule::Hencky, EI, rho_A, L, 0.0, 0.0).unwrap();
    let map = DeltaMap::strain_gauges(&one, &plant, &[0.0]).unwrap();
    let mut read = [0.0];
    map.reduce(&[0.0, 0.0, 0.0, 0.01], &mut read);
    assert_eq!(read[0], 0.0);
    // A uniform bending (the same angle at every spring): the calibration K_root / K_design = 4
    // here, so the root gauge reads 4 x 0.01, the total bending, by coincidence of the Hencky rule.
    map.reduce(&[0.01; 4], &mut read);
    assert!((read[0] - 0.04).abs() < 1e-15, "{read:?}");
    // Refusals name the field.
    for (stations, says) in [(vec![], "one per fictitious joint"), (vec![1.0], "[0, 1)"), (vec![f64::NAN], "[0, 1)")] {
        let e = DeltaMap::strain_gauges(&one, &plant, &stations).unwrap_err().to_string();
        assert!(e.contains("sensors.strain_gauges") && e.contains(says), "{stations:?}: {e}");
    }
}

/// The extended filter's covariance on the arm held still converges to the steady solution of the
/// discrete Riccati equation of the arm linearised there, computed independently: `Phi = e^(A T)`
/// exactly (`zero_order_hold` of `linearise`, not the filter's RK4 polynomial), the end point's
/// rows from `linearise`'s `C_p`, the DARE by `dare_filter`'s doubling (not the filter's recursion).
#[test]
fn the_filters_steady_covariance_is_the_riccati_solution_of_the_linearised_arm() {
    use flexarm_estimation::kalman::dare_filter;
    let mut base = text("noncollocated_robust");
    base = edit::apply(&base, "trajectory.path.turns", "0.0").unwrap();
    base = edit::apply(&base, "trajectory.duration", "3.0").unwrap();
    // Noise-free sensors: the plant stays exactly at its equilibrium, the linearisation point.
    for ch in ["q", "delta", "p"] {
        base = edit::apply(&base, &format!("sensors.{ch}.noise_std"), "0.0").unwrap();
    }
    let mut case = load(&base).unwrap();
    let mut st = case.stepper().unwrap();
    let (sc, model) = (case.scenario().clone(), case.model().clone());
    let mut observed = Observed::new(case.controller_mut(), for_scenario(&model, &sc).unwrap().unwrap(), &[], false);
    let mut tau = nalgebra::DVector::zeros(model.n());
    while st.k() < 400 && st.observe() {
        let k = st.k();
        tau.copy_from(observed.step(k, st.measurement(), &st.desired()));
        assert!(st.apply(&tau, observed.report(), &[]));
    }
    let P_filter = observed.observer().covariance().unwrap().clone();
    // The independent solution at the state the filter last predicted from.
    let nv = model.nv();
    let s = observed.observer().estimate().clone();
    let (x, v) = (s.rows(0, nv).into_owned(), s.rows(nv, nv).into_owned());
    let lin = flexarm_dynamics::linear::linearise(&model, &x, &v, &tau);
    let (Phi, _) = flexarm_dynamics::linear::zero_order_hold(&lin.A, &lin.B, sc.T);
    let (n, m, dim) = (model.n(), model.m(), lin.C_p.nrows());
    let mut H = nalgebra::DMatrix::zeros(n + m + dim, 2 * nv);
    for i in 0..nv {
        H[(i, i)] = 1.0;
    }
    H.view_mut((nv, 0), (dim, 2 * nv)).copy_from(&lin.C_p);
    let R = nalgebra::DMatrix::from_diagonal_element(n + m + dim, n + m + dim, 4e-8);
    let (T, aq, ad) = (sc.T, 0.1f64, 1.0f64);
    let mut Q = nalgebra::DMatrix::zeros(2 * nv, 2 * nv);
    for i in 0..nv {
        let w = if i < n { aq * aq } else { ad * ad };
        Q[(i, i)] = w * T.powi(4) / 4.0;
        Q[(i, nv + i)] = w * T.powi(3) / 2.0;
        Q[(nv + i, i)] = w * T.powi(3) / 2.0;
        Q[(nv + i, nv + i)] = w * T * T;
    }
    let P_dare = dare_filter(&Phi, &H, &Q, &R, 80).expect("the DARE converges");
    let rel = (&P_filter - &P_dare).norm() / P_dare.norm();
    println!("|P_filter - P_dare| / |P_dare| = {rel:.3e}");
    assert!(rel < 1e-3, "the filter's steady covariance is {rel:.3e} off the Riccati solution");
    // Designed for another noise, it is not.
    let R10 = &R * 100.0;
    let P_other = dare_filter(&Phi, &H, &Q, &R10, 80).unwrap();
    assert!((&P_filter - &P_other).norm() / P_other.norm() > 0.1);
}
