//! The loop of any controller at a point of its run, linearised: the plant exactly
//! (`flexarm_dynamics::linear`, dual numbers), the controller from its own step, and the margins
//! of the loop broken at each plant input (`flexarm_timescale::lti`).
//!
//! **The controller's linear form** is read from the law itself, not from a formula: the law is
//! reset and replayed on the (ideal) measurements of the run's states up to sample `k`, with the
//! run's reference, so that its internal state at `k` is the run's; its adaptation is then
//! frozen ([`flexarm_control::Law::freeze_adaptation`]: an adaptive law keeps its current
//! estimate, certainty equivalence), the measurement and the reference are held at `k`, and the
//! measurement of one channel is moved by `+-eps` for one step; the difference of the torques
//! over the next `HORIZON` steps, over `2 eps`, is that channel's impulse response. A law that is
//! linear over a finite past (the composite law: `tau_k = L1 X_k + L2 X_(k-1)`; a PD servo:
//! `tau_k = D_0 y_k`) is then a finite impulse response `tau_k = sum_j D_j y_(k-j)`, realised as a
//! discrete state space whose state is the past measurements. A law whose response has not died
//! out within `HORIZON` steps (a law with an integrator) is marked `truncated` and realised from
//! its Markov parameters by Ho-Kalman's method ([`ho_kalman`]), or refused when no realisation of
//! order `<= HORIZON / 2` reproduces them.
//! At the first samples (`k < WARM_UP`) the law has no past to replay: it is stepped `WARM_UP`
//! times on the state at `k` first, as if the arm had rested there.
//!
//! The measurement is ideal (no noise, no tachometer dynamics) and the torque limits are left
//! out: this is the small-signal loop about the run's state at `k`.

use flexarm_control::{Desired, JointDesired, Measurement};
use flexarm_dynamics::linear::{NamedLinearisation, linearise_named};
use flexarm_model::Model;
use flexarm_sim::{Actuator, Case, DcMotor, Trace, VoltageCurve, reduced::DeltaMap};
use flexarm_timescale::lti::{self, Loop, Margins, StateSpace};
use nalgebra::{DMatrix, DVector};

/// Steps of the impulse response read after the probe.
pub const HORIZON: usize = 48;
/// Steps at rest before the probe when the sample has less past than this.
pub const WARM_UP: usize = 4;
/// The probe's size on a channel of magnitude `|y|`: `EPS (1 + |y|)`.
pub const EPS: f64 = 1e-6;

/// A controller's finite-impulse-response linear form `tau_k = sum_j D_j y_(k-j)` about a point.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerForm {
    /// The measurement channels, in the order of `y`: `q.<joint>`, `delta.<joint>`, `p.<x|y|..>`,
    /// `qdot.<joint>`.
    pub channels: Vec<String>,
    /// `D_0 .. D_d` (`n x channels` each), trailing taps below `1e-9` of the largest dropped.
    pub taps: Vec<DMatrix<f64>>,
    /// The last tap read (`D_HORIZON`) over the largest, in norm: `0` for a law of finite memory.
    pub tail: f64,
    /// Whether the response was still alive at the horizon (`tail > 1e-6`).
    pub truncated: bool,
    /// The largest difference between the replayed law's torques before `k` and the run's
    /// (N m): zero up to rounding for a run with ideal sensors and no torque limits; the run's
    /// noise and limits are not replayed.
    pub replay_residual: f64,
}

impl ControllerForm {
    /// The discrete realisation (period `T`). A finite response: state `[y_(k-1); ..; y_(k-d)]`
    /// restricted to the channels that a delayed tap reads (a channel read only at the current
    /// sample adds no state). A response that has not died out ([`ControllerForm::truncated`]: a
    /// law with an integrator, or one still adapting): the Ho-Kalman realisation of its Markov
    /// parameters `D_1 ..` ([`ho_kalman`]), accepted when it reproduces every tap read to `1e-5`
    /// of the largest; refused otherwise.
    pub fn state_space(&self, T: f64) -> Result<StateSpace, String> {
        if self.truncated {
            let (ss, err) = ho_kalman(&self.taps, T);
            if err > 1e-5 {
                return Err(format!(
                    "the controller's response has not died out after {HORIZON} steps and no realisation of order <= {} reproduces it (relative error {err:.1e}): a law still adapting, or not linear about this point",
                    HORIZON / 2
                ));
            }
            return Ok(ss);
        }
        let (n, ny) = (self.taps[0].nrows(), self.taps[0].ncols());
        let d = self.taps.len() - 1;
        let big = self.taps.iter().map(|t| t.norm()).fold(0.0f64, f64::max);
        let kept: Vec<usize> =
            (0..ny).filter(|&c| self.taps[1..].iter().any(|t| t.column(c).amax() > 1e-9 * big)).collect();
        let nk = kept.len();
        let nc = d * nk;
        let mut A = DMatrix::zeros(nc, nc);
        let mut B = DMatrix::zeros(nc, ny);
        let mut C = DMatrix::zeros(n, nc);
        for j in 0..d {
            if j > 0 {
                A.view_mut((j * nk, (j - 1) * nk), (nk, nk)).fill_with_identity();
            }
            for (r, &c) in kept.iter().enumerate() {
                if j == 0 {
                    B[(r, c)] = 1.0;
                }
                C.set_column(j * nk + r, &self.taps[j + 1].column(c));
            }
        }
        Ok(StateSpace { A, B, C, D: self.taps[0].clone(), T: Some(T) })
    }
}

/// The Ho-Kalman (eigensystem) realisation of an impulse response `D_0, D_1, ..` (Markov
/// parameters, `n x ny` each): the block Hankel matrices `H = [D_(i+j+1)]` and
/// `H' = [D_(i+j+2)]` (`r x r` blocks, `r = (len - 1) / 2`), `H = U S V^T` cut at the singular
/// values above `1e-9` of the largest (order `q`), `A = S^-1/2 U^T H' V S^-1/2`, `B` the first
/// `ny` columns of `S^1/2 V^T`, `C` the first `n` rows of `U S^1/2`, `D = D_0`. Returns the
/// system and its largest error on the taps `D_1 ..` relative to the largest tap.
pub fn ho_kalman(taps: &[DMatrix<f64>], T: f64) -> (StateSpace, f64) {
    let (n, ny) = (taps[0].nrows(), taps[0].ncols());
    let r = (taps.len() - 1) / 2;
    let H = DMatrix::from_fn(r * n, r * ny, |i, j| taps[i / n + j / ny + 1][(i % n, j % ny)]);
    let H1 = DMatrix::from_fn(r * n, r * ny, |i, j| taps.get(i / n + j / ny + 2).map_or(0.0, |t| t[(i % n, j % ny)]));
    let svd = H.clone().svd(true, true);
    let (U, Vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let top = svd.singular_values.max();
    let q = svd.singular_values.iter().filter(|v| **v > 1e-9 * top).count().max(1);
    let sq: Vec<f64> = (0..q).map(|i| svd.singular_values[i].sqrt()).collect();
    let Uq = DMatrix::from_fn(U.nrows(), q, |i, j| U[(i, j)]);
    let Vq = DMatrix::from_fn(Vt.ncols(), q, |i, j| Vt[(j, i)]);
    let inv = DMatrix::from_diagonal(&DVector::from_iterator(q, sq.iter().map(|v| 1.0 / v)));
    let half = DMatrix::from_diagonal(&DVector::from_column_slice(&sq));
    let A = &inv * Uq.transpose() * &H1 * &Vq * &inv;
    let ctrb = &half * Vq.transpose();
    let obsv = &Uq * &half;
    let B = ctrb.columns(0, ny).into_owned();
    let C = obsv.rows(0, n).into_owned();
    let big = taps.iter().map(|t| t.amax()).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
    let mut err: f64 = 0.0;
    let mut Ak = DMatrix::<f64>::identity(q, q);
    for t in &taps[1..] {
        let h = &C * &Ak * &B;
        err = err.max((h - t).amax() / big);
        Ak = &Ak * &A;
    }
    (StateSpace { A, B, C, D: taps[0].clone(), T: Some(T) }, err)
}

/// The measurement the controller takes of the plant at `x` (the design model's deflections
/// through `map`), ideal.
pub fn measure(plant: &Model, map: &DeltaMap, x: &DVector<f64>, v: &DVector<f64>) -> Measurement<f64> {
    let n = plant.n();
    let mut data = flexarm_dynamics::Data::<f64>::new(plant);
    let p = flexarm_dynamics::end_point(plant, &mut data, x).clone_owned();
    let mut y = Measurement::zeros(n, map.groups.len(), p.len());
    y.q.copy_from(&x.rows(0, n));
    map.reduce(&x.as_slice()[n..plant.nv()], y.delta.as_mut_slice());
    y.p.copy_from(&p);
    y.qdot.copy_from(&v.rows(0, n));
    y
}

fn channels(design: &Model) -> Vec<String> {
    let names = design.coordinate_names();
    let n = design.n();
    let mut c: Vec<String> = names[..n].iter().map(|j| format!("q.{j}")).collect();
    c.extend(names[n..].iter().map(|j| format!("delta.{j}")));
    c.extend(design.task_space().labels().iter().map(|l| format!("p.{l}")));
    c.extend(names[..n].iter().map(|j| format!("qdot.{j}")));
    c
}

fn get(y: &Measurement<f64>, i: usize) -> f64 {
    let (n, m, d) = (y.q.len(), y.delta.len(), y.p.len());
    if i < n {
        y.q[i]
    } else if i < n + m {
        y.delta[i - n]
    } else if i < n + m + d {
        y.p[i - n - m]
    } else {
        y.qdot[i - n - m - d]
    }
}

fn set(y: &mut Measurement<f64>, i: usize, v: f64) {
    let (n, m, d) = (y.q.len(), y.delta.len(), y.p.len());
    if i < n {
        y.q[i] = v
    } else if i < n + m {
        y.delta[i - n] = v
    } else if i < n + m + d {
        y.p[i - n - m] = v
    } else {
        y.qdot[i - n - m - d] = v
    }
}

/// The linear form of `case`'s controller at sample `k` of its run `trace` (see the module docs):
/// the law replayed on the run's states up to `k`, its adaptation frozen there, then probed.
/// Refused for a law that commands voltages or reads the wrist sensor, for a scenario whose
/// sensors are slower than the loop or late (the linear loop assumes each sample measured at once),
/// and for one with an observer (its filter is not linearised).
pub fn controller_form(case: &mut Case, trace: &Trace, k: usize) -> Result<ControllerForm, String> {
    if k >= trace.len() {
        return Err(format!("sample {k} is past the run's end ({} samples)", trace.len()));
    }
    if case.scenario().observer.is_some() {
        return Err(
            "the scenario's observer sits between the sensors and the law: its estimator's dynamics are not in the linear loop (not linearised)".into(),
        );
    }
    let sensors = &case.scenario().sensors;
    for (name, ch) in [("q", &sensors.q), ("delta", &sensors.delta), ("p", &sensors.p), ("qdot", &sensors.qdot)] {
        if !ch.is_immediate() {
            return Err(format!(
                "sensors.{name} samples every {} periods, {} late: the linear loop assumes immediate sensors (their hold and delay are not modelled)",
                ch.every, ch.latency
            ));
        }
    }
    let reference = case.reference().map_err(|e| e.to_string())?;
    let plant = case.plant_model().map_err(|e| e.to_string())?;
    let map =
        DeltaMap::for_scenario(case.model(), case.plant(), &case.scenario().sensors).map_err(|e| e.to_string())?;
    let design = case.model().clone();
    let n = design.n();
    let nv = plant.nv();
    let ys: Vec<Measurement<f64>> = (0..=k)
        .map(|s| {
            let x = DVector::from_column_slice(&trace.x[s * nv..(s + 1) * nv]);
            let v = DVector::from_column_slice(&trace.v[s * nv..(s + 1) * nv]);
            measure(&plant, &map, &x, &v)
        })
        .collect();
    let last = reference.samples().saturating_sub(1);
    let desired_at = |s: usize| {
        let s = s.min(last);
        let mut joint = JointDesired::zeros(n);
        let has = reference.joint_at(s, &mut joint);
        (
            DVector::from_column_slice(reference.pd(s as isize - 1)),
            DVector::from_column_slice(reference.pd(s as isize)),
            DVector::from_column_slice(reference.pd(s as isize + 1)),
            has.then_some(joint),
        )
    };
    let replay: Vec<_> = (0..=k).map(desired_at).collect();
    let ctrl = case.controller_mut();
    // A law that commands voltages runs only with the scenario's dc motors (the simulator refuses
    // it otherwise): its loop goes through them ([`loop_at`]).
    if ctrl.needs_force_sensor() || ctrl.needs_environment() {
        return Err(format!(
            "{} reads the wrist force sensor; its loop through the contact is not linearised",
            ctrl.name()
        ));
    }
    let y0 = &ys[k];
    let ny = y0.q.len() + y0.delta.len() + y0.p.len() + y0.qdot.len();
    let mut replay_residual: f64 = 0.0;
    // Before the law has a past (k < WARM_UP), it rests at the state of k for WARM_UP steps.
    let rest = k < WARM_UP;
    let probe_at = if rest { WARM_UP } else { k };
    let mut response = |c: usize, h: f64, check: bool| -> Vec<DVector<f64>> {
        ctrl.reset();
        let (pp, p0, pn, j) = &replay[k];
        let d = Desired { next: pn, now: p0, prev: pp, joint: j.as_ref() };
        if rest {
            for s in 0..WARM_UP {
                ctrl.step(s, y0, &d);
            }
        } else {
            for (s, (pp, p0, pn, j)) in replay.iter().enumerate().take(k) {
                let d = Desired { next: pn, now: p0, prev: pp, joint: j.as_ref() };
                let tau = ctrl.step(s, &ys[s], &d);
                if check {
                    for i in 0..n {
                        replay_residual = replay_residual.max((tau[i] - trace.tau[s * n + i]).abs());
                    }
                }
            }
        }
        ctrl.freeze_adaptation(true);
        let mut y = y0.clone();
        let mut out = Vec::with_capacity(HORIZON + 1);
        for s in probe_at..=probe_at + HORIZON {
            set(&mut y, c, get(y0, c) + if s == probe_at { h } else { 0.0 });
            out.push(ctrl.step(s, &y, &d).clone_owned());
        }
        out
    };
    let mut taps = vec![DMatrix::<f64>::zeros(n, ny); HORIZON + 1];
    for c in 0..ny {
        let h = EPS * (1.0 + get(y0, c).abs());
        let (up, down) = (response(c, h, c == 0), response(c, -h, false));
        for j in 0..=HORIZON {
            let col = (&up[j] - &down[j]) / (2.0 * h);
            taps[j].set_column(c, &col);
        }
    }
    ctrl.reset();
    if taps.iter().any(|t| t.iter().any(|v| !v.is_finite())) {
        return Err("the controller's step gave non-finite torques about this point".into());
    }
    let big = taps.iter().map(|t| t.norm()).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
    let tail = taps[HORIZON].norm() / big;
    let last = taps.iter().rposition(|t| t.norm() > 1e-9 * big).unwrap_or(0);
    taps.truncate(last + 1);
    Ok(ControllerForm { channels: channels(&design), taps, tail, truncated: tail > 1e-6, replay_residual })
}

/// The plant's measurement matrix: `y = C_y s` for the channels of [`ControllerForm`], on the
/// plant's state `s = [x; x_dot]` (the design's deflections as combinations of the plant's, `map`).
pub fn measurement_matrix(plant: &Model, map: &DeltaMap, C_p: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, nv) = (plant.n(), plant.nv());
    let (mc, dim) = (map.groups.len(), C_p.nrows());
    let ny = 2 * n + mc + dim;
    let mut C = DMatrix::zeros(ny, 2 * nv);
    for i in 0..n {
        C[(i, i)] = 1.0;
        C[(n + mc + dim + i, nv + i)] = 1.0;
    }
    for (j, (g, w)) in map.groups.iter().zip(&map.weights).enumerate() {
        for (&i, &w) in g.iter().zip(w) {
            C[(n + j, n + i)] += w;
        }
    }
    C.view_mut((n + mc, 0), (dim, 2 * nv)).copy_from(C_p);
    C
}

/// The plant with the scenario's dc-motor stage (Fu eqs. 5.3-14 to 5.3-16) in front: inputs the
/// armature voltages `v_<joint>` (held over `T`), the torque `K_a i / n`; a motor with `L_a > 0`
/// adds its current `i_<joint>` as a state, `L_a di/dt = v - R_a i - K_b q_dot / n`; with `L_a = 0`
/// the current is `(v - K_b q_dot / n) / R_a`. The drive's curve must be linear: its slope is 1,
/// or 0 where the voltage `volts` at the point sits at the supply limit.
pub fn motor_stage(lin: NamedLinearisation, motors: &[DcMotor], volts: &[f64]) -> Result<NamedLinearisation, String> {
    let ns = lin.A.nrows();
    let nv = ns / 2;
    let n = motors.len();
    let lag: Vec<usize> = (0..n).filter(|&j| motors[j].L_a > 0.0).collect();
    let nz = ns + lag.len();
    let mut A = DMatrix::zeros(nz, nz);
    A.view_mut((0, 0), (ns, ns)).copy_from(&lin.A);
    let mut B = DMatrix::zeros(nz, n);
    for (j, mo) in motors.iter().enumerate() {
        if !matches!(mo.curve, VoltageCurve::Linear) {
            return Err(format!("motor {}: the drive's curve {:?} is not linearised (only Linear)", j + 1, mo.curve));
        }
        let g = if volts[j].abs() >= mo.V_max * (1.0 - 1e-12) { 0.0 } else { 1.0 };
        let bj = lin.B.column(j).into_owned();
        let (ka_n, kb_n) = (mo.K_a / mo.n, mo.K_b / mo.n);
        match lag.iter().position(|&l| l == j) {
            Some(z) => {
                let r = ns + z;
                A.view_mut((0, r), (ns, 1)).copy_from(&(&bj * ka_n));
                A[(r, r)] = -mo.R_a / mo.L_a;
                A[(r, nv + j)] = -kb_n / mo.L_a;
                B[(r, j)] = g / mo.L_a;
            }
            None => {
                // tau_j = K_a / n (g v - K_b q_dot / n) / R_a.
                let mut col = A.view((0, nv + j), (ns, 1)).into_owned();
                col -= &bj * (ka_n * kb_n / mo.R_a);
                A.view_mut((0, nv + j), (ns, 1)).copy_from(&col);
                B.view_mut((0, j), (ns, 1)).copy_from(&(&bj * (ka_n * g / mo.R_a)));
            }
        }
    }
    let mut C = DMatrix::zeros(lin.C.nrows(), nz);
    C.view_mut((0, 0), (lin.C.nrows(), ns)).copy_from(&lin.C);
    let joints: Vec<String> = lin.inputs.iter().map(|i| i.trim_start_matches("tau_").to_string()).collect();
    let mut states = lin.states.clone();
    states.extend(lag.iter().map(|&j| format!("i_{}", joints[j])));
    Ok(NamedLinearisation {
        states,
        inputs: joints.iter().map(|j| format!("v_{j}")).collect(),
        outputs: lin.outputs,
        A,
        B,
        D: lin.D,
        C,
    })
}

/// A torque law's form through the drive (`DcMotor::voltage` with a linear curve): the voltage
/// `R_a n / K_a tau + K_b / n q_dot` at the measured rate, so that the controller maps the
/// measurement to voltages.
pub fn through_drive(mut form: ControllerForm, motors: &[DcMotor]) -> ControllerForm {
    let n = motors.len();
    let ny = form.taps[0].ncols();
    for (j, t) in form.taps.iter_mut().enumerate() {
        for (i, mo) in motors.iter().enumerate() {
            let s = mo.R_a * mo.n / mo.K_a;
            for c in 0..ny {
                t[(i, c)] *= s;
            }
            if j == 0 {
                // The rate channels are the last n of the measurement.
                t[(i, ny - n + i)] += mo.K_b / mo.n;
            }
        }
    }
    form
}

fn motors_of(case: &Case) -> Vec<DcMotor> {
    match &case.scenario().actuator {
        Actuator::DcMotors(m) => m.clone(),
        Actuator::Ideal => Vec::new(),
    }
}

/// The joint torque acting at sample `k` of the run: the command, or with dc motors that of the
/// armature currents (`K_a i / n`).
fn acting_torque(case: &Case, trace: &Trace, k: usize) -> DVector<f64> {
    let n = trace.n;
    let motors = motors_of(case);
    if motors.is_empty() {
        return DVector::from_column_slice(&trace.tau[k * n..(k + 1) * n]);
    }
    let nv = trace.n + trace.m;
    DVector::from_fn(n, |j, _| {
        let mo = &motors[j];
        let i = if mo.L_a > 0.0 {
            trace.current[k * n + j]
        } else {
            mo.static_current(trace.volts[k * n + j], trace.v[k * nv + j])
        };
        mo.joint_torque(i)
    })
}

/// The plant a case runs on, linearised at sample `k` of its run with the outputs named in
/// `outputs` (see `flexarm_dynamics::linear::UnknownOutput`), with the scenario's dc-motor stage
/// when it has one ([`motor_stage`]); and the point: coordinates, rates, acting torque.
pub fn plant_at(
    case: &Case,
    trace: &Trace,
    k: usize,
    outputs: &[&str],
) -> Result<(NamedLinearisation, DVector<f64>, DVector<f64>, DVector<f64>), String> {
    if k >= trace.len() {
        return Err(format!("sample {k} is past the run's end ({} samples)", trace.len()));
    }
    let plant = case.plant_model().map_err(|e| e.to_string())?;
    let (n, nv) = (plant.n(), plant.nv());
    let x = DVector::from_column_slice(&trace.x[k * nv..(k + 1) * nv]);
    let v = DVector::from_column_slice(&trace.v[k * nv..(k + 1) * nv]);
    let tau = acting_torque(case, trace, k);
    let mut lin = linearise_named(&plant, &x, &v, &tau, outputs).map_err(|e| format!("outputs: {e}"))?;
    let motors = motors_of(case);
    if !motors.is_empty() {
        lin = motor_stage(lin, &motors, &trace.volts[k * n..(k + 1) * n])?;
    }
    Ok((lin, x, v, tau))
}

/// The linearised loop of a case at one sample of its run.
#[derive(Clone, Debug)]
pub struct LoopAnalysis {
    /// The sample and its time (s).
    pub k: usize,
    /// Time (s).
    pub t: f64,
    /// The plant linearised at the run's state at `k` (continuous; outputs: the measurement).
    pub plant: NamedLinearisation,
    /// The operating point: the plant's coordinates, rates and torque at `k`.
    pub point: (DVector<f64>, DVector<f64>, DVector<f64>),
    /// The controller's linear form there.
    pub form: ControllerForm,
    /// The sampled-data loop (plant held over `T`).
    pub lp: Loop,
    /// The closed loop's poles (`z`), by modulus.
    pub poles: Vec<(f64, f64)>,
    /// Their largest modulus.
    pub spectral_radius: f64,
    /// Loop-at-a-time margins at each plant input (`tau_<joint>`).
    pub margins: Vec<(String, Margins)>,
    /// `max_w sigma_max((I + L)^-1)`, the loop broken at all inputs at once, and where (rad/s).
    pub input_sensitivity_peak: (f64, f64),
}

/// The frequency grid of a discrete loop of period `T`: 400 points from `1e-3 pi / T` to just
/// below the Nyquist frequency.
pub fn grid(T: f64) -> Vec<f64> {
    let ny = std::f64::consts::PI / T;
    lti::log_grid(1e-3 * ny, 0.999 * ny, 400)
}

/// [`LoopAnalysis`] of `case` at sample `k` of its run `trace` (the plant's state, rates and
/// torque there).  With the scenario's dc motors the plant input is the armature voltage
/// ([`motor_stage`]); a torque law's command goes through the drive ([`through_drive`]).
pub fn loop_at(case: &mut Case, trace: &Trace, k: usize) -> Result<LoopAnalysis, String> {
    if k >= trace.len() {
        return Err(format!("sample {k} is past the run's end ({} samples)", trace.len()));
    }
    let plant = case.plant_model().map_err(|e| e.to_string())?;
    let map =
        DeltaMap::for_scenario(case.model(), case.plant(), &case.scenario().sensors).map_err(|e| e.to_string())?;
    let nv = plant.nv();
    let n = plant.n();
    let x = DVector::from_column_slice(&trace.x[k * nv..(k + 1) * nv]);
    let v = DVector::from_column_slice(&trace.v[k * nv..(k + 1) * nv]);
    let motors = motors_of(case);
    let voltage_law = case.controller().command() == flexarm_control::Command::Voltage;
    let tau = acting_torque(case, trace, k);
    let mut form = controller_form(case, trace, k)?;
    let lin = linearise_named(&plant, &x, &v, &tau, &["end_point"]).map_err(|e| e.to_string())?;
    let T = case.scenario().T;
    let Cy = measurement_matrix(&plant, &map, &lin.C);
    let mut named =
        NamedLinearisation { outputs: form.channels.clone(), D: DMatrix::zeros(Cy.nrows(), n), C: Cy, ..lin };
    if !motors.is_empty() {
        named = motor_stage(named, &motors, &trace.volts[k * n..(k + 1) * n])?;
        if !voltage_law {
            form = through_drive(form, &motors);
        }
    }
    let cont = StateSpace::new(named.A.clone(), named.B.clone(), named.C.clone(), named.D.clone(), None)
        .map_err(|e| e.to_string())?;
    let g = lti::discretise(&cont, T).map_err(|e| e.to_string())?;
    let lp = Loop::new(g, form.state_space(T)?).map_err(|e| e.to_string())?;
    let poles = lp.poles();
    let spectral_radius = poles.iter().map(|p| p.0.hypot(p.1)).fold(0.0, f64::max);
    let w = grid(T);
    let margins = (0..n).map(|i| (named.inputs[i].clone(), lti::margins(&lp.at_input(i), &w))).collect();
    let input_sensitivity_peak =
        w.iter().map(|&x| (lp.input_sensitivity(x), x)).fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    Ok(LoopAnalysis {
        k,
        t: k as f64 * T,
        plant: named,
        point: (x, v, tau),
        form,
        lp,
        poles,
        spectral_radius,
        margins,
        input_sensitivity_peak,
    })
}

/// `[re, im]` pairs as JSON.
fn pairs(v: &[(f64, f64)]) -> serde_json::Value {
    serde_json::Value::Array(v.iter().map(|p| serde_json::json!([p.0, p.1])).collect())
}

fn rows(M: &DMatrix<f64>) -> serde_json::Value {
    serde_json::Value::Array((0..M.nrows()).map(|i| serde_json::json!(M.row(i).iter().collect::<Vec<_>>())).collect())
}

/// The continuous model of `lin` as the `ss.json` document of `flexarm linearize`: `states`,
/// `inputs`, `outputs`, `A`, `B`, `C`, `D` (row-major nested lists), the operating point, `poles`
/// and (square systems) `zeros`, `[re, im]` in rad/s.
pub fn state_space_json(
    lin: &NamedLinearisation,
    x: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> serde_json::Value {
    let sys = continuous(lin);
    let zeros = match sys.zeros() {
        Ok(z) => pairs(&z),
        Err(_) => serde_json::Value::Null,
    };
    serde_json::json!({
        "states": lin.states, "inputs": lin.inputs, "outputs": lin.outputs,
        "A": rows(&lin.A), "B": rows(&lin.B), "C": rows(&lin.C), "D": rows(&lin.D),
        "operating_point": {"x": x.as_slice(), "x_dot": v.as_slice(), "tau": tau.as_slice()},
        "poles": pairs(&sys.poles()), "zeros": zeros,
        "units": "poles and zeros in rad/s; states rad and rad/s (m, m/s for prismatic joints); inputs N m (N)",
    })
}

/// The continuous [`StateSpace`] of a named linearisation.
pub fn continuous(lin: &NamedLinearisation) -> StateSpace {
    StateSpace { A: lin.A.clone(), B: lin.B.clone(), C: lin.C.clone(), D: lin.D.clone(), T: None }
}

/// A frequency grid (rad/s) for a continuous model: two decades below its smallest non-zero pole
/// to one above its largest, 500 points.
pub fn grid_for(sys: &StateSpace) -> Vec<f64> {
    let mags: Vec<f64> = sys.poles().iter().map(|p| p.0.hypot(p.1)).filter(|m| *m > 1e-6).collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = mags.iter().copied().fold(0.0, f64::max);
    if lo.is_finite() { lti::log_grid(lo / 100.0, hi * 10.0, 500) } else { lti::log_grid(0.01, 1000.0, 500) }
}

const COLORS: [&str; 6] = ["#1f4e9c", "#b22222", "#2e8b57", "#8b4513", "#6a0dad", "#444444"];

/// The responses of every input-output pair of `sys` (the first six) over `w`, labelled
/// `input -> output`: the curves of [`bode_figure`].
pub fn pair_responses(
    sys: &StateSpace,
    inputs: &[String],
    outputs: &[String],
    w: &[f64],
) -> Vec<(String, Vec<lti::C64>)> {
    let resp: Vec<DMatrix<lti::C64>> = w.iter().map(|&x| sys.response(x)).collect();
    let mut out = Vec::new();
    for o in 0..sys.ny() {
        for i in 0..sys.nu() {
            if out.len() < COLORS.len() {
                out.push((format!("{} -> {}", inputs[i], outputs[o]), resp.iter().map(|r| r[(o, i)]).collect()));
            }
        }
    }
    out
}

/// A Bode figure (magnitude in dB, phase in degrees unwrapped, against `log10` of the frequency
/// in Hz) of up to six labelled responses over `w` (rad/s).
pub fn bode_figure(title: &str, curves: &[(String, Vec<lti::C64>)], w: &[f64]) -> String {
    use crate::plot::{Panel, Style, svg};
    let f: Vec<f64> = w.iter().map(|w| (w / (2.0 * std::f64::consts::PI)).log10()).collect();
    let mut mag = Panel::new("(a) magnitude", "log10 frequency (Hz)", "dB");
    let mut ph = Panel::new("(b) phase", "log10 frequency (Hz)", "deg");
    for (c, (label, r)) in curves.iter().take(COLORS.len()).enumerate() {
        let m: Vec<f64> = r.iter().map(|v| 20.0 * v.norm().log10()).collect();
        let mut p: Vec<f64> = Vec::with_capacity(r.len());
        for v in r {
            let a = v.arg().to_degrees();
            let a = match p.last() {
                Some(prev) => a + 360.0 * ((prev - a) / 360.0).round(),
                None => a,
            };
            p.push(a);
        }
        mag = mag.line(label, &f, &m, Style::Solid, COLORS[c]);
        ph = ph.line(label, &f, &p, Style::Solid, COLORS[c]);
    }
    svg(title, &[mag, ph], 760.0, 320.0)
}

/// A pole-zero map: poles red, zeros blue; in the `z` plane with the unit circle for a discrete
/// system (`discrete`), in the `s` plane (rad/s) otherwise.
pub fn pole_zero_figure(title: &str, poles: &[(f64, f64)], zeros: &[(f64, f64)], discrete: bool) -> String {
    use crate::plot::{Panel, Style, svg};
    let (xl, yl) = if discrete { ("Re z", "Im z") } else { ("Re s (rad/s)", "Im s (rad/s)") };
    let mut p = Panel::new(if discrete { "closed-loop poles, z plane" } else { "poles and zeros, s plane" }, xl, yl);
    p.equal_aspect = discrete;
    if discrete {
        let th: Vec<f64> = (0..=200).map(|i| i as f64 * std::f64::consts::TAU / 200.0).collect();
        p = p.line(
            "|z| = 1",
            &th.iter().map(|t| t.cos()).collect::<Vec<_>>(),
            &th.iter().map(|t| t.sin()).collect::<Vec<_>>(),
            Style::Dotted,
            "black",
        );
    }
    for (set, color, r) in [(poles, "#b22222", 4.0), (zeros, "#1f4e9c", 3.0)] {
        for &(re, im) in set {
            if re.is_finite() && im.is_finite() {
                p.dots.push((re, im, r, color));
                p.segments.push((re, im, re, im, 0.0, color));
            }
        }
    }
    p = p.line(&format!("poles ({}, red)", poles.len()), &[f64::NAN], &[f64::NAN], Style::Solid, "#b22222");
    if !zeros.is_empty() {
        p = p.line(&format!("zeros ({}, blue)", zeros.len()), &[f64::NAN], &[f64::NAN], Style::Solid, "#1f4e9c");
    }
    svg(title, &[p], 640.0, 520.0)
}

fn hz(w: Option<f64>) -> Option<f64> {
    w.map(|w| w / (2.0 * std::f64::consts::PI))
}

/// The margins of a [`LoopAnalysis`] as JSON (frequencies in Hz, delay margins in s and in
/// samples).
pub fn margins_json(la: &LoopAnalysis) -> serde_json::Value {
    let T = la.lp.plant.T.unwrap_or(f64::NAN);
    let per: Vec<serde_json::Value> = la
        .margins
        .iter()
        .map(|(name, m)| {
            serde_json::json!({
                "input": name,
                "gain_margin_db": m.gain_margin_db, "phase_crossover_hz": hz(m.phase_crossover),
                "phase_margin_deg": m.phase_margin_deg, "gain_crossover_hz": hz(m.gain_crossover),
                "delay_margin_s": m.delay_margin, "delay_margin_samples": m.delay_margin.map(|d| d / T),
                "sensitivity_peak": m.sensitivity_peak, "sensitivity_peak_hz": m.sensitivity_peak_at / (2.0 * std::f64::consts::PI),
                "phase_crossovers": m.phase_crossovers.iter().map(|p| serde_json::json!({"hz": p.0 / (2.0 * std::f64::consts::PI), "gain_margin_db": p.1})).collect::<Vec<_>>(),
                "gain_crossovers": m.gain_crossovers.iter().map(|p| serde_json::json!({"hz": p.0 / (2.0 * std::f64::consts::PI), "phase_margin_deg": p.1})).collect::<Vec<_>>(),
            })
        })
        .collect();
    serde_json::json!({
        "t": la.t, "sample": la.k, "T": T,
        "closed_loop_stable": la.spectral_radius < 1.0, "spectral_radius": la.spectral_radius,
        "closed_loop_poles_z": pairs(&la.poles),
        "controller": {"channels": la.form.channels, "taps": la.form.taps.len(), "truncated": la.form.truncated, "tail": la.form.tail},
        "loop_at_a_time": per,
        "input_sensitivity_peak": la.input_sensitivity_peak.0, "input_sensitivity_peak_hz": la.input_sensitivity_peak.1 / (2.0 * std::f64::consts::PI),
        "convention": "loop broken at one plant input, the others closed; L = -K G; gain margin: nearest phase crossover to 0 dB; phase margin: smallest in magnitude over the gain crossovers; delay margin: PM / w_c; sensitivity |1/(1+L)|",
    })
}

fn cell(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The margins of a [`LoopAnalysis`] as a markdown table.
pub fn margins_markdown(title: &str, la: &LoopAnalysis) -> String {
    let T = la.lp.plant.T.unwrap_or(f64::NAN);
    let mut s = format!(
        "{title}: the loop at t = {:.3} s (sample {}), closed-loop spectral radius {:.4} ({}); controller read from its step: {} taps{}\n\n| input | gain margin (dB) | at (Hz) | phase margin (deg) | at (Hz) | delay margin (ms) | delay margin (samples) | sensitivity peak |\n|---|---|---|---|---|---|---|---|\n",
        la.t,
        la.k,
        la.spectral_radius,
        if la.spectral_radius < 1.0 { "stable" } else { "unstable: margins are of an unstable loop" },
        la.form.taps.len(),
        if la.form.truncated {
            format!(" (the response had not died out: realised with {} states)", la.lp.controller.nx())
        } else {
            String::new()
        }
    );
    for (name, m) in &la.margins {
        s.push_str(&format!(
            "| {name} | {} | {} | {} | {} | {} | {} | {:.3} |\n",
            cell(m.gain_margin_db, 2),
            cell(hz(m.phase_crossover), 3),
            cell(m.phase_margin_deg, 2),
            cell(hz(m.gain_crossover), 3),
            cell(m.delay_margin.map(|d| d * 1e3), 2),
            cell(m.delay_margin.map(|d| d / T), 2),
            m.sensitivity_peak
        ));
    }
    s.push_str(&format!(
        "\nAll inputs broken at once: input sensitivity peak {:.3} at {:.3} Hz.\n",
        la.input_sensitivity_peak.0,
        la.input_sensitivity_peak.1 / (2.0 * std::f64::consts::PI)
    ));
    s
}

fn ss_json(s: &StateSpace) -> serde_json::Value {
    serde_json::json!({"A": rows(&s.A), "B": rows(&s.B), "C": rows(&s.C), "D": rows(&s.D), "T": s.T})
}

/// Everything of a [`LoopAnalysis`] as JSON: [`margins_json`], the continuous plant
/// ([`state_space_json`]) with the measurement channels as outputs (`plant_continuous`) and with
/// the end point alone (`plant_end_point`, square on a non-redundant arm: with its zeros), and the matrices of the discrete
/// plant, the controller and each loop-at-a-time transfer `L_i` (for other tools to check).
pub fn loop_json(la: &LoopAnalysis) -> serde_json::Value {
    let mut doc = margins_json(la);
    doc["plant_continuous"] = state_space_json(&la.plant, &la.point.0, &la.point.1, &la.point.2);
    let p_rows: Vec<usize> = (0..la.plant.outputs.len()).filter(|&i| la.plant.outputs[i].starts_with("p.")).collect();
    let end = NamedLinearisation {
        outputs: p_rows.iter().map(|&i| la.plant.outputs[i].replacen("p.", "end_point.", 1)).collect(),
        C: la.plant.C.select_rows(&p_rows),
        D: la.plant.D.select_rows(&p_rows),
        ..la.plant.clone()
    };
    doc["plant_end_point"] = state_space_json(&end, &la.point.0, &la.point.1, &la.point.2);
    doc["plant_discrete"] = ss_json(&la.lp.plant);
    doc["controller_ss"] = ss_json(&la.lp.controller);
    doc["loop_at_input"] =
        serde_json::Value::Array((0..la.margins.len()).map(|i| ss_json(&la.lp.at_input(i))).collect());
    doc
}
