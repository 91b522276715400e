//! The actuator stage between a controller's torque command and the plant: ideal torque sources
//! (the default, the paper's assumption), or armature-controlled dc motors after Fu, Gonzalez &
//! Lee §5.3 (eqs. 5.3-14 to 5.3-20) with the voltage-torque conversion of §5.3.6.
//!
//! Per joint, with gear ratio `n = theta_L / theta_m <= 1`:
//! - the drive converts the commanded joint torque to an armature voltage by the static inverse of
//!   the motor (§5.3.6: "computer conversion of computed torque to required input voltage"):
//!   `i* = n tau_cmd / K_a` (5.3-14, joint torque = motor torque / n), `V* = R_a i* + K_b theta_dot_m`
//!   (5.3-15, 5.3-16 at the sampled rate);
//! - the drive's voltage-torque curve maps `V*` to the applied voltage: linear, a dead band with
//!   saturation, or a piecewise-linear table (Fu Fig. 5.9's experimental curve), then `|V| <= V_max`;
//! - the armature circuit `L_a di/dt = V - R_a i - K_b theta_dot_m` (5.3-15) is integrated with
//!   the arm (RK4, the voltage held over the period) and the joint torque is `K_a i / n`.
//!
//! The motors' rotor inertia and friction, `J_m` and `f_m` of (5.3-10), are the model's
//! reflected inertia and damping (`n^-2 J_m` at the joint): they are not repeated here.

use serde::{Deserialize, Serialize};

/// The drive's voltage-torque characteristic (Fu §5.3.6, Fig. 5.9): how the commanded voltage
/// becomes the applied one.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum VoltageCurve {
    /// Applied = commanded (then limited to `V_max`).
    #[default]
    Linear,
    /// No output below `dead_band` (V) in magnitude, then linear from zero: `sign(V) (|V| - dead_band)`.
    DeadBand {
        /// Width of the dead band (V).
        dead_band: f64,
    },
    /// A piecewise-linear odd table `(commanded, applied)` for commanded `>= 0`, increasing in the
    /// commanded voltage, starting at `(0, 0)`; beyond the last point the last value is held
    /// (saturation). Negative commands mirror it.
    Table {
        /// The points.
        points: Vec<(f64, f64)>,
    },
}

impl VoltageCurve {
    /// The applied voltage for the commanded `v`.
    pub fn apply(&self, v: f64) -> f64 {
        let (s, a) = (v.signum(), v.abs());
        match self {
            VoltageCurve::Linear => v,
            VoltageCurve::DeadBand { dead_band } => s * (a - dead_band).max(0.0),
            VoltageCurve::Table { points } => {
                let mut prev = (0.0, 0.0);
                for &p in points {
                    if a <= p.0 {
                        let f = if p.0 > prev.0 { (a - prev.0) / (p.0 - prev.0) } else { 1.0 };
                        return s * (prev.1 + f * (p.1 - prev.1));
                    }
                    prev = p;
                }
                s * prev.1
            }
        }
    }

    fn validate(&self) -> Result<(), String> {
        match self {
            VoltageCurve::Linear => Ok(()),
            VoltageCurve::DeadBand { dead_band } if !(*dead_band >= 0.0 && dead_band.is_finite()) => {
                Err(format!("dead_band = {dead_band} must be finite and >= 0"))
            }
            VoltageCurve::DeadBand { .. } => Ok(()),
            VoltageCurve::Table { points } => {
                if points.is_empty() {
                    return Err("table needs at least one point".into());
                }
                let mut prev = 0.0;
                for (i, p) in points.iter().enumerate() {
                    if !(p.0 > prev && p.0.is_finite() && p.1.is_finite()) {
                        return Err(format!("table point {i} = {p:?}: commanded voltages must increase from 0"));
                    }
                    prev = p.0;
                }
                Ok(())
            }
        }
    }
}

/// One armature-controlled dc motor and its gear (Fu eqs. 5.3-14 to 5.3-16).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotor {
    /// Torque constant `K_a` (N m/A).
    pub K_a: f64,
    /// Back-emf constant `K_b` (V s/rad).
    pub K_b: f64,
    /// Armature resistance `R_a` (ohm).
    pub R_a: f64,
    /// Armature inductance `L_a` (H); 0 neglects it (Fu 5.3-21).
    pub L_a: f64,
    /// Gear ratio `n = theta_L / theta_m`, `0 < n <= 1`.
    pub n: f64,
    /// Supply limit `|V| <= V_max` (V).
    pub V_max: f64,
    /// The drive's voltage-torque characteristic.
    #[serde(default)]
    pub curve: VoltageCurve,
}

impl DcMotor {
    /// Illustrative constants of a PUMA-class servo motor (not measured: the seed prints none):
    /// `K_a = K_b = 0.26`, `R_a = 1.6 ohm`, `L_a = 4.8 mH`, 40 V supply, gear ratio `n`.
    pub fn illustrative(n: f64) -> DcMotor {
        DcMotor { K_a: 0.26, K_b: 0.26, R_a: 1.6, L_a: 0.0048, n, V_max: 40.0, curve: VoltageCurve::Linear }
    }

    /// Checks the constants; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("K_a", self.K_a), ("R_a", self.R_a), ("V_max", self.V_max)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} must be positive"));
            }
        }
        for (name, v) in [("K_b", self.K_b), ("L_a", self.L_a)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} must be finite and >= 0"));
            }
        }
        if !(self.n > 0.0 && self.n <= 1.0) {
            return Err(format!("n = {} must be in (0, 1] (theta_L = n theta_m)", self.n));
        }
        self.curve.validate()
    }

    /// The applied voltage for a commanded joint torque at joint rate `qdot` (the drive's static conversion).
    pub fn voltage(&self, tau_cmd: f64, qdot: f64) -> f64 {
        let i_star = self.n * tau_cmd / self.K_a;
        let v_star = self.R_a * i_star + self.K_b * qdot / self.n;
        self.curve.apply(v_star).clamp(-self.V_max, self.V_max)
    }

    /// The applied voltage for a commanded armature voltage `v` (a voltage-commanding servo): the
    /// drive's curve, then `|V| <= V_max`.
    pub fn applied(&self, v: f64) -> f64 {
        self.curve.apply(v).clamp(-self.V_max, self.V_max)
    }

    /// The joint torque at rest under the commanded voltage `v` (current `V / R_a`).
    pub fn stall_torque(&self, v: f64) -> f64 {
        self.joint_torque(self.static_current(self.applied(v), 0.0))
    }

    /// `di/dt` of the armature (5.3-15); with `L_a = 0` the current follows the voltage at once.
    pub fn di_dt(&self, v: f64, i: f64, qdot: f64) -> f64 {
        (v - self.R_a * i - self.K_b * qdot / self.n) / self.L_a
    }

    /// The current with `L_a = 0`: `(V - K_b theta_dot_m) / R_a`.
    pub fn static_current(&self, v: f64, qdot: f64) -> f64 {
        (v - self.K_b * qdot / self.n) / self.R_a
    }

    /// Joint torque of armature current `i`: `K_a i / n`.
    pub fn joint_torque(&self, i: f64) -> f64 {
        self.K_a * i / self.n
    }
}

/// The actuator stage of a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Actuator {
    /// The commanded torque is applied (the paper's assumption).
    #[default]
    Ideal,
    /// One dc motor per actual joint, in joint order.
    DcMotors(Vec<DcMotor>),
}

impl Actuator {
    /// Whether this is the ideal stage.
    pub fn is_ideal(&self) -> bool {
        *self == Actuator::Ideal
    }

    /// Checks the stage against `n` actual joints.
    pub fn validate(&self, n: usize) -> Result<(), String> {
        match self {
            Actuator::Ideal => Ok(()),
            Actuator::DcMotors(motors) => {
                if motors.len() != n {
                    return Err(format!("needs {n} motors (one per actual joint), has {}", motors.len()));
                }
                for (j, m) in motors.iter().enumerate() {
                    m.validate().map_err(|e| format!("motor {j}: {e}"))?;
                }
                Ok(())
            }
        }
    }
}
