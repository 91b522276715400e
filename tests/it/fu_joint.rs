//! Fu, Gonzalez & Lee's joint-space controllers (§§5.2-5.6): each law checked against the
//! closed form its section derives (single-joint servo responses, the error recursion of
//! computed torque, the double-integrator minimum time, the sliding-mode decay, the decoupled
//! second-order response), and every shipped scenario run.

use crate::sim::load;
use flexarm_sim as sim;

use flexarm_control::pd_servo::{Derivative, MotorConstants, PdServoConfig, PdServoDesign, Resonance};
use flexarm_control::{Controller, ControllerSpec, Desired, JointDesired, Measurement};
use flexarm_model::{Model, Sources};
use flexarm_sim::actuator::{DcMotor, VoltageCurve};
use flexarm_sim::plant::Plant;
use nalgebra::DVector;

/// One revolute joint carrying a 2-kg rod (centre 0.3 m out), armature 0.3 kg m^2, damping
/// 0.5 N m s. `pendulum`: the axis is horizontal under gravity; else vertical (no gravity torque).
fn single_joint(pendulum: bool) -> Model {
    single_joint_damped(pendulum, 0.5)
}

fn single_joint_damped(pendulum: bool, damping: f64) -> Model {
    let axis = if pendulum { "0 1 0" } else { "0 0 1" };
    let urdf = format!(
        r#"<robot name="one">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="rod"/><axis xyz="{axis}"/></joint>
  <link name="rod"><inertial><origin xyz="0.3 0 0"/><mass value="2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial></link>
</robot>"#
    );
    let ron = format!(
        r#"ModelDescription(name: "one", urdf: "one.urdf",
        actuators: [(joint: "j1", reflected_inertia: 0.3, damping: Some({damping}))],
        end_point: (link: "rod", offset: (0.6, 0.0, 0.0)), task_space: PlanarXY, gravity: (0.0, 0.0, -9.81))"#
    );
    Model::from_strs(&ron, &urdf, Sources { ron: "one.ron", urdf: "one.urdf" }).expect("valid test joint")
}

const GEAR: f64 = 0.3;

fn motor_constants() -> MotorConstants {
    MotorConstants { K_a: 0.26, K_b: 0.26, R_a: 1.6, n: GEAR }
}

/// The plant's motor: the design's constants, inductance `L_a` (H), an unlimited supply (linear analysis).
fn dc_motor_with(L_a: f64) -> DcMotor {
    DcMotor { K_a: 0.26, K_b: 0.26, R_a: 1.6, L_a, n: GEAR, V_max: 1e9, curve: VoltageCurve::Linear }
}

/// `L_a = 0.48 mH`: an electrical time constant `L_a / R_a = 0.3 ms`, 1/330 of the servo's.
fn dc_motor() -> DcMotor {
    dc_motor_with(0.00048)
}

/// `(omega_n, zeta)` of the dominant root pair of the servo's continuous characteristic polynomial
/// with the inductance kept, (5.3-20) closed by (5.3-27):
/// `J L s^3 + (L f + R J) s^2 + (R f + K_a K_b + K_a K_v) s + K_a K_p`.
fn third_order_dominant(d: &PdServoDesign, mo: &DcMotor) -> (f64, f64) {
    let (J, f, L, R) = (d.J_eff[0], d.f_eff[0], mo.L_a, mo.R_a);
    let c = [J * L, L * f + R * J, R * f + mo.K_a * mo.K_b + mo.K_a * d.K_v[0], mo.K_a * d.K_p[0]];
    let comp = nalgebra::Matrix3::new(-c[1] / c[0], -c[2] / c[0], -c[3] / c[0], 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut roots: Vec<nalgebra::Complex<f64>> = comp.complex_eigenvalues().iter().copied().collect();
    roots.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
    let (s1, s2) = (roots[0], roots[1]);
    let wn = (s1 * s2).re.sqrt();
    (wn, -(s1 + s2).re / (2.0 * wn))
}

fn servo_config(omega_n: f64, zeta: f64, ff: bool, derivative: Derivative) -> PdServoConfig {
    PdServoConfig {
        omega_n: vec![omega_n],
        zeta,
        motors: vec![motor_constants()],
        resonance: Resonance::Unknown,
        allow_resonance: false,
        gravity_feedforward: ff,
        derivative,
        setpoint_period: None,
        sampling_rule: false,
        rates: flexarm_control::joint_target::Rates::Tachometer,
    }
}

fn servo_spec(c: &PdServoConfig) -> ControllerSpec {
    ControllerSpec::from(flexarm_control::pd_servo::PdServoConfig {
        omega_n: c.omega_n.clone(),
        zeta: c.zeta,
        motors: c.motors.clone(),
        resonance: c.resonance.clone(),
        allow_resonance: c.allow_resonance,
        gravity_feedforward: c.gravity_feedforward,
        derivative: c.derivative,
        setpoint_period: c.setpoint_period,
        sampling_rule: c.sampling_rule,
        rates: c.rates,
    })
}

/// Runs `controller` on `plant_model` through `motors` (voltage commands) for `steps` periods,
/// the joint reference from `reference(k) -> (q^d, q_dot^d)`; returns the sampled joint angle.
fn servo_loop(
    plant_model: &Model,
    controller: &mut dyn Controller,
    motors: &[DcMotor],
    T: f64,
    subs: usize,
    steps: usize,
    reference: impl Fn(usize) -> (f64, f64),
) -> Vec<f64> {
    let mut plant = Plant::new(plant_model);
    let (n, m, dim) = (plant_model.n(), plant_model.m(), plant_model.task_space().dim());
    let mut y = Measurement::zeros(n, m, dim);
    let pd = DVector::zeros(dim);
    let mut j = JointDesired::zeros(n);
    let mut volts = DVector::zeros(n);
    let mut q = Vec::with_capacity(steps);
    controller.reset();
    for k in 0..steps {
        y.q[0] = plant.x[0];
        y.qdot[0] = plant.v[0];
        q.push(plant.x[0]);
        let (r, rd) = reference(k);
        j.now[0] = r;
        j.qd[0] = rd;
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let v = controller.step(k, &y, &d);
        for (i, mo) in motors.iter().enumerate() {
            volts[i] = mo.applied(v[i]);
        }
        plant.hold_voltage(motors, &volts, T / subs as f64, subs);
    }
    q
}

/// `(omega_n, zeta)` of the dominant pole pair fitted (least squares, AR(2)) to the sampled free
/// error `e_k` over `range`.
fn fit_second_order(e: &[f64], range: std::ops::Range<usize>, T: f64) -> (f64, f64) {
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in range {
        let (x1, x2, y) = (e[k], e[k - 1], e[k + 1]);
        a11 += x1 * x1;
        a12 += x1 * x2;
        a22 += x2 * x2;
        b1 += x1 * y;
        b2 += x2 * y;
    }
    let det = a11 * a22 - a12 * a12;
    let (c1, c2) = ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det);
    // z^2 - c1 z - c2 = 0; s = ln z / T.
    let disc = nalgebra::Complex::new(c1 * c1 + 4.0 * c2, 0.0).sqrt();
    let z1 = (nalgebra::Complex::new(c1, 0.0) + disc) / 2.0;
    let z2 = (nalgebra::Complex::new(c1, 0.0) - disc) / 2.0;
    let (s1, s2) = (z1.ln() / T, z2.ln() / T);
    let wn = (s1 * s2).re.sqrt();
    (wn, -(s1 + s2).re / (2.0 * wn))
}

const T_SERVO: f64 = 0.000875;

/// Fu (i): on one joint with armature inductance, the servo's closed loop has the designed
/// `omega_n` and `zeta` (fitted to the step response within 2 %), and its steady errors are those
/// of (5.3-48), (5.3-53) and (5.3-56) within 2 %.
#[test]
fn pd_servo_single_joint_has_fus_poles_and_steady_errors() {
    let motors = [dc_motor()];
    let T = T_SERVO;
    // Poles: a step on the vertical joint (no gravity), derivative on the measurement.
    let flat = single_joint(false);
    for (wn, zeta) in [(10.0, 1.0), (8.0, 1.5)] {
        let c = servo_config(wn, zeta, false, Derivative::Measurement);
        let mut ctrl = servo_spec(&c).build(&flat, T, &[0.0]).unwrap();
        let A = 0.01;
        let q = servo_loop(&flat, ctrl.as_mut(), &motors, T, 4, 3000, |_| (A, 0.0));
        let e: Vec<f64> = q.iter().map(|x| A - x).collect();
        // After the electrical transient (L_a / R_a = 3 ms), before e reaches rounding.
        let (w, z) = fit_second_order(&e, 60..1500, T);
        println!("design omega_n = {wn}, zeta = {zeta}: fitted {w:.4}, {z:.4}");
        assert!((w / wn - 1.0).abs() < 0.02, "omega_n fitted {w} vs {wn}");
        assert!((z / zeta - 1.0).abs() < 0.02, "zeta fitted {z} vs {zeta}");
        // A ten times larger inductance (4.8 mH, 3 ms) moves the poles off Fu's second-order
        // design (which neglects L_a, 5.3-21) by a few per cent; they are then those of the cubic.
        let slow = [dc_motor_with(0.0048)];
        let d = PdServoDesign::new(&flat, &c, T, &[0.0]).unwrap();
        let mut ctrl = servo_spec(&c).build(&flat, T, &[0.0]).unwrap();
        let q = servo_loop(&flat, ctrl.as_mut(), &slow, T, 4, 3000, |_| (A, 0.0));
        let e: Vec<f64> = q.iter().map(|x| A - x).collect();
        let (w3, z3) = fit_second_order(&e, 100..1500, T);
        let (wc, zc) = third_order_dominant(&d, &slow[0]);
        println!("  L_a = 4.8 mH: fitted {w3:.4}, {z3:.4}; the cubic's dominant pair {wc:.4}, {zc:.4}");
        assert!((w3 / wc - 1.0).abs() < 0.01 && (z3 / zc - 1.0).abs() < 0.01);
    }
    let design = |m: &Model, c: &PdServoConfig| PdServoDesign::new(m, c, T, &[0.0]).unwrap();
    let (K_a, R_a, K_b, n) = (0.26, 1.6, 0.26, GEAR);
    // (5.3-48): a step under gravity without feedforward; the disturbance at the motor shaft is
    // D = n tau_L with tau_L the gravity torque at the final angle, e_ssp = n R_a D / (K_a K_p).
    let pend = single_joint(true);
    let c = servo_config(10.0, 1.0, false, Derivative::Measurement);
    let d = design(&pend, &c);
    let mut ctrl = servo_spec(&c).build(&pend, T, &[0.0]).unwrap();
    let A = 0.3;
    let q = servo_loop(&pend, ctrl.as_mut(), &motors, T, 4, 8000, |_| (A, 0.0));
    let e_sim = A - q[q.len() - 1];
    let tau_L = |theta: f64| {
        let mut data = flexarm_dynamics::Data::new(&pend);
        flexarm_dynamics::gravity(&pend, &mut data, &DVector::from_element(1, theta))[0]
    };
    let e_fu = n * R_a * (n * tau_L(A - e_sim)) / (K_a * d.K_p[0]);
    println!("(5.3-48): simulated {e_sim:.6e} rad, Fu {e_fu:.6e} rad");
    assert!(e_sim.abs() > 1e-3, "the gravity error is visible");
    assert!((e_sim / e_fu - 1.0).abs() < 0.02, "(5.3-48): {e_sim} vs {e_fu}");
    // (5.3-53): with gravity feedforward from the design model and a 0.5-kg payload the design
    // does not know, the remaining disturbance T_e is the payload's gravity torque.
    let c = servo_config(10.0, 1.0, true, Derivative::Measurement);
    let heavier = pend.with_payload(0.5, nalgebra::Vector3::zeros(), nalgebra::Matrix3::zeros()).unwrap();
    let mut ctrl = servo_spec(&c).build(&pend, T, &[0.0]).unwrap();
    let q = servo_loop(&heavier, ctrl.as_mut(), &motors, T, 4, 8000, |_| (A, 0.0));
    let e_sim = A - q[q.len() - 1];
    let theta = A - e_sim;
    let tau_e = {
        let mut data = flexarm_dynamics::Data::new(&heavier);
        flexarm_dynamics::gravity(&heavier, &mut data, &DVector::from_element(1, theta))[0] - tau_L(theta)
    };
    let e_fu = n * R_a * (n * tau_e) / (K_a * d.K_p[0]);
    println!("(5.3-53): simulated {e_sim:.6e} rad, Fu {e_fu:.6e} rad");
    assert!((e_sim / e_fu - 1.0).abs() < 0.02, "(5.3-53): {e_sim} vs {e_fu}");
    // (5.3-56): a ramp A t on the vertical joint, derivative on the error, no disturbance:
    // e_ssv = (R_a f_eff + K_a K_b) A / (K_a K_p).
    let c = servo_config(10.0, 1.0, false, Derivative::Error);
    let d = design(&flat, &c);
    let mut ctrl = servo_spec(&c).build(&flat, T, &[0.0]).unwrap();
    let rate = 0.2;
    let q = servo_loop(&flat, ctrl.as_mut(), &motors, T, 4, 8000, |k| (rate * k as f64 * T, rate));
    let k = q.len() - 1;
    let e_sim = rate * k as f64 * T - q[k];
    let e_fu = (R_a * d.f_eff[0] + K_a * K_b) * rate / (K_a * d.K_p[0]);
    println!("(5.3-56): simulated {e_sim:.6e} rad, Fu {e_fu:.6e} rad");
    assert!((e_sim / e_fu - 1.0).abs() < 0.02, "(5.3-56): {e_sim} vs {e_fu}");
}

/// Fu (ii): with the derivative on the error (5.3-27) the step response overshoots by the zero
/// `-K_p / K_v` of (5.3-29), as the analytic response says; on the measurement it does not.
#[test]
fn pd_servo_zero_overshoot_matches_the_analytic_response() {
    let motors = [dc_motor()];
    let T = T_SERVO;
    let flat = single_joint(false);
    let (wn, A) = (10.0, 0.01);
    let c = servo_config(wn, 1.0, false, Derivative::Error);
    let d = PdServoDesign::new(&flat, &c, T, &[0.0]).unwrap();
    assert!(d.K_v[0] > 0.0, "the zero is in the left half plane");
    let mut ctrl = servo_spec(&c).build(&flat, T, &[0.0]).unwrap();
    // The sampled step: q^d = A from k = 0, its derivative the backward difference A / T at k = 0.
    let q = servo_loop(&flat, ctrl.as_mut(), &motors, T, 4, 3000, |k| (A, if k == 0 { A / T } else { 0.0 }));
    let peak_sim = q.iter().copied().fold(f64::MIN, f64::max) / A - 1.0;
    // Analytic (5.3-29) at zeta = 1: theta/A = 1 - e^(-wt)(1 + wt) + (K_v/K_p) w^2 t e^(-wt).
    let r = d.K_v[0] / d.K_p[0];
    let peak_fu = (1..100_000)
        .map(|i| {
            let t = i as f64 * 1e-5;
            1.0 - (-wn * t).exp() * (1.0 + wn * t) + r * wn * wn * t * (-wn * t).exp()
        })
        .fold(f64::MIN, f64::max)
        - 1.0;
    println!(
        "overshoot: simulated {:.3} %, analytic {:.3} % (zero at {:.3} rad/s)",
        peak_sim * 100.0,
        peak_fu * 100.0,
        -1.0 / r
    );
    assert!(peak_fu > 0.05, "the zero makes a visible overshoot");
    assert!((peak_sim / peak_fu - 1.0).abs() < 0.05, "overshoot {peak_sim} vs {peak_fu}");
    let c = servo_config(wn, 1.0, false, Derivative::Measurement);
    let mut ctrl = servo_spec(&c).build(&flat, T, &[0.0]).unwrap();
    let q = servo_loop(&flat, ctrl.as_mut(), &motors, T, 4, 3000, |_| (A, 0.0));
    let peak = q.iter().copied().fold(f64::MIN, f64::max) / A - 1.0;
    assert!(peak < 0.005, "no zero, critically damped: no overshoot ({peak})");
}

/// A closed loop of a torque-commanding controller on `plant_model` (ideal actuators), from rest at
/// `x0`, the joint reference written by `reference(k, &mut j)`. Returns the sampled `q`, the torques
/// and the controller's diagnostics, one `Vec` per sample.
struct Run {
    q: Vec<DVector<f64>>,
    tau: Vec<DVector<f64>>,
    diag: Vec<Vec<f64>>,
}

fn torque_loop(
    plant_model: &Model,
    controller: &mut dyn Controller,
    T: f64,
    subs: usize,
    steps: usize,
    x0: &[f64],
    reference: impl Fn(usize, &mut JointDesired<f64>),
) -> Run {
    let mut plant = Plant::new(plant_model);
    let (n, m, dim) = (plant_model.n(), plant_model.m(), plant_model.task_space().dim());
    plant.x.copy_from_slice(x0);
    let mut y = Measurement::zeros(n, m, dim);
    let pd = DVector::zeros(dim);
    let mut j = JointDesired::zeros(n);
    let mut run = Run { q: Vec::new(), tau: Vec::new(), diag: Vec::new() };
    controller.reset();
    for k in 0..steps {
        y.q.copy_from(&plant.x.rows(0, n));
        y.delta.copy_from(&plant.x.rows(n, m));
        y.qdot.copy_from(&plant.v.rows(0, n));
        reference(k, &mut j);
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let tau = controller.step(k, &y, &d).clone_owned();
        run.q.push(y.q.clone());
        run.diag.push(controller.diagnostics().to_vec());
        plant.hold(&tau, T / subs as f64, subs);
        run.tau.push(tau);
    }
    run
}

fn hold_at(q: Vec<f64>) -> impl Fn(usize, &mut JointDesired<f64>) {
    move |_, j| {
        j.now.copy_from_slice(&q);
        j.next.copy_from_slice(&q);
        j.prev.copy_from_slice(&q);
        j.qd.fill(0.0);
        j.qdd.fill(0.0);
    }
}

fn puma3_start() -> Vec<f64> {
    vec![0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI]
}

/// Fu (B): computed torque in N-E form on the exact model: the error obeys (5.3-67) sampled, i.e.
/// the poles fitted to each joint's error are those placed (`s = -20` double, as the held-torque
/// recursion `[e; e_dot]_(k+1) = Phi [e; e_dot]_k` places them) within 1 %.
#[test]
fn computed_torque_ne_places_the_error_poles() {
    let model = flexarm_model::sample::puma560_3j();
    let T = 0.002;
    let s = -20.0;
    let spec = ControllerSpec::from(flexarm_control::computed_torque::ComputedTorqueNeConfig {
        s,
        rates: flexarm_control::joint_target::Rates::Tachometer,
    });
    let mut ctrl = spec.build(&model, T, &puma3_start()).unwrap();
    let q0 = puma3_start();
    let qd: Vec<f64> = q0.iter().zip([0.01, -0.008, 0.012]).map(|(a, b)| a + b).collect();
    let run = torque_loop(&model, ctrl.as_mut(), T, 8, 400, &q0, hold_at(qd.clone()));
    // The sampled design: a double integrator under held e_ddot = -K_p e_k - K_v e_dot_k.
    let (kp, kv) = (s * s, -2.0 * s);
    let phi = nalgebra::Matrix2::new(1.0 - kp * T * T / 2.0, T - kv * T * T / 2.0, -kp * T, 1.0 - kv * T);
    let ev = phi.complex_eigenvalues();
    let (s1, s2) = (ev[0].ln() / T, ev[1].ln() / T);
    let wn_d = (s1 * s2).re.sqrt();
    let zeta_d = -(s1 + s2).re / (2.0 * wn_d);
    for i in 0..3 {
        let e: Vec<f64> = run.q.iter().map(|q| qd[i] - q[i]).collect();
        let (w, z) = fit_second_order(&e, 2..300, T);
        println!(
            "joint {i}: fitted omega_n {w:.4}, zeta {z:.4}; placed (sampled) {wn_d:.4}, {zeta_d:.4}; continuous 20, 1"
        );
        assert!((w / wn_d - 1.0).abs() < 0.01 && (z / zeta_d - 1.0).abs() < 0.01, "joint {i}");
    }
}

/// Fu (B): the loss of the N-E computed torque under a design model 10 % off and the PUMA's
/// maximum payload (2.5 kg), measured on the 2-s move.
#[test]
fn computed_torque_ne_under_model_error_and_payload() {
    let (mut sc, model) = load("puma560_3j_computed_torque_ne");
    let exact = sim::run_scenario(&model, &sc).unwrap();
    let err = |tr: &sim::Trace| {
        (0..tr.len())
            .flat_map(|k| (0..3).map(move |i| (k, i)))
            .map(|(k, i)| tr.joint_error(k, i).unwrap().abs())
            .fold(0.0, f64::max)
    };
    sc.plant.payload = Some(flexarm_sim::Payload { mass: 2.5, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) });
    let payload = sim::run_scenario(&model, &sc).unwrap();
    sc.plant.payload = None;
    sc.plant.inertia_error = Some(flexarm_sim::InertiaError { fraction: 0.1, seed: 7 });
    let inertia = sim::run_scenario(&model, &sc).unwrap();
    let (e0, e1, e2) = (err(&exact), err(&payload), err(&inertia));
    println!(
        "computed_torque_ne max joint error: exact {e0:.3e}, 2.5 kg payload {e1:.3e}, 10 % inertia error {e2:.3e} rad"
    );
    assert!(e0 < 1e-4 && e1 > 10.0 * e0 && e2 > e0, "model error costs tracking");
    assert!(e1 < 0.05 && e2 < 0.05, "but the loop stays close");
}

/// Fu (E): a step on one joint follows (5.6-24) within 1 % of the step, the others stay within
/// 1e-3 rad (exact model); under a 10 % inertia error the coupling is measured.
#[test]
fn nonlinear_decoupled_step_follows_5_6_24_and_decouples() {
    let model = flexarm_model::sample::puma560_3j();
    let T = 0.001;
    let w = 20.0;
    let spec = ControllerSpec::from(flexarm_control::nonlinear_decoupled::NonlinearDecoupledConfig {
        alpha0: vec![w * w; 3],
        alpha1: vec![2.0 * w; 3],
        lambda: vec![w * w; 3],
        input: flexarm_control::nonlinear_decoupled::DecoupledInput::Setpoint,
        rates: flexarm_control::joint_target::Rates::Tachometer,
    });
    let q0 = puma3_start();
    let step = 0.1;
    for (label, plant) in [("exact", model.clone()), ("10 % inertia error", model.with_inertia_error(0.1, 3).unwrap())]
    {
        for i in 0..3 {
            let mut qd = q0.clone();
            qd[i] += step;
            let mut ctrl = spec.build(&model, T, &q0).unwrap();
            let run = torque_loop(&plant, ctrl.as_mut(), T, 4, 1000, &q0, hold_at(qd));
            let mut dev_i: f64 = 0.0;
            let mut dev_other: f64 = 0.0;
            for (k, q) in run.q.iter().enumerate() {
                let t = k as f64 * T;
                let fu = q0[i] + step * (1.0 - (-w * t).exp() * (1.0 + w * t));
                dev_i = dev_i.max((q[i] - fu).abs());
                for o in (0..3).filter(|&o| o != i) {
                    dev_other = dev_other.max((q[o] - q0[o]).abs());
                }
            }
            println!(
                "{label}, step on joint {i}: max |theta_i - (5.6-24)| = {dev_i:.3e} rad, others moved {dev_other:.3e} rad"
            );
            if label == "exact" {
                assert!(dev_i < 0.01 * step, "joint {i} follows (5.6-24)");
                assert!(dev_other < 1e-3, "the other joints stay put");
            }
        }
    }
}

/// Fu (E): with `w = (q_ddot^d + alpha_1 q_dot^d + alpha_0 q^d) / lambda` the decoupled law is
/// computed torque with `K_p = alpha_0`, `K_v = alpha_1`, to 1e-12.
#[test]
fn nonlinear_decoupled_tracking_equals_computed_torque() {
    let (sc, model) = load("puma560_computed_torque_ne");
    let T = sc.T;
    let n = model.n();
    let nd = ControllerSpec::from(flexarm_control::nonlinear_decoupled::NonlinearDecoupledConfig {
        alpha0: vec![400.0; n],
        alpha1: vec![40.0; n],
        lambda: vec![3.7; n],
        input: flexarm_control::nonlinear_decoupled::DecoupledInput::Tracking,
        rates: flexarm_control::joint_target::Rates::Tachometer,
    });
    let mut a = nd.build(&model, T, &sc.seed(&model)).unwrap();
    let mut b = sc.controller.build(&model, T, &sc.seed(&model)).unwrap();
    let samples = (2.0 / T) as usize;
    let r = sim::Reference::resolve(&model, &sc.trajectory, T, samples + 2, &sc.seed(&model)).unwrap();
    let mut j = JointDesired::zeros(n);
    let pd = DVector::zeros(model.task_space().dim());
    let mut y = Measurement::zeros(n, 0, model.task_space().dim());
    let mut worst: f64 = 0.0;
    for k in 0..samples {
        r.joint_at(k, &mut j);
        // A measured state near the reference, off it by a deterministic wobble.
        for i in 0..n {
            y.q[i] = j.now[i] + 0.01 * ((k + 3 * i) as f64 * 0.1).sin();
            y.qdot[i] = j.qd[i] + 0.05 * ((k + 5 * i) as f64 * 0.07).cos();
        }
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let ta = a.step(k, &y, &d).clone_owned();
        let tb = b.step(k, &y, &d);
        worst = worst.max((&ta - tb).abs().max() / (1.0 + tb.abs().max()));
    }
    println!("nonlinear decoupled (tracking) vs computed torque N-E: max relative difference {worst:.2e}");
    assert!(worst < 1e-12);
}

/// Fu (C): on a plant that is exactly the linear model (one joint, constant inertia, no gravity,
/// no damping) the near-minimum-time move from rest reaches its terminal zone at
/// `t* = sqrt(2 d (1/v^+ + 1/|v^-|))` within one sample, then settles there.
#[test]
fn near_min_time_meets_the_double_integrator_minimum_time() {
    let model = single_joint_damped(false, 0.0);
    let T = 0.002;
    let (_, g) = flexarm_control::near_min_time::NearMinTime::<f64>::linearisation(&model, &[0.0]);
    assert!(g[0].abs() < 1e-12);
    for (target, u) in [(1.0, 2.0), (-0.4, 5.0), (2.5, 1.0)] {
        let spec = ControllerSpec::from(flexarm_control::near_min_time::NearMinTimeConfig {
            target: vec![target],
            u_max: vec![u],
            rates: flexarm_control::joint_target::Rates::Tachometer,
        });
        let mut ctrl = spec.build(&model, T, &[0.0]).unwrap();
        let (D, _) = flexarm_control::near_min_time::NearMinTime::<f64>::linearisation(&model, &[target]);
        // In zeta = D xi the distance is D |target| and the bounds are +-u (no gravity).
        let d = D[(0, 0)] * target.abs();
        let t_star = (2.0 * d * (1.0 / u + 1.0 / u)).sqrt();
        let steps = ((t_star + 1.0) / T) as usize;
        let run = torque_loop(&model, ctrl.as_mut(), T, 4, steps, &[0.0], hold_at(vec![target]));
        let k_zone = run.diag.iter().position(|d| d[0] == 0.0).expect("reaches the terminal zone");
        let t_zone = k_zone as f64 * T;
        let at_bound =
            run.tau[..k_zone].iter().filter(|t| (t[0].abs() - u).abs() < 1e-9).count() as f64 / k_zone as f64;
        let final_err = (run.q.last().unwrap()[0] - target).abs();
        println!(
            "d = {target} rad, u = {u} N m: t* = {t_star:.4} s, terminal zone at {t_zone:.4} s; torque at its bound {:.1} % of the move; final error {final_err:.1e}",
            at_bound * 100.0
        );
        assert!((t_zone - t_star).abs() <= T + 1e-12, "t* within a sample");
        assert!(at_bound > 0.99, "bang-bang: the torque sits at its bound (all but the switching sample)");
        assert!(final_err < 1e-6);
    }
}

/// Fu (C) on the three-joint PUMA: the time to a 1-mrad ball against the slowest decoupled `t*`,
/// the torque at its bound during the move, and computed torque clipped to the same bounds.
#[test]
fn near_min_time_on_the_puma() {
    let (sc, model) = load("puma560_3j_near_min_time");
    let flexarm_control::spec::LawConfig::NearMinTime(flexarm_control::near_min_time::NearMinTimeConfig {
        target,
        u_max,
        ..
    }) = &sc.controller.law
    else {
        panic!()
    };
    let tr = sim::run_scenario(&model, &sc).unwrap();
    assert!(tr.divergence.is_none());
    let n = model.n();
    let nv = model.nv();
    let ball = |tr: &sim::Trace| {
        let last_out = (0..tr.len()).rev().find(|&k| (0..n).any(|i| (tr.x[k * nv + i] - target[i]).abs() > 1e-3));
        last_out.map_or(0.0, |k| tr.t[k + 1])
    };
    // The slowest decoupled minimum time (5.4-15), (5.4-16).
    let (D, g) = flexarm_control::near_min_time::NearMinTime::<f64>::linearisation(&model, target);
    let xi0: Vec<f64> = (0..n).map(|i| tr.x[i] - target[i]).collect();
    let zeta0 = &D * DVector::from_column_slice(&xi0);
    let t_star = (0..n)
        .map(|i| {
            let (vp, vm) = (u_max[i] - g[i], -u_max[i] - g[i]);
            (2.0 * zeta0[i].abs() * (1.0 / vp + 1.0 / vm.abs())).sqrt()
        })
        .fold(0.0, f64::max);
    let t_nmt = ball(&tr);
    // Per joint: the torque holds its bound through the acceleration arc, up to the switch the
    // linear model predicts, t_1 = sqrt(2 d / (v+ (1 + v+/|v-|))) (for a push towards +); on the
    // braking arc the nonlinear plant makes the law correct by the landing value each sample, a
    // little inside the bound: its mean |u|/u_max is reported.
    let bang = (0..tr.len()).filter(|&k| (0..n).any(|i| tr.diag[k * n + i] != 0.0)).count();
    let mut worst_arc: f64 = f64::INFINITY;
    for i in 0..n {
        let (vp, vm) = (u_max[i] - g[i], -u_max[i] - g[i]);
        let (a, b) = if zeta0[i] < 0.0 { (vp, -vm) } else { (-vm, vp) };
        let t1 = (2.0 * zeta0[i].abs() / (a * (1.0 + a / b))).sqrt();
        let first_off = (0..tr.len()).position(|k| (tr.tau[k * n + i].abs() - u_max[i]).abs() > 1e-9).unwrap();
        let braking: Vec<usize> = (first_off..tr.len()).filter(|&k| tr.diag[k * n + i] != 0.0).collect();
        let mean =
            braking.iter().map(|&k| tr.tau[k * n + i].abs() / u_max[i]).sum::<f64>() / braking.len().max(1) as f64;
        println!(
            "  joint {i}: |u| = u_max for {:.3} s (linear-model switch at {t1:.3} s); braking arc {} samples at mean |u|/u_max = {mean:.2}",
            first_off as f64 * sc.T,
            braking.len()
        );
        worst_arc = worst_arc.min(first_off as f64 * sc.T / t1);
    }
    // Computed torque along the 2-s quintic, clipped to the same bounds.
    let (mut ct, _) = load("puma560_3j_computed_torque");
    ct.torque_limits = u_max.clone();
    let trc = sim::run_scenario(&model, &ct).unwrap();
    let t_ct = ball(&trc);
    println!(
        "puma560_3j: near-minimum-time in the 1-mrad ball after {t_nmt:.3} s (slowest decoupled t* = {t_star:.3} s); {bang} bang-bang samples; clipped computed torque on the 2-s quintic: {t_ct:.3} s"
    );
    assert!(t_nmt.is_finite() && t_nmt < 1.25 * t_star, "near-minimum-time: 'reasonably close' to t*");
    assert!(worst_arc > 0.8, "every torque at its bound through (most of) its acceleration arc");
    assert!(t_nmt < t_ct);
}

fn vsc_spec(phi: f64, rho: f64) -> ControllerSpec {
    ControllerSpec::from(flexarm_control::variable_structure::VariableStructureConfig {
        c: vec![10.0; 3],
        rho: vec![rho; 3],
        eta: vec![5.0; 3],
        phi,
        tracking: false,
        rates: flexarm_control::joint_target::Rates::Tachometer,
    })
}

/// Fu (D), the seed's regulator: the surfaces are reached within `|s_i(0)| / eta_i`, after which
/// `e_i` decays at `c_i` (5.5-7) within 5 %, the same under a 10 % inertia error and the maximum
/// payload (inside the declared bound `rho`); chattering with and without the boundary layer.
#[test]
fn variable_structure_reaches_and_slides() {
    let model = flexarm_model::sample::puma560_3j();
    let T = 0.001;
    let q0 = puma3_start();
    let qd: Vec<f64> = q0.iter().zip([0.2, -0.15, 0.25]).map(|(a, b)| a + b).collect();
    let heavy = model
        .with_payload(2.5, nalgebra::Vector3::zeros(), nalgebra::Matrix3::zeros())
        .unwrap()
        .with_inertia_error(0.1, 5)
        .unwrap();
    let mut chatter = Vec::new();
    for (label, plant) in [("exact", &model), ("2.5 kg payload and 10 % inertia error", &heavy)] {
        for phi in [0.0, 0.02] {
            let mut ctrl = vsc_spec(phi, 8.0).build(&model, T, &q0).unwrap();
            let run = torque_loop(plant, ctrl.as_mut(), T, 4, 3000, &q0, hold_at(qd.clone()));
            for i in 0..3 {
                let s0 = run.diag[0][i];
                // Reached: |s| within the boundary layer (or, without one, the first sign change).
                let reach = run
                    .diag
                    .iter()
                    .position(|d| if phi > 0.0 { d[i].abs() <= phi } else { d[i].signum() != s0.signum() })
                    .unwrap();
                let t_reach = reach as f64 * T;
                let bound = s0.abs() / 5.0;
                // The sliding decay: a log-linear fit of |e - e_end| while it falls from 1e-1 to 1e-4 of
                // the step (the boundary layer leaves an offset e_end = phi Delta / (K c) under model error).
                let e_end = run.q.last().unwrap()[i] - qd[i];
                let e: Vec<f64> = run.q.iter().map(|q| (q[i] - qd[i] - e_end).abs()).collect();
                let pts: Vec<(f64, f64)> = (reach..e.len())
                    .filter(|&k| e[k] < 1e-1 * (qd[i] - q0[i]).abs() && e[k] > 1e-4 * (qd[i] - q0[i]).abs())
                    .map(|k| (k as f64 * T, e[k].ln()))
                    .collect();
                let (mt, ml) = (
                    pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64,
                    pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64,
                );
                let slope = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum::<f64>()
                    / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
                println!(
                    "{label}, phi = {phi}: joint {i} reached after {t_reach:.3} s (bound {bound:.3} s), decay rate {:.3}/s (c = 10) over {} samples, offset {e_end:.1e} rad",
                    -slope,
                    pts.len()
                );
                assert!(t_reach <= bound + T, "reaching within |s(0)|/eta");
                if phi > 0.0 {
                    assert!(pts.len() > 20 && (-slope / 10.0 - 1.0).abs() < 0.05, "slides at c");
                }
            }
            // Chattering after reaching: sign changes of each torque's increment per second, total variation.
            let tv: f64 = run.tau.windows(2).skip(500).map(|w| (&w[1] - &w[0]).abs().sum()).sum();
            let flips = run
                .tau
                .windows(3)
                .skip(500)
                .filter(|w| (0..3).any(|i| (w[2][i] - w[1][i]) * (w[1][i] - w[0][i]) < 0.0))
                .count() as f64
                / ((run.tau.len() - 502) as f64 * T);
            println!("{label}, phi = {phi}: torque total variation after 0.5 s {tv:.1} N m, {flips:.0} reversals/s");
            chatter.push((tv, flips));
        }
    }
    assert!(chatter[1].0 < 0.1 * chatter[0].0 && chatter[3].0 < 0.1 * chatter[2].0, "the layer removes the chattering");
}

/// The field a bad controller is refused by.
fn refused_field(spec: &ControllerSpec, model: &Model, T: f64, seed: &[f64]) -> String {
    match spec.build(model, T, seed) {
        Err(flexarm_control::ControlError::BadField { field, reason }) => {
            assert!(!reason.is_empty());
            field
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted a bad controller {spec:?}"),
    }
}

/// Every bad parameter of the Fu joint-space laws is refused with the field's name, as a new
/// user would meet them in a scenario file.
#[test]
fn fu_laws_refuse_bad_parameters_by_field() {
    let (sc, model) = load("puma560_3j_pd_servo");
    let (T, seed) = (sc.T, sc.seed(&model));
    let field = |spec: &ControllerSpec| refused_field(spec, &model, T, &seed);
    let servo = |edit: &dyn Fn(&mut ControllerSpec)| {
        let mut s = sc.controller.clone();
        edit(&mut s);
        field(&s)
    };
    macro_rules! servo_edit {
        ($pat:ident => $body:expr) => {
            servo(&|s: &mut ControllerSpec| {
                if let flexarm_control::spec::LawConfig::PdServo(flexarm_control::pd_servo::PdServoConfig {
                    $pat,
                    ..
                }) = &mut s.law
                {
                    $body($pat)
                }
            })
        };
    }
    assert_eq!(servo_edit!(motors => |m: &mut Vec<MotorConstants>| m[1].n = 0.0), "controller.motors");
    assert_eq!(servo_edit!(motors => |m: &mut Vec<MotorConstants>| m[1].n = 1.5), "controller.motors");
    assert_eq!(servo_edit!(motors => |m: &mut Vec<MotorConstants>| m[0].R_a = -1.0), "controller.motors");
    assert_eq!(servo_edit!(motors => |m: &mut Vec<MotorConstants>| m[2].K_a = 0.0), "controller.motors");
    assert_eq!(servo_edit!(motors => |m: &mut Vec<MotorConstants>| { m.pop(); }), "controller.motors");
    assert_eq!(servo_edit!(zeta => |z: &mut f64| *z = 0.7), "controller.zeta");
    assert_eq!(servo_edit!(zeta => |z: &mut f64| *z = f64::NAN), "controller.zeta");
    // omega_n above omega_r / 2 (5.3-39), unless allowed.
    assert_eq!(servo_edit!(omega_n => |w: &mut Vec<f64>| *w = vec![200.0, 10.0, 10.0]), "controller.omega_n");
    let mut allowed = sc.controller.clone();
    if let flexarm_control::spec::LawConfig::PdServo(flexarm_control::pd_servo::PdServoConfig {
        omega_n,
        allow_resonance,
        ..
    }) = &mut allowed.law
    {
        *omega_n = vec![200.0, 10.0, 10.0];
        *allow_resonance = true;
    }
    assert!(allowed.build(&model, T, &seed).is_ok(), "allow_resonance admits it");
    assert_eq!(
        servo_edit!(resonance => |r: &mut Resonance| *r = Resonance::Measured { omega_0: vec![50.0; 3], J_0: vec![1.0, 0.0, 1.0] }),
        "controller.resonance"
    );
    assert_eq!(servo_edit!(resonance => |r: &mut Resonance| *r = Resonance::Unknown), "controller.omega_n");
    assert_eq!(servo_edit!(resonance => |r: &mut Resonance| *r = Resonance::FictitiousJoints), "controller.resonance");
    assert_eq!(servo_edit!(setpoint_period => |p: &mut Option<f64>| *p = Some(0.0281)), "controller.setpoint_period");
    let n3 = || flexarm_control::Precision::F64;
    let rates = flexarm_control::joint_target::Rates::Tachometer;
    // Near-minimum-time.
    let nmt = |target: Vec<f64>, u_max: Vec<f64>| {
        ControllerSpec::from(flexarm_control::near_min_time::NearMinTimeConfig { target, u_max, rates })
            .with_precision(n3())
    };
    let q_f = vec![0.8, 1.1853981633974483, 2.541592653589793];
    assert_eq!(field(&nmt(q_f.clone(), vec![60.0, 0.0, 60.0])), "controller.u_max");
    assert_eq!(field(&nmt(q_f.clone(), vec![60.0, 1.0, 60.0])), "controller.u_max", "|c_i| >= u_max");
    assert_eq!(field(&nmt(vec![0.0, f64::NAN, 0.0], vec![60.0; 3])), "controller.target");
    assert_eq!(field(&nmt(vec![0.0; 2], vec![60.0; 3])), "controller.target");
    // Variable structure.
    let vsc = |c: f64, eta: f64, phi: f64| {
        ControllerSpec::from(flexarm_control::variable_structure::VariableStructureConfig {
            c: vec![c; 3],
            rho: vec![1.0; 3],
            eta: vec![eta; 3],
            phi,
            tracking: false,
            rates,
        })
        .with_precision(n3())
    };
    assert_eq!(field(&vsc(0.0, 1.0, 0.0)), "controller.c");
    assert_eq!(field(&vsc(10.0, -1.0, 0.0)), "controller.eta");
    assert_eq!(field(&vsc(10.0, 1.0, -0.1)), "controller.phi");
    // Nonlinear decoupled.
    let nd = |a0: f64, a1: f64, l: f64| {
        ControllerSpec::from(flexarm_control::nonlinear_decoupled::NonlinearDecoupledConfig {
            alpha0: vec![a0; 3],
            alpha1: vec![a1; 3],
            lambda: vec![l; 3],
            input: Default::default(),
            rates,
        })
        .with_precision(n3())
    };
    assert_eq!(field(&nd(0.0, 1.0, 1.0)), "controller.alpha0");
    assert_eq!(field(&nd(1.0, -1.0, 1.0)), "controller.alpha1");
    assert_eq!(field(&nd(1.0, 1.0, 0.0)), "controller.lambda");
    // Computed torque, N-E form.
    let ne = ControllerSpec::from(flexarm_control::computed_torque::ComputedTorqueNeConfig { s: 5.0, rates })
        .with_precision(n3());
    assert_eq!(field(&ne), "controller.s");
}

#[test]
fn sampling_rule_refuses_a_long_period() {
    let (sc, model) = load("puma560_3j_pd_servo");
    let mut s = sc.controller.clone();
    if let flexarm_control::spec::LawConfig::PdServo(flexarm_control::pd_servo::PdServoConfig {
        sampling_rule, ..
    }) = &mut s.law
    {
        *sampling_rule = true;
    }
    // (5.3-70) at omega_n = omega_r/2 of joint 1 (about 39 rad/s): 1/(20 f_o) = 8 ms.
    assert!(s.build(&model, sc.T, &sc.seed(&model)).is_ok());
    assert_eq!(refused_field(&s, &model, 0.028, &sc.seed(&model)), "T");
}

/// A voltage servo without dc motors, or with torque limits, is refused naming the field; a
/// non-monotonic voltage table is refused; a measurement without rates or a reference of the wrong
/// size makes a degraded step, never a panic.
#[test]
fn fu_laws_refuse_bad_runs() {
    let (sc, model) = load("puma560_3j_pd_servo");
    let mut no_motors = sc.clone();
    no_motors.actuator = sim::Actuator::Ideal;
    match sim::run_scenario(&model, &no_motors) {
        Err(sim::SimError::BadField { field, reason }) => {
            assert_eq!(field, "actuator");
            assert!(reason.contains("DcMotors"), "{reason}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let mut limited = sc.clone();
    limited.torque_limits = vec![10.0; 3];
    assert!(
        matches!(sim::run_scenario(&model, &limited), Err(sim::SimError::BadField { field, .. }) if field == "torque_limits")
    );
    let mut table = sc.clone();
    if let sim::Actuator::DcMotors(m) = &mut table.actuator {
        m[1].curve = VoltageCurve::Table { points: vec![(1.0, 1.0), (3.0, 2.5), (2.0, 3.0)] };
    }
    assert!(matches!(table.validate(&model), Err(sim::SimError::BadField { .. })));
    // Sizes at the step.
    for name in ["puma560_3j_pd_servo", "puma560_3j_computed_torque_ne", "puma560_3j_variable_structure"] {
        let (sc, model) = load(name);
        let mut c = sc.controller.build(&model, sc.T, &sc.seed(&model)).unwrap();
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        let pd = DVector::zeros(dim);
        let mut j = JointDesired::zeros(n);
        j.now.copy_from_slice(&sc.seed(&model));
        let mut y = Measurement::zeros(n, m, dim);
        y.q.copy_from_slice(&sc.seed(&model));
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let _ = c.step(0, &y, &d);
        assert!(!c.report().degraded, "{name}: a good step");
        y.qdot = DVector::zeros(0);
        let tau = c.step(1, &y, &d).clone_owned();
        assert!(c.report().degraded && tau.iter().all(|v| v.is_finite()), "{name}: missing rates flagged");
        y.qdot = DVector::zeros(n);
        let short = JointDesired::zeros(n - 1);
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&short) };
        let _ = c.step(2, &y, &d);
        assert!(c.report().degraded, "{name}: a wrong-sized reference flagged");
        y.q = DVector::zeros(n + 1);
        let d = Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        let _ = c.step(3, &y, &d);
        assert!(c.report().degraded, "{name}: a wrong-sized measurement flagged");
    }
}
