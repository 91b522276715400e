//! Resolved motion control, Fu, Gonzalez & Lee §5.7: rate (Whitney, 5.7.1) and acceleration
//! (Luh, Walker & Paul, 5.7.2) control of the hand, on the rigid design model.
//!
//! **RMRC** ([`Rmrc`]). The hand rate `x_dot^d` of the path (central differences of the sampled
//! `p^d`, in task coordinates) is resolved into joint rates: `q_dot = N^-1 x_dot` (5.7-18) for a
//! square task, `q_dot = A^-1 N^T (N A^-1 N^T)^-1 x_dot` (5.7-23) for a redundant one (the
//! minimum of `q_dot^T A q_dot`; with `A = I` it reduces to (5.7-18) only when `N` is square),
//! optionally damped (`(N A^-1 N^T + lambda^2 I)^-1`). `N` is the task Jacobian of the commanded
//! posture `q^d`; the rates are integrated to `q^d` (Euler, one sample), and the joint servo is
//! computed torque in N-E form (5.3-69) on `(q^d, q_dot^d, q_ddot^d)`, with `q_ddot^d` the
//! backward difference of the resolved rates. Whitney's scheme is open loop in `x`; the
//! correction `x_dot^d + K_x (x^d - x)` ([`HandFeedback`]) is an extension. The null-space term
//! `q_dot += (I - N^+ N) z`, `z = -k grad H` ([`NullSpace`]: rest posture or joint limits) is
//! beyond the seed. The condition number of `N A^-1 N^T` (1-norm) is a diagnostic; above
//! `max_condition` (or singular) the step is degraded and keeps the last rates.
//!
//! **RMAC** ([`Rmac`]). The commanded hand acceleration (5.7-36):
//! `a = x_ddot^d + k_1 (x_dot^d - x_dot) + k_2 e`, with the position error `e_p = p^d - p` (5.7-27)
//! and, for yaw-pitch-roll tasks, the orientation error `e_o = (n x n^d + s x s^d + a x a^d)/2`
//! (5.7-28) with the desired angular velocity and acceleration converted from the path's
//! yaw-pitch-roll rates by (5.7-6) and its derivative; then `q_ddot = N^-1 (a - N_dot q_dot)` and the
//! torque by one Newton-Euler pass at the measured `(q, q_dot)`. On the exact model the errors obey
//! (5.7-32), `e_ddot + k_1 e_dot + k_2 e = 0`. Square tasks only.
//!
//! **RMFC** ([`Rmfc`]): Wu & Paul's resolved motion force control (5.7.3), on the same hand task.
//!
//! One file per law (`rmrc.rs`, `rmac.rs`, `rmfc.rs`) and their shared checks here; the
//! orientation maths they use (yaw-pitch-roll and its inverse, its rate maps, the orientation
//! error, hand-frame rates, the hand twist) is [`flexarm_dynamics::orientation`].

mod rmac;
mod rmfc;
mod rmrc;

pub use rmac::{Rmac, RmacConfig};
pub use rmfc::{ContactCommand, ForceConvergence, Rmfc, RmfcConfig};
pub use rmrc::{HandFeedback, NullSpace, Resolver, Rmrc, RmrcConfig};

use crate::spec::{ControlError, bad};
use alloc::format;

fn default_servo_pole() -> f64 {
    -20.0
}

fn default_max_condition() -> f64 {
    1e8
}

/// `controller.max_condition` must exceed 1.
fn condition_bound(c: f64) -> Result<(), ControlError> {
    if c > 1.0 { Ok(()) } else { Err(bad("controller.max_condition", format!("{c} must exceed 1"))) }
}

/// `controller.<name>` a finite gain `>= 0`.
fn gain(field: &str, g: f64) -> Result<(), ControlError> {
    if g >= 0.0 && g.is_finite() { Ok(()) } else { Err(bad(field, format!("gain {g} must be finite and >= 0"))) }
}
