//! Fu, Gonzalez & Lee's PUMA-style joint servo (§5.2, §§5.3.1-5.3.3, 5.3.5): per joint, the
//! armature voltage `V_a = (K_p e + K_v e_dot) / n` (5.3-27), `e = theta^d - theta`, with the gains
//! designed from the single-joint model (5.3-21)-(5.3-22).
//!
//! Units. Fu's single-joint model is written at the motor shaft: `J_eff = J_m + n^2 J_L`,
//! `f_eff = f_m + n^2 f_L` (5.3-13). flexarm's model carries the joint-side inertia (with the
//! reflected rotor inertia as armature) and damping, so the design uses `J_eff = n^2 D_ii(q_design)`
//! and `f_eff = n^2 b_i`, with `D` the rigid design model's inertia at the scenario's IK seed.
//!
//! Gains: `K_p = omega_n^2 J_eff R_a / K_a` (5.3-36), `K_v` from (5.3-37) at the chosen `zeta >= 1`:
//! `K_v = (2 zeta sqrt(K_a K_p J_eff R_a) - R_a f_eff - K_a K_b) / K_a` (5.3-38 with equality; a
//! negative value is kept: the motor's own damping then exceeds the design's). Resonance:
//! `omega_n <= omega_r / 2` (5.3-39) with `omega_r = sqrt(k_stiff / J_eff)` (5.3-42) or
//! `omega_0 sqrt(J_0 / J_eff)` (5.3-43), i.e. (5.3-44)-(5.3-46) (the `K_c` of (5.3-46) is `K_a`).
//! Both sides of (5.3-42) are taken at the joint, where `k_stiff` is a fictitious joint's `K_s`.
//!
//! Options: gravity feedforward (5.3-63), `tau_comp = c(q)` at the measured `q`, sent as the
//! voltage `n R_a tau_comp / K_a` that makes the motor carry it (Fig. 5.8); the derivative on the
//! error `e_dot = theta_dot^d - theta_dot` (the printed law; it has the zero `-K_p/K_v` of (5.3-29))
//! or on the measurement (`-theta_dot`, no zero); two rates (§5.2: set points every 28 ms,
//! interpolated linearly by the servo, which runs every `T`): causal, so the servo's reference lags
//! the plan by one set-point period.
//!
//! The output is armature voltages ([`Command::Voltage`]): the plant needs dc motors.

use crate::joint_target::{JointTarget, Rates};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Command, Desired, Law, Measurement, StepReport};
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{CoordIdx, CoordKind, Model};
use flexarm_numeric::{Real, lit};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// The motor constants the servo is designed with (Fu 5.3-14 to 5.3-16), per joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConstants {
    /// Torque constant `K_a` (N m/A).
    pub K_a: f64,
    /// Back-emf constant `K_b` (V s/rad).
    pub K_b: f64,
    /// Armature resistance `R_a` (ohm).
    pub R_a: f64,
    /// Gear ratio `n = theta_L / theta_m`, in `(0, 1]`.
    pub n: f64,
}

/// How the structural resonance `omega_r` of each joint is known (5.3-42), (5.3-43).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Resonance {
    /// Not known: no bound on `omega_n` (which must then be given).
    #[default]
    Unknown,
    /// Joint stiffnesses `k_stiff` (N m/rad), joint side: `omega_r = sqrt(k_stiff / D_ii)`.
    Stiffness(Vec<f64>),
    /// Measured `omega_0` (rad/s) at inertia `J_0` (kg m^2, joint side): (5.3-43).
    Measured {
        /// Resonance measured at `J_0`.
        omega_0: Vec<f64>,
        /// The inertia it was measured at.
        J_0: Vec<f64>,
    },
    /// The model's own springs: joint `i`'s `k_stiff` is the `K_s` of the first fictitious joint
    /// outboard of it (before the next actual joint).
    FictitiousJoints,
    /// The arm's lowest flexible mode at the design pose, the joints free (no torque), from the
    /// modal analysis (`flexarm_timescale::modes`), for every joint: `omega_r = omega_1`
    /// (conservative: the seed's per-joint rule (5.3-42) sees one spring at a time).
    LowestMode,
}

/// Where the derivative acts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Derivative {
    /// On the error, `K_v (theta_dot^d - theta_dot)`: (5.3-27) as printed, with the zero of (5.3-29).
    #[default]
    Error,
    /// On the measurement, `-K_v theta_dot`: no zero.
    Measurement,
}

/// Settings of [`PdServo`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdServoConfig {
    /// Design natural frequency `omega_n` per joint (rad/s); empty: `omega_r / 2` (5.3-39).
    #[serde(default)]
    pub omega_n: Vec<f64>,
    /// Damping ratio `zeta >= 1` (5.3-37).
    pub zeta: f64,
    /// Motor constants, one per joint.
    pub motors: Vec<MotorConstants>,
    /// What is known of the resonance.
    #[serde(default)]
    pub resonance: Resonance,
    /// Accept `omega_n > omega_r / 2` (for studies of (5.3-39)).
    #[serde(default)]
    pub allow_resonance: bool,
    /// Gravity feedforward (5.3-63).
    #[serde(default)]
    pub gravity_feedforward: bool,
    /// Where the derivative acts.
    #[serde(default)]
    pub derivative: Derivative,
    /// Set-point period (s), a whole multiple of `T` (Fu §5.2: 0.028 with `T` = 0.000875); `None`:
    /// set points every `T`.
    #[serde(default)]
    pub setpoint_period: Option<f64>,
    /// Refuse a `T` longer than (5.3-70), `1 / (20 f_o)` with `f_o = max omega_n / 2 pi`.
    #[serde(default)]
    pub sampling_rule: bool,
    /// Where `theta_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl PdServoConfig {
    fn design(&self, model: &Model, T: f64, seed: &[f64]) -> Result<PdServoDesign, ControlError> {
        PdServoDesign::new(model, self, T, seed)
            .map_err(|(f, r)| spec::bad(&if f == "T" { f } else { alloc::format!("controller.{f}") }, r))
    }
}

impl ControllerConfig for PdServoConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, command: Command::Voltage, ..Needs::default() }
    }
    fn validate(&self, model: &Model, T: f64, seed: &[f64]) -> Result<(), ControlError> {
        self.design(model, T, seed).map(|_| ())
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        let design = self.design(model, T, seed)?;
        Ok(spec::in_precision!(p, model, |S| PdServo::<S>::new(model, self, design.clone(), T, seed)))
    }
}

/// The servo's per-joint design, in f64: what (5.3-36)-(5.3-46) give.
#[derive(Clone, Debug, PartialEq)]
pub struct PdServoDesign {
    /// `J_eff = n^2 D_ii` at the design pose (motor side).
    pub J_eff: Vec<f64>,
    /// `f_eff = n^2 b_i` (motor side).
    pub f_eff: Vec<f64>,
    /// Structural resonance (rad/s), NaN if unknown.
    pub omega_r: Vec<f64>,
    /// Natural frequency used (rad/s).
    pub omega_n: Vec<f64>,
    /// `K_p` (V/rad).
    pub K_p: Vec<f64>,
    /// `K_v` (V s/rad).
    pub K_v: Vec<f64>,
    /// Servo periods per set point.
    pub ratio: usize,
}

impl PdServoDesign {
    /// The design for `model` at period `T`, the inertia taken at `q_design`. Errors name the
    /// config field (`omega_n`, `zeta`, `motors`, `resonance`, `setpoint_period`, `T`) and say why.
    pub fn new(model: &Model, c: &PdServoConfig, T: f64, q_design: &[f64]) -> Result<PdServoDesign, (String, String)> {
        use alloc::format;
        let n = model.n();
        let bad = |f: &str, r: String| Err((f.into(), r));
        if c.motors.len() != n {
            return bad("motors", format!("needs {n} entries (one per actual joint), has {}", c.motors.len()));
        }
        for (i, mo) in c.motors.iter().enumerate() {
            for (name, v) in [("K_a", mo.K_a), ("R_a", mo.R_a)] {
                if !(v > 0.0 && v.is_finite()) {
                    return bad("motors", format!("motor {i}: {name} = {v} must be positive"));
                }
            }
            if !(mo.K_b >= 0.0 && mo.K_b.is_finite()) {
                return bad("motors", format!("motor {i}: K_b = {} must be finite and >= 0", mo.K_b));
            }
            if !(mo.n > 0.0 && mo.n <= 1.0) {
                return bad("motors", format!("motor {i}: n = {} must be in (0, 1] (theta_L = n theta_m)", mo.n));
            }
        }
        if !(c.zeta >= 1.0 && c.zeta.is_finite()) {
            return bad("zeta", format!("{} must be >= 1: Fu's servo may not be underdamped (5.3-37)", c.zeta));
        }
        // The design inertia: the rigid model at q_design.
        let mut data = Data::<f64>::new(model);
        let mut x = DVector::zeros(model.nv());
        x.rows_mut(0, n).copy_from_slice(q_design);
        let D = dy::inertia(model, &mut data, &x);
        let D_ii: Vec<f64> = (0..n).map(|i| D[(i, i)]).collect();
        let k_stiff: Option<Vec<f64>> = match &c.resonance {
            Resonance::Unknown => None,
            Resonance::Stiffness(k) => {
                if k.len() != n || k.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
                    return bad("resonance", format!("Stiffness needs {n} positive entries, got {k:?}"));
                }
                Some(k.clone())
            }
            Resonance::Measured { omega_0, J_0 } => {
                if omega_0.len() != n || J_0.len() != n {
                    return bad("resonance", format!("Measured needs {n} entries in omega_0 and J_0"));
                }
                if omega_0.iter().chain(J_0).any(|v| !(*v > 0.0 && v.is_finite())) {
                    return bad("resonance", "Measured omega_0 and J_0 must be positive".into());
                }
                // (5.3-43): omega_r^2 J_eff = omega_0^2 J_0 = k_stiff.
                Some((0..n).map(|i| omega_0[i] * omega_0[i] * J_0[i]).collect())
            }
            Resonance::LowestMode => {
                let Some(md) = flexarm_timescale::modes::modes(model, &x, flexarm_timescale::modes::Joints::Free)
                else {
                    return bad(
                        "resonance",
                        "LowestMode needs a model with fictitious joints (no flexible mode)".into(),
                    );
                };
                let w = md.omega[0];
                // k_stiff such that sqrt(k / D_ii) = omega_1 at every joint.
                Some(D_ii.iter().map(|d| w * w * d).collect())
            }
            Resonance::FictitiousJoints => {
                let mut k = alloc::vec![f64::NAN; n];
                let mut last: Option<usize> = None;
                for b in 0..model.bodies().len() {
                    let coord: CoordIdx = model.coords().coord_of(flexarm_model::BodyIdx(b));
                    match model.coords().kind(coord) {
                        CoordKind::Actual => last = Some(coord.0),
                        CoordKind::Fictitious => {
                            if let Some(i) = last
                                && k[i].is_nan()
                            {
                                k[i] = model.stiffness()[coord.0 - n];
                            }
                        }
                    }
                }
                if let Some(i) = k.iter().position(|v| v.is_nan()) {
                    return bad(
                        "resonance",
                        format!("FictitiousJoints: actual joint {i} has no fictitious joint outboard of it"),
                    );
                }
                Some(k)
            }
        };
        let omega_r: Vec<f64> = match &k_stiff {
            Some(k) => (0..n).map(|i| (k[i] / D_ii[i]).sqrt()).collect(),
            None => alloc::vec![f64::NAN; n],
        };
        let omega_n: Vec<f64> = if c.omega_n.is_empty() {
            if k_stiff.is_none() {
                return bad("omega_n", "empty means omega_r / 2, but the resonance is Unknown".into());
            }
            omega_r.iter().map(|w| 0.5 * w).collect()
        } else {
            if c.omega_n.len() != n {
                return bad("omega_n", format!("needs {n} entries (one per actual joint), has {}", c.omega_n.len()));
            }
            c.omega_n.clone()
        };
        for (i, &w) in omega_n.iter().enumerate() {
            if !(w > 0.0 && w.is_finite()) {
                return bad("omega_n", format!("joint {i}: {w} must be positive"));
            }
            if !c.allow_resonance && w > 0.5 * omega_r[i] * (1.0 + 1e-12) {
                return bad(
                    "omega_n",
                    format!(
                        "joint {i}: {w} rad/s exceeds omega_r / 2 = {:.4} rad/s (5.3-39); set allow_resonance to study it",
                        0.5 * omega_r[i]
                    ),
                );
            }
        }
        let ratio = match c.setpoint_period {
            None => 1,
            Some(ts) => {
                let r = ts / T;
                if !(ts.is_finite() && r >= 1.0 - 1e-9 && (r - r.round()).abs() <= 1e-9 * r) {
                    return bad("setpoint_period", format!("{ts} s must be a whole multiple of T = {T} s"));
                }
                r.round() as usize
            }
        };
        if c.sampling_rule {
            let w = omega_n.iter().copied().fold(0.0, f64::max);
            let dt = core::f64::consts::TAU / (20.0 * w);
            if T > dt {
                return bad(
                    "T",
                    format!("{T} s is longer than (5.3-70)'s 1/(20 f_o) = {dt:.6} s at omega_n = {w:.3} rad/s"),
                );
            }
        }
        let mut J_eff = alloc::vec![0.0; n];
        let mut f_eff = alloc::vec![0.0; n];
        let mut K_p = alloc::vec![0.0; n];
        let mut K_v = alloc::vec![0.0; n];
        for i in 0..n {
            let mo = &c.motors[i];
            J_eff[i] = mo.n * mo.n * D_ii[i];
            f_eff[i] = mo.n * mo.n * model.damping()[i];
            K_p[i] = omega_n[i] * omega_n[i] * J_eff[i] * mo.R_a / mo.K_a; // (5.3-36)
            K_v[i] =
                (2.0 * c.zeta * (mo.K_a * K_p[i] * J_eff[i] * mo.R_a).sqrt() - mo.R_a * f_eff[i] - mo.K_a * mo.K_b)
                    / mo.K_a; // (5.3-38)
        }
        Ok(PdServoDesign { J_eff, f_eff, omega_r, omega_n, K_p, K_v, ratio })
    }
}

/// Fu's joint servo (5.3-27), generic over the scalar; outputs armature voltages.
#[derive(Clone, Debug)]
pub struct PdServo<T: Real = f64> {
    model: Model,
    design: PdServoDesign,
    ff: bool,
    derivative: Derivative,
    data: Data<T>,
    target: JointTarget<T>,
    Kp: DVector<T>,
    Kv: DVector<T>,
    inv_n: DVector<T>,
    ff_gain: DVector<T>,
    sp_prev: DVector<T>,
    sp_now: DVector<T>,
    inv_Ts: T,
    count: usize,
    report: StepReport,
    x: DVector<T>,
    volts: DVector<T>,
}

impl<T: Real> PdServo<T> {
    /// A servo from its design (see [`PdServoDesign::new`]) at period `T`; `ik_seed` chooses the
    /// IK branch when the reference has no joint part.
    pub fn new(model: &Model, config: &PdServoConfig, design: PdServoDesign, T: f64, ik_seed: &[f64]) -> PdServo<T> {
        let n = model.n();
        let v = |f: &dyn Fn(usize) -> f64| DVector::from_iterator(n, (0..n).map(|i| lit::<T>(f(i))));
        let m = &config.motors;
        PdServo {
            model: model.clone(),
            ff: config.gravity_feedforward,
            derivative: config.derivative,
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            Kp: v(&|i| design.K_p[i]),
            Kv: v(&|i| design.K_v[i]),
            inv_n: v(&|i| 1.0 / m[i].n),
            ff_gain: v(&|i| m[i].n * m[i].R_a / m[i].K_a),
            sp_prev: DVector::zeros(n),
            sp_now: DVector::zeros(n),
            inv_Ts: lit(1.0 / (T * design.ratio as f64)),
            count: 0,
            design,
            report: StepReport::default(),
            x: DVector::zeros(model.nv()),
            volts: DVector::zeros(n),
        }
    }

    /// The design in use.
    pub fn design(&self) -> &PdServoDesign {
        &self.design
    }
}

impl<T: Real> Law<T> for PdServo<T> {
    fn command(&self) -> Command {
        Command::Voltage
    }
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn reset(&mut self) {
        self.target.restart();
        self.count = 0;
        self.report = StepReport::default();
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.volts;
        }
        let ratio = self.design.ratio;
        // Two rates: a new set point every `ratio` periods, interpolated from the last one.
        if ratio > 1 {
            if self.count == 0 {
                self.sp_prev.copy_from(&self.target.q_d);
                self.sp_now.copy_from(&self.target.q_d);
            } else if self.count.is_multiple_of(ratio) {
                self.sp_prev.copy_from(&self.sp_now);
                self.sp_now.copy_from(&self.target.q_d);
            }
        }
        let frac: T = lit(((self.count % ratio) as f64) / ratio as f64);
        self.count += 1;
        if self.ff {
            for i in 0..n {
                self.x[i] = y.q[i];
            }
            dy::gravity(&self.model, &mut self.data, &self.x);
        }
        let t = &self.target;
        for i in 0..n {
            let (qd, qd_dot) = if ratio > 1 {
                (
                    self.sp_prev[i] + frac * (self.sp_now[i] - self.sp_prev[i]),
                    (self.sp_now[i] - self.sp_prev[i]) * self.inv_Ts,
                )
            } else {
                (t.q_d[i], t.qd_d[i])
            };
            let e = qd - y.q[i];
            let e_dot = match self.derivative {
                Derivative::Error => qd_dot - t.qd[i],
                Derivative::Measurement => -t.qd[i],
            };
            // (5.3-27)
            let mut v = (self.Kp[i] * e + self.Kv[i] * e_dot) * self.inv_n[i];
            if self.ff {
                // (5.3-63) as a voltage: the motor current n tau_G / K_a through R_a.
                v += self.ff_gain[i] * self.data.tau[i];
            }
            self.volts[i] = v;
        }
        self.target.finish(y);
        &self.volts
    }
    fn report(&self) -> StepReport {
        self.report
    }
}
