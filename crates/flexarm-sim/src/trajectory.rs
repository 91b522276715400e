//! Desired trajectories: end-point paths `p^d(t)` (the paper's circle (§5.1), straight lines,
//! samples) and joint-space moves `q^d(t)` (a profiled move between two poses, as in Fu's
//! PUMA cases), each with its analytic rates.
//!
//! The paper's Fig. 3(a) (the angle profile along the circle) is not given in the text; the
//! profile is part of the scenario: a quintic rest-to-rest polynomial (default) or a trapezoidal
//! velocity. The circle's direction is not stated either: counter-clockwise by default.

use serde::{Deserialize, Serialize};

/// Time scaling `s(t)` from 0 to 1 over the duration, at rest at both ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Profile {
    /// `s = 10 tau^3 - 15 tau^4 + 6 tau^5`: zero velocity and acceleration at both ends.
    Quintic,
    /// Trapezoidal velocity: constant acceleration over `accel_fraction` of the duration at each end.
    Trapezoidal {
        /// Fraction of the duration spent accelerating (and decelerating), in (0, 0.5].
        accel_fraction: f64,
    },
}

impl Profile {
    /// `(s, s_dot, s_ddot)` at time `t` for duration `d`; held at the ends outside `[0, d]`.
    pub fn eval(&self, t: f64, d: f64) -> (f64, f64, f64) {
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if t >= d {
            return (1.0, 0.0, 0.0);
        }
        let tau = t / d;
        match *self {
            Profile::Quintic => {
                let (t2, t3) = (tau * tau, tau * tau * tau);
                let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
                let sd = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / d;
                let sdd = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (d * d);
                (s, sd, sdd)
            }
            Profile::Trapezoidal { accel_fraction: f } => {
                let vmax = 1.0 / (d * (1.0 - f));
                let ta = f * d;
                let a = vmax / ta;
                if t < ta {
                    (0.5 * a * t * t, a * t, a)
                } else if t <= d - ta {
                    (0.5 * a * ta * ta + vmax * (t - ta), vmax, 0.0)
                } else {
                    let r = d - t;
                    (1.0 - 0.5 * a * r * r, a * r, -a)
                }
            }
        }
    }
}

/// A geometric path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Path {
    /// A planar circle `c + r (cos theta, sin theta)`, `theta = start_angle +- 2 pi turns s(t)`.
    Circle {
        /// Centre (m).
        center: (f64, f64),
        /// Radius (m).
        radius: f64,
        /// Angle of the start point (rad): 0 starts at `c + (r, 0)`.
        start_angle: f64,
        /// Number of revolutions.
        turns: f64,
        /// Counter-clockwise (the default reading of the paper) or clockwise.
        counter_clockwise: bool,
    },
    /// A straight line between two task points.
    Line {
        /// Start point.
        from: Vec<f64>,
        /// End point.
        to: Vec<f64>,
    },
    /// User samples at spacing `dt`, linearly interpolated in time (the profile is not used).
    Samples {
        /// Sample spacing (s).
        dt: f64,
        /// The points.
        points: Vec<Vec<f64>>,
    },
    /// A joint-space move between two poses (rad, one entry per actual joint) with the profile:
    /// `q^d = from + s(t) (to - from)`. Its end-point image `p^d` is the forward kinematics with the
    /// deflections at zero.
    JointMove {
        /// Start pose.
        from: Vec<f64>,
        /// End pose.
        to: Vec<f64>,
    },
}

/// A desired trajectory: a path traversed with a time profile over `duration`, then held.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// The path.
    pub path: Path,
    /// Time to traverse it (s).
    pub duration: f64,
    /// Time scaling.
    pub profile: Profile,
}

impl Trajectory {
    /// The paper's circle, §5.1: radius 0.2 m about (0.5, 0), from (0.7, 0), once in 4 s, quintic, counter-clockwise.
    pub fn bodur_sezer_circle() -> Trajectory {
        Trajectory {
            path: Path::Circle {
                center: (0.5, 0.0),
                radius: 0.2,
                start_angle: 0.0,
                turns: 1.0,
                counter_clockwise: true,
            },
            duration: 4.0,
            profile: Profile::Quintic,
        }
    }

    /// Task dimension of the path.
    pub fn dim(&self) -> usize {
        match &self.path {
            Path::Circle { .. } => 2,
            Path::Line { from, .. } => from.len(),
            Path::Samples { points, .. } => points.first().map_or(0, |p| p.len()),
            Path::JointMove { from, .. } => from.len(),
        }
    }

    /// Whether the path is given in joint space ([`Path::JointMove`]).
    pub fn is_joint_space(&self) -> bool {
        matches!(self.path, Path::JointMove { .. })
    }

    /// Checks the trajectory's own consistency; returns a message naming the bad field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(format!("trajectory.duration = {} must be positive", self.duration));
        }
        if let Profile::Trapezoidal { accel_fraction } = self.profile
            && !(accel_fraction > 0.0 && accel_fraction <= 0.5)
        {
            return Err(format!("trajectory.profile.accel_fraction = {accel_fraction} must be in (0, 0.5]"));
        }
        match &self.path {
            Path::Circle { radius, .. } if !(*radius > 0.0 && radius.is_finite()) => {
                Err(format!("trajectory.path.radius = {radius} must be finite and positive"))
            }
            Path::Circle { center, start_angle, turns, .. }
                if ![center.0, center.1, *start_angle, *turns].iter().all(|v| v.is_finite()) =>
            {
                Err(format!(
                    "trajectory.path: circle center {center:?}, start_angle {start_angle}, turns {turns} must be finite"
                ))
            }
            Path::Line { from, to } | Path::JointMove { from, to } if from.len() != to.len() || from.is_empty() => {
                Err(format!("trajectory.path: endpoints have dimensions {} and {}", from.len(), to.len()))
            }
            Path::Line { from, to } | Path::JointMove { from, to }
                if from.iter().chain(to.iter()).any(|v| !v.is_finite()) =>
            {
                Err("trajectory.path: an endpoint has a non-finite entry".into())
            }
            Path::Samples { dt, points } => {
                if !(*dt > 0.0) || points.is_empty() {
                    return Err("trajectory.path.samples: need dt > 0 and at least one point".into());
                }
                let d = points[0].len();
                if let Some(i) = points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
                    return Err(format!("trajectory.path.samples: point {i} has a non-finite entry"));
                }
                match points.iter().position(|p| p.len() != d) {
                    Some(i) => {
                        Err(format!("trajectory.path.samples: point {i} has dimension {} not {d}", points[i].len()))
                    }
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }

    /// The path parameter's angle profile for a circle, Fig. 3(a): `(theta_dot, theta_ddot)` (rad/s, rad/s^2).
    pub fn angular_rate(&self, t: f64) -> (f64, f64) {
        let (_, sd, sdd) = self.profile.eval(t, self.duration);
        match &self.path {
            Path::Circle { turns, counter_clockwise, .. } => {
                let k = std::f64::consts::TAU * turns * if *counter_clockwise { 1.0 } else { -1.0 };
                (k * sd, k * sdd)
            }
            _ => (sd, sdd),
        }
    }

    /// `p^d(t)` into `out` (length [`Trajectory::dim`]). Allocation-free.
    pub fn at(&self, t: f64, out: &mut [f64]) {
        match &self.path {
            Path::Circle { center, radius, start_angle, turns, counter_clockwise } => {
                let (s, _, _) = self.profile.eval(t, self.duration);
                let dir = if *counter_clockwise { 1.0 } else { -1.0 };
                let th = start_angle + dir * std::f64::consts::TAU * turns * s;
                out[0] = center.0 + radius * th.cos();
                out[1] = center.1 + radius * th.sin();
            }
            Path::Line { from, to } | Path::JointMove { from, to } => {
                let (s, _, _) = self.profile.eval(t, self.duration);
                for i in 0..from.len() {
                    out[i] = from[i] + s * (to[i] - from[i]);
                }
            }
            Path::Samples { dt, points } => {
                let u = (t / dt).max(0.0);
                let i = (u.floor() as usize).min(points.len() - 1);
                let j = (i + 1).min(points.len() - 1);
                let f = (u - i as f64).clamp(0.0, 1.0);
                for c in 0..points[i].len() {
                    out[c] = points[i][c] + f * (points[j][c] - points[i][c]);
                }
            }
        }
    }

    /// The path's value, rate and second derivative at `t` (each of length [`Trajectory::dim`]):
    /// analytic for circles, lines and joint moves; piecewise-linear samples have a piecewise-constant
    /// rate and zero second derivative. Allocation-free.
    pub fn rates(&self, t: f64, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
        self.at(t, pos);
        let (_, sd, sdd) = self.profile.eval(t, self.duration);
        match &self.path {
            Path::Circle { center, radius, .. } => {
                let (thd, thdd) = self.angular_rate(t);
                let (c, s) = ((pos[0] - center.0) / radius, (pos[1] - center.1) / radius);
                vel[0] = -radius * s * thd;
                vel[1] = radius * c * thd;
                acc[0] = -radius * s * thdd - radius * c * thd * thd;
                acc[1] = radius * c * thdd - radius * s * thd * thd;
            }
            Path::Line { from, to } | Path::JointMove { from, to } => {
                for i in 0..from.len() {
                    vel[i] = sd * (to[i] - from[i]);
                    acc[i] = sdd * (to[i] - from[i]);
                }
            }
            Path::Samples { dt, points } => {
                let u = t / dt;
                let inside = u >= 0.0 && u < (points.len() - 1) as f64;
                let i = if inside { u.floor() as usize } else { 0 };
                for c in 0..points[0].len() {
                    vel[c] = if inside { (points[i + 1][c] - points[i][c]) / dt } else { 0.0 };
                    acc[c] = 0.0;
                }
            }
        }
    }
}
