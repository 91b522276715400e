//! A planar environment the end point can touch, and a wrist force/torque sensor (Fu §5.7.3).
//!
//! The environment is a half-space `(p - point) . n >= 0` (free side along the unit normal `n`);
//! penetrating it by `d = (point - p) . n > 0` the end point feels `f = max(0, k_e d - b_e p_dot . n) n`
//! (unilateral spring-damper), which the plant adds as `J^T f` (allocation-free).
//!
//! The sensor sits between the last link and the load (the scenario's plant payload; none: a
//! massless tool) and reads, in hand axes, the wrench the arm applies to the load about the end
//! point: `F = m (a_c - g) - f_env`, `M = I omega_dot + omega x I omega + r x m (a_c - g)` with
//! `r` the load's centre of mass from the end point and `a_c` its acceleration. At rest it reads
//! the load's weight held up; in static contact with no load, `-f_env`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A plane the end point can press on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// A point of the plane (m, base frame).
    pub point: (f64, f64, f64),
    /// The normal towards the free side (any length > 0, normalised).
    pub normal: (f64, f64, f64),
    /// Contact stiffness `k_e` (N/m), > 0.
    pub stiffness: f64,
    /// Contact damping `b_e` (N s/m), >= 0.
    #[serde(default)]
    pub damping: f64,
}

impl Environment {
    /// Checks the numbers; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let n = Vector3::new(self.normal.0, self.normal.1, self.normal.2);
        let p = [self.point.0, self.point.1, self.point.2];
        if p.iter().any(|v| !v.is_finite()) {
            return Err("point must be finite".into());
        }
        if !(n.norm() > 0.0 && n.iter().all(|v| v.is_finite())) {
            return Err("normal must be finite and non-zero".into());
        }
        if !(self.stiffness > 0.0 && self.stiffness.is_finite()) {
            return Err(format!("stiffness k_e = {} must be positive", self.stiffness));
        }
        if !(self.damping >= 0.0 && self.damping.is_finite()) {
            return Err(format!("damping = {} must be finite and >= 0", self.damping));
        }
        Ok(())
    }

    /// The unit normal.
    pub fn unit_normal(&self) -> Vector3<f64> {
        Vector3::new(self.normal.0, self.normal.1, self.normal.2).normalize()
    }

    /// Penetration depth of `p` (> 0 in contact).
    pub fn depth(&self, p: &Vector3<f64>) -> f64 {
        (Vector3::new(self.point.0, self.point.1, self.point.2) - p).dot(&self.unit_normal())
    }

    /// The force on the end point at `p` moving at `v`.
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let d = self.depth(p);
        if d <= 0.0 {
            return Vector3::zeros();
        }
        let n = self.unit_normal();
        n * (self.stiffness * d - self.damping * v.dot(&n)).max(0.0)
    }
}

/// The wrist force/torque sensor.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSensor {
    /// Standard deviation of additive Gaussian noise on each force component (N).
    #[serde(default)]
    pub force_noise_std: f64,
    /// Standard deviation of additive Gaussian noise on each moment component (N m).
    #[serde(default)]
    pub moment_noise_std: f64,
}

impl ForceSensor {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("force_noise_std", self.force_noise_std), ("moment_noise_std", self.moment_noise_std)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// The load beyond the sensor: mass, centre of mass and inertia about it, in the end frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Load {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the end frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, end-frame axes (kg m^2).
    pub inertia: Matrix3<f64>,
}
