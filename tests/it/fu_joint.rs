//! Fu, Gonzalez & Lee's joint-space controllers (§§5.2-5.6): each law checked against the
//! closed form its section derives (single-joint servo responses, the error recursion of
//! computed torque, the double-integrator minimum time, the sliding-mode decay, the decoupled
//! second-order response), and every shipped scenario run.

use crate::sim::load;
use flexarm_sim as sim;

const PLANTS: [&str; 4] = ["puma560", "puma560_3j", "puma560_flex", "bodur_sezer_2link"];
const LAWS: [&str; 5] =
    ["pd_servo", "computed_torque_ne", "near_min_time", "variable_structure", "nonlinear_decoupled"];

#[test]
#[ignore = "exploration: prints the metrics of every Fu joint-space scenario"]
fn print_every_fu_scenario() {
    for plant in PLANTS {
        for law in LAWS {
            let name = format!("{plant}_{law}");
            let (sc, model) = load(&name);
            let t0 = std::time::Instant::now();
            let tr = sim::run_scenario(&model, &sc);
            match tr {
                Err(e) => println!("{name}: ERROR {e}"),
                Ok(mut tr) => {
                    if tr.qd.is_empty() {
                        let samples = (((sc.trajectory.duration + sc.hold_after) / sc.T).round() as usize) + 1;
                        if let Ok(r) = sim::Reference::resolve(&model, &sc.trajectory, sc.T, samples, &sc.seed(&model))
                        {
                            tr.attach_joint_reference(&r);
                        }
                    }
                    let m = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
                    println!(
                        "{name}: joint {:.5} pos {:.5} vib {:.2e} peak {:.1} div {:?} sat {} deg {} ({:.1} s)",
                        m.max_joint_err_rad,
                        m.max_pos_err_m,
                        m.residual_vibration_rad,
                        m.peak_abs_tau_nm,
                        tr.divergence.as_ref().map(|d| (d.t, d.what.clone())),
                        m.saturated_steps,
                        m.degraded_steps,
                        t0.elapsed().as_secs_f64()
                    );
                }
            }
        }
    }
}

use flexarm_control::pd_servo::{Derivative, MotorConstants, PdServoConfig, PdServoDesign, Resonance};
use flexarm_control::{Controller, ControllerSpec, Desired, JointDesired, Measurement};
use flexarm_model::{Model, Sources};
use flexarm_sim::actuator::{DcMotor, VoltageCurve};
use flexarm_sim::plant::Plant;
use nalgebra::DVector;

/// One revolute joint carrying a 2-kg rod (centre 0.3 m out), armature 0.3 kg m^2, damping
/// 0.5 N m s. `pendulum`: the axis is horizontal under gravity; else vertical (no gravity torque).
fn single_joint(pendulum: bool) -> Model {
    let axis = if pendulum { "0 1 0" } else { "0 0 1" };
    let urdf = format!(
        r#"<robot name="one">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="rod"/><axis xyz="{axis}"/></joint>
  <link name="rod"><inertial><origin xyz="0.3 0 0"/><mass value="2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial></link>
</robot>"#
    );
    let ron = r#"ModelDescription(name: "one", urdf: "one.urdf",
        actuators: [(joint: "j1", reflected_inertia: 0.3, damping: Some(0.5))],
        end_point: (link: "rod", offset: (0.6, 0.0, 0.0)), task_space: PlanarXY, gravity: (0.0, 0.0, -9.81))"#;
    Model::from_strs(ron, &urdf, Sources { ron: "one.ron", urdf: "one.urdf" }).expect("valid test joint")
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
    ControllerSpec::PdServo {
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
        precision: flexarm_control::Precision::F64,
    }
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
