//! Frequency-domain analysis (`flexarm_timescale::lti`, `flexarm_report::loops`) against
//! independent results: margins of loops with closed-form answers, zeros by the zero dynamics,
//! the collocated interlacing of a beam on a hub, the non-minimum-phase tip, and the composite
//! law's loop against the eigen-analysis that `flexarm analyze` reports.

use flexarm_dynamics::linear::linearise_named;
use flexarm_model::beam::BeamRule;
use flexarm_model::generate::beam_on_hub;
use flexarm_timescale::lti::{self, Loop, StateSpace, margins};
use flexarm_timescale::modes::{Joints, modes};
use nalgebra::{DMatrix, DVector};

fn ss(A: &[f64], B: &[f64], C: &[f64], n: usize, T: Option<f64>) -> StateSpace {
    StateSpace::new(
        DMatrix::from_row_slice(n, n, A),
        DMatrix::from_row_slice(n, 1, B),
        DMatrix::from_row_slice(1, n, C),
        DMatrix::zeros(1, 1),
        T,
    )
    .unwrap()
}

/// `L = 2 / (s + 1)^3`: phase crossover at `w = sqrt 3` with `|L| = 1/4` (GM = 20 log10 4 dB);
/// gain crossover at `w^2 = 2^(2/3) - 1`, PM = `180 - 3 atan w` deg, delay margin `PM / w`.
/// `L = 2 / (s (s + 1))`: no phase crossover, `w^4 + w^2 = 4`, PM = `90 - atan w`.
#[test]
fn margins_of_loops_with_closed_forms() {
    // (s + 1)^3 = s^3 + 3 s^2 + 3 s + 1, controllable canonical form.
    let cubic = ss(&[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1.0, -3.0, -3.0], &[0.0, 0.0, 1.0], &[2.0, 0.0, 0.0], 3, None);
    let m = margins(&cubic, &lti::log_grid(1e-3, 1e3, 2000));
    let gm = 20.0 * 4f64.log10();
    assert!((m.gain_margin_db.unwrap() - gm).abs() < 1e-9, "{m:?}");
    assert!((m.phase_crossover.unwrap() - 3f64.sqrt()).abs() < 1e-9);
    let wc = (2f64.powf(2.0 / 3.0) - 1.0).sqrt();
    let pm = 180.0 - 3.0 * wc.atan().to_degrees();
    assert!((m.gain_crossover.unwrap() - wc).abs() < 1e-9 && (m.phase_margin_deg.unwrap() - pm).abs() < 1e-7, "{m:?}");
    assert!((m.delay_margin.unwrap() - pm.to_radians() / wc).abs() < 1e-7);
    // The sensitivity peak on the grid is a lower bound of the true one and close to it.
    let fine = lti::log_grid(0.5, 3.0, 20001);
    let true_peak = fine.iter().map(|&w| 1.0 / (1.0 + cubic.response(w)[(0, 0)]).norm()).fold(0.0, f64::max);
    assert!(m.sensitivity_peak <= true_peak + 1e-12 && m.sensitivity_peak > 0.999 * true_peak);

    let integ = ss(&[0.0, 1.0, 0.0, -1.0], &[0.0, 1.0], &[2.0, 0.0], 2, None);
    let m = margins(&integ, &lti::log_grid(1e-3, 1e3, 2000));
    assert!(m.gain_margin_db.is_none() && m.phase_crossovers.is_empty());
    let wc = ((-1.0 + 17f64.sqrt()) / 2.0).sqrt();
    assert!((m.phase_margin_deg.unwrap() - (90.0 - wc.atan().to_degrees())).abs() < 1e-7, "{m:?}");
}

/// A discrete first-order system `x+ = a x + b u` has `G(z) = b / (z - a)`; its ZOH from
/// `x_dot = -x + u` has `a = e^-T`, `b = 1 - e^-T`; and a loop closed with a static gain has the
/// pole `a + b k`.
#[test]
fn discrete_responses_and_loops_match_their_formulas() {
    let T = 0.1;
    let c = ss(&[-1.0], &[1.0], &[1.0], 1, None);
    let d = lti::discretise(&c, T).unwrap();
    let (a, b) = ((-T).exp(), 1.0 - (-T).exp());
    assert!((d.A[(0, 0)] - a).abs() < 1e-14 && (d.B[(0, 0)] - b).abs() < 1e-14);
    for w in [0.1, 1.0, 10.0, 31.0] {
        let z = d.point(w);
        let want = nalgebra::Complex::new(b, 0.0) / (z - a);
        assert!((d.response(w)[(0, 0)] - want).norm() < 1e-13);
    }
    let k = -0.5;
    let K = StateSpace::new(
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 1),
        DMatrix::zeros(1, 0),
        DMatrix::from_element(1, 1, k),
        Some(T),
    )
    .unwrap();
    // A static gain (no state) has its gain as its response at every frequency.
    assert_eq!(K.response(1.0)[(0, 0)], nalgebra::Complex::new(k, 0.0));
    let lp = Loop::new(d.clone(), K).unwrap();
    let p = lp.poles();
    assert!((p[0].0 - (a + b * k)).abs() < 1e-14);
    // The loop transfer at the input: L = -k G.
    for w in [0.3, 3.0] {
        let want = d.response(w)[(0, 0)] * (-k);
        assert!((lp.at_input(0).response(w)[(0, 0)] - want).norm() < 1e-12);
    }
    // Mismatched periods and sizes are refused.
    let K2 = StateSpace::new(
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 1),
        DMatrix::zeros(1, 0),
        DMatrix::zeros(1, 1),
        Some(0.2),
    )
    .unwrap();
    assert!(matches!(Loop::new(d.clone(), K2), Err(lti::LtiError::Period(_))));
    assert!(
        StateSpace::new(DMatrix::zeros(2, 2), DMatrix::zeros(3, 1), DMatrix::zeros(1, 2), DMatrix::zeros(1, 1), None)
            .is_err()
    );
    assert!(matches!(lti::discretise(&d, T), Err(lti::LtiError::Period(_))));
}

/// Zeros by an independent route: for a square system with `D = 0` whose decoupling matrix
/// `C A^(r-1) B` (uniform relative degree `r`) is invertible, the zeros are the eigenvalues of the
/// zero dynamics `N^T (A - B (C A^(r-1) B)^-1 C A^r) N` on the kernel of `[C; ..; C A^(r-1)]`.
fn zeros_by_zero_dynamics(s: &StateSpace, r: usize) -> Vec<(f64, f64)> {
    let mut CA = s.C.clone();
    let mut stack: Vec<DMatrix<f64>> = Vec::new();
    for _ in 0..r - 1 {
        stack.push(CA.clone());
        CA = &CA * &s.A;
    }
    stack.push(CA.clone());
    let dec = &CA * &s.B;
    let Az = &s.A - &s.B * dec.try_inverse().unwrap() * (&CA * &s.A);
    let Q = DMatrix::from_fn(stack.len() * s.ny(), s.nx(), |i, j| stack[i / s.ny()][(i % s.ny(), j)]);
    // The kernel of Q: eigenvectors of Q^T Q with eigenvalue ~ 0.
    let eig = nalgebra::SymmetricEigen::new(Q.transpose() * &Q);
    let top = eig.eigenvalues.amax();
    let basis: Vec<DVector<f64>> = (0..s.nx())
        .filter(|&i| eig.eigenvalues[i] < 1e-12 * top)
        .map(|i| eig.eigenvectors.column(i).into_owned())
        .collect();
    let N = DMatrix::from_columns(&basis);
    let mut z = flexarm_timescale::eigenvalues(&(N.transpose() * Az * &N));
    z.sort_by(|a, b| (a.0.hypot(a.1)).total_cmp(&b.0.hypot(b.1)).then(a.1.total_cmp(&b.1)));
    z
}

fn close(a: &[(f64, f64)], b: &[(f64, f64)], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter().all(|x| b.iter().any(|y| (x.0 - y.0).hypot(x.1 - y.1) <= tol * (1.0 + x.0.hypot(x.1))))
}

/// The paper's arm, moving, with gravity: torque to end point (2 x 2, relative degree 2). The
/// QZ zeros of the system pencil equal the zero dynamics' eigenvalues.
#[test]
fn zeros_of_the_papers_arm_agree_with_the_zero_dynamics() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let x = DVector::from_vec(vec![0.3, 1.1, 0.01]);
    let v = DVector::from_vec(vec![0.2, -0.1, 0.05]);
    let tau = DVector::from_vec(vec![1.0, 0.5]);
    let lin = linearise_named(&model, &x, &v, &tau, &["end_point"]).unwrap();
    assert_eq!(lin.outputs, ["end_point.x", "end_point.y"]);
    let s = StateSpace::new(lin.A, lin.B, lin.C, lin.D, None).unwrap();
    let qz = s.zeros().unwrap();
    let zd = zeros_by_zero_dynamics(&s, 2);
    println!("zeros (QZ) {qz:.4?}\nzeros (zero dynamics) {zd:.4?}");
    assert_eq!(qz.len(), 2, "6 states - 2 outputs x relative degree 2");
    assert!(close(&qz, &zd, 1e-6), "{qz:?} vs {zd:?}");
    // Not square: refused.
    assert!(matches!(s.select(&[0], &[0, 1]).zeros(), Err(lti::LtiError::NotSquare { outputs: 1, inputs: 2 })));
    // The bending moment at the spring (a strain-gauge channel): K_s times the deflection's row.
    let mo = linearise_named(&model, &x, &v, &tau, &["moment.delta1", "delta1"]).unwrap();
    assert_eq!(mo.outputs, ["moment.delta1", "delta1"]);
    let ks = model.stiffness()[0];
    assert!(mo.C.row(0).iter().zip(mo.C.row(1).iter()).all(|(a, b)| *a == ks * b) && ks > 0.0);
    assert!(linearise_named(&model, &x, &v, &tau, &["moment.q1"]).is_err(), "an actuated joint has no spring");
    // An unknown output is refused naming it and the choices.
    let e = linearise_named(&model, &x, &v, &tau, &["elbow"]).unwrap_err();
    assert!(
        e.to_string().contains("`elbow`") && e.to_string().contains("q1") && e.to_string().contains("end_point.<x|y>"),
        "{e}"
    );
}

/// A single flexible link on a hub, eight Hencky segments, no damping: the hub-torque to
/// hub-angle transfer function (collocated) has its zeros at `+-j w` for the natural frequencies
/// of the same link with the hub clamped, and poles and zeros alternate on the imaginary axis;
/// the hub-torque to tip transfer function has zeros in the right half plane.
#[test]
fn collocated_zeros_interlace_and_the_tip_is_non_minimum_phase() {
    let model = beam_on_hub(8, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.5, 0.0).unwrap();
    let nv = model.nv();
    let (x, v, tau) = (DVector::zeros(nv), DVector::zeros(nv), DVector::zeros(1));
    let lin = linearise_named(&model, &x, &v, &tau, &["q1"]).unwrap();
    let hub = StateSpace::new(lin.A.clone(), lin.B.clone(), lin.C.clone(), lin.D.clone(), None).unwrap();
    let z = hub.zeros().unwrap();
    let clamped = modes(&model, &x, Joints::Locked).unwrap().omega;
    let free = modes(&model, &x, Joints::Free).unwrap().omega;
    assert_eq!(z.len(), 2 * clamped.len());
    let mut zw: Vec<f64> = z.iter().filter(|z| z.1 > 0.0).map(|z| z.1).collect();
    zw.sort_by(f64::total_cmp);
    for (a, b) in zw.iter().zip(&clamped) {
        assert!((a - b).abs() < 1e-6 * b, "zero {a} vs clamped frequency {b}");
    }
    assert!(z.iter().all(|z| z.0.abs() < 1e-6 * (1.0 + z.1.abs())), "undamped: zeros on the imaginary axis {z:?}");
    let mut pw: Vec<f64> = hub.poles().iter().filter(|p| p.1 > 1e-6).map(|p| p.1).collect();
    pw.sort_by(f64::total_cmp);
    let flex_free: Vec<f64> = free.iter().copied().filter(|w| *w > 1e-6).collect();
    assert_eq!(pw.len(), flex_free.len());
    for (a, b) in pw.iter().zip(&flex_free) {
        assert!((a - b).abs() < 1e-6 * b);
    }
    // Alternation: zero_1 < pole_1 < zero_2 < pole_2 < ...
    for i in 0..zw.len() {
        assert!(zw[i] < pw[i], "zero {} at {} above pole {}", i + 1, zw[i], pw[i]);
        if i + 1 < zw.len() {
            assert!(pw[i] < zw[i + 1]);
        }
    }
    let tip = linearise_named(&model, &x, &v, &tau, &["end_point.y"]).unwrap();
    let tip = StateSpace::new(tip.A, tip.B, tip.C, tip.D, None).unwrap();
    let zt = tip.zeros().unwrap();
    println!("tip zeros {zt:.3?}");
    assert!(zt.iter().any(|z| z.0 > 1e-3), "the tip's transfer function is non-minimum-phase: {zt:?}");
}

/// The composite law's loop read from the law's own step (`loops::loop_at`, the exact plant
/// linearisation) on the paper's arm without gravity, parameters at the measured state: the
/// controller's linear form is `composite_feedback`'s `(L1, L2)` and the closed loop's poles are
/// the sampled-data eigenvalues that `flexarm analyze` reports.
#[test]
fn the_composite_loop_has_the_eigenvalues_analyze_reports() {
    let (ron, urdf) = flexarm_model::sample::shipped_text("bodur_sezer_2link").unwrap();
    let ron = ron.replace("gravity: (0.0, -9.81, 0.0)", "gravity: (0.0, 0.0, 0.0)");
    let model =
        flexarm_model::Model::from_strs(&ron, urdf, flexarm_model::Sources { ron: "a.ron", urdf: "a.urdf" }).unwrap();
    let path = crate::sim::scenario_path("noncollocated");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = flexarm_sim::edit::apply(&text, "controller.parameters", "MeasuredState").unwrap();
    let sc = flexarm_sim::Scenario::from_ron(&text, "noncollocated.ron").unwrap();
    let mut case = flexarm_sim::Case::new(sc, model.clone(), None).unwrap();
    let tr = case.run().unwrap();
    let la = flexarm_report::loops::loop_at(&mut case, &tr, 0).unwrap();
    let (zs, zf) = (1.0 / (1.0 - (-20.0) * 0.005), 1.0 / (1.0 - (-60.0) * 0.005));
    let ep = flexarm_report::eigen_along(&model, &tr, &[0.0], zs, zf);
    let want = &ep[0].analysis.as_ref().unwrap().sampled_eigenvalues;
    println!("loop poles {:.6?}\nanalyze {want:.6?}", la.poles);
    // The law reads p and delta over two samples: D_0 = L1, D_1 = L2 on those channels.
    assert_eq!(la.form.taps.len(), 2, "{:?}", la.form);
    assert!(!la.form.truncated);
    // Later in the run the law is replayed on the run's states: it gives the run's torques
    // (ideal sensors, no limits), and its linear form is still the formula's.
    let later = flexarm_report::loops::controller_form(&mut case, &tr, 200).unwrap();
    assert!(later.replay_residual < 1e-9, "{}", later.replay_residual);
    assert_eq!(later.taps.len(), 2);
    let (dm, K1, K2, H1, H2) = flexarm_timescale::analysis::design_at(
        &model,
        &DVector::from_column_slice(&tr.x[0..3]),
        &DVector::zeros(3),
        0.005,
        zs,
        zf,
    )
    .unwrap();
    let (L1, L2) = flexarm_timescale::analysis::composite_feedback(&dm, &K1, &K2, &H1, &H2).unwrap();
    // channels: q1 q2 | delta1 | p.x p.y | qdot1 qdot2; X = [p; eps].
    let ch = &la.form.channels;
    let col = |name: &str| ch.iter().position(|c| c == name).unwrap();
    for (tap, L) in [(&la.form.taps[0], &L1), (&la.form.taps[1], &L2)] {
        for (j, name) in ["p.x", "p.y", "delta.delta1"].iter().enumerate() {
            for i in 0..2 {
                let (a, b) = (tap[(i, col(name))], L[(i, j)]);
                assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "{name}: {a} vs {b}");
            }
        }
        for name in ["q.q1", "q.q2", "qdot.q1", "qdot.q2"] {
            assert!(tap.column(col(name)).amax() < 1e-6 * (1.0 + L.amax()), "{name} is not read");
        }
    }
    assert!(close(&la.poles, want, 1e-5), "{:?} vs {want:?}", la.poles);
    assert!(la.spectral_radius < 1.0);
    // Margins exist at both inputs and the sensitivity is finite.
    for (name, m) in &la.margins {
        assert!(m.sensitivity_peak.is_finite() && m.sensitivity_peak >= 1.0 - 1e-9, "{name}: {m:?}");
        assert!(m.phase_margin_deg.is_some(), "{name}: {m:?}");
    }
}

/// The adaptive law (4.5)-(4.8) replayed on its run to t = 2 s and frozen there: its estimator
/// stops (the taps die within the composite law's two samples, not truncated), the replay gives
/// the run's torques, and the frozen loop is stable where the run converged.
#[test]
fn the_adaptive_law_frozen_at_its_estimate_has_a_finite_linear_form() {
    let mut case = flexarm_sim::Case::load(crate::sim::scenario_path("adaptive")).unwrap();
    let tr = case.run().unwrap();
    assert!(tr.divergence.is_none());
    let la = flexarm_report::loops::loop_at(&mut case, &tr, 400).unwrap();
    println!(
        "adaptive at 2 s: {} taps, tail {:.2e}, residual {:.2e}, radius {:.4}",
        la.form.taps.len(),
        la.form.tail,
        la.form.replay_residual,
        la.spectral_radius
    );
    assert!(!la.form.truncated && la.form.taps.len() <= 3, "{:?}", la.form);
    assert!(la.form.replay_residual < 1e-9);
    assert!(la.spectral_radius < 1.0);
}

/// Ho-Kalman on responses with known realisations: a leaky integrator `g a^(j-1)` (and the pure
/// integrator, `a = 1`) comes out with one state and its pole `a`; the sum of two such responses
/// (2 inputs, 1 output) with two states and both poles; every tap reproduced.
#[test]
fn ho_kalman_recovers_known_realisations() {
    use flexarm_report::loops::ho_kalman;
    for a in [0.9, 1.0] {
        let g = 0.7;
        let mut taps = vec![DMatrix::from_element(1, 1, 0.5)];
        taps.extend((1..=48).map(|j| DMatrix::from_element(1, 1, g * f64::powi(a, j - 1))));
        let (s, err) = ho_kalman(&taps, 0.01);
        assert_eq!(s.nx(), 1, "a = {a}");
        assert!((s.A[(0, 0)] - a).abs() < 1e-10 && err < 1e-10, "a = {a}: {:?}, {err}", s.A);
        assert_eq!(s.D[(0, 0)], 0.5);
    }
    let taps: Vec<DMatrix<f64>> = (0..=48)
        .map(|j| {
            if j == 0 {
                DMatrix::zeros(1, 2)
            } else {
                DMatrix::from_row_slice(1, 2, &[f64::powi(0.5, j - 1), -2.0 * f64::powi(0.95, j - 1)])
            }
        })
        .collect();
    let (s, err) = ho_kalman(&taps, 0.01);
    assert_eq!(s.nx(), 2);
    let mut p: Vec<f64> = s.poles().iter().map(|z| z.0).collect();
    p.sort_by(f64::total_cmp);
    assert!((p[0] - 0.5).abs() < 1e-8 && (p[1] - 0.95).abs() < 1e-8 && err < 1e-9, "{p:?} {err}");
}

/// The dc-motor stage (`loops::motor_stage`) against the simulator: on the paper's arm held at
/// rest by its PD-servo scenario's motors (currents carrying gravity, `L_a > 0`), the exact
/// zero-order hold of the augmented model equals the Jacobian of the simulator's one-sample map
/// (`Plant::hold_voltage`, RK4 at T/100) by central differences, states `[x; x_dot; i]`, input
/// the voltages.
#[test]
fn the_motor_stage_is_the_simulators_one_sample_map() {
    let (sc, model) = crate::sim::load("bodur_sezer_2link_pd_servo");
    let flexarm_sim::Actuator::DcMotors(motors) = &sc.actuator else { panic!("the scenario has dc motors") };
    let (x, v, tau) = flexarm_dynamics::statics::rest_at(&model, &[-0.6, 1.4]);
    let n = model.n();
    let i0: Vec<f64> = (0..n).map(|j| tau[j] * motors[j].n / motors[j].K_a).collect();
    let u0: Vec<f64> = (0..n).map(|j| motors[j].R_a * i0[j]).collect();
    let lin = linearise_named(&model, &x, &v, &tau, &["end_point"]).unwrap();
    let aug = flexarm_report::loops::motor_stage(lin, motors, &u0).unwrap();
    assert_eq!(aug.inputs, ["v_q1", "v_q2"]);
    assert_eq!(&aug.states[6..], ["i_q1", "i_q2"]);
    let T = sc.T;
    let c = StateSpace::new(aug.A.clone(), aug.B.clone(), aug.C.clone(), aug.D.clone(), None).unwrap();
    let d = lti::discretise(&c, T).unwrap();
    let nv = model.nv();
    let nz = 2 * nv + n;
    let step = |z: &DVector<f64>, u: &DVector<f64>| -> DVector<f64> {
        let mut p = flexarm_sim::Plant::new(&model);
        p.x.copy_from(&z.rows(0, nv));
        p.v.copy_from(&z.rows(nv, nv));
        p.current.copy_from(&z.rows(2 * nv, n));
        p.hold_voltage(motors, u, T / 100.0, 100);
        let mut out = DVector::zeros(nz);
        out.rows_mut(0, nv).copy_from(&p.x);
        out.rows_mut(nv, nv).copy_from(&p.v);
        out.rows_mut(2 * nv, n).copy_from(&p.current);
        out
    };
    let mut z0 = DVector::zeros(nz);
    z0.rows_mut(0, nv).copy_from(&x);
    z0.rows_mut(2 * nv, n).copy_from_slice(&i0);
    let u0v = DVector::from_vec(u0.clone());
    // At rest in equilibrium: the map keeps the state.
    assert!((step(&z0, &u0v) - &z0).amax() < 1e-9);
    let h = 1e-6;
    for c in 0..nz + n {
        let (mut zp, mut zm, mut up, mut um) = (z0.clone(), z0.clone(), u0v.clone(), u0v.clone());
        if c < nz {
            zp[c] += h;
            zm[c] -= h;
        } else {
            up[c - nz] += h;
            um[c - nz] -= h;
        }
        let col = (step(&zp, &up) - step(&zm, &um)) / (2.0 * h);
        let want = if c < nz { d.A.column(c).into_owned() } else { d.B.column(c - nz).into_owned() };
        let scale = 1.0 + want.amax();
        assert!((&col - &want).amax() < 1e-5 * scale, "column {c}: {col} vs {want}");
    }
}

/// A camera on the end point (sampled every 2 periods, one period late) is not in the linear
/// model: the linearisation refuses the loop, naming the channel, rather than report the margins
/// of immediate sensors; the same scenario with immediate sensors is linearised.
#[test]
fn a_slow_or_late_sensor_is_refused_by_the_linearisation() {
    let mut case = flexarm_sim::Case::load(crate::sim::scenario_path("noncollocated_camera")).unwrap();
    let tr = case.run().unwrap();
    assert!(tr.divergence.is_none());
    let e = flexarm_report::loops::loop_at(&mut case, &tr, 0).unwrap_err();
    assert!(e.starts_with("sensors.p samples every 2 periods, 1 late"), "{e}");
    let (mut sc, model, plant) = case.into_parts();
    sc.sensors.p = flexarm_sim::Channel { every: 1, latency: 0, ..sc.sensors.p };
    let mut immediate = flexarm_sim::Case::new(sc, model, plant).unwrap();
    let tr = immediate.run().unwrap();
    assert!(flexarm_report::loops::loop_at(&mut immediate, &tr, 0).is_ok());
}
