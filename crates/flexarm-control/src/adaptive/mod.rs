//! The adaptive self-tuning non-collocated control (§4, Fig. 7): (4.7) + (4.8) with parameters
//! estimated on line by recursive least squares (4.5)-(4.6) on the regression (4.1)-(4.4).
//!
//! Regression. `y_k = [Delta v_k; Delta w_k] = T^-1 [Delta^2 p_k; Delta^2 eps_k]` (4.1), and
//! `y_k = Theta phi_k`, `phi_k = [u_k; 1]`, `Theta = [E, -T E c]` (4.3)-(4.4), `B_pp = B_pe = 0`.
//!
//! Which torques does `Delta^2 p_k = p_k - 2 p_(k-1) + p_(k-2)` depend on? With the torque held over
//! each period (zero-order hold), the second difference of the sampled motion is the acceleration
//! weighted by a triangle of width `2T` centred at `t_(k-1)`:
//! `Delta^2 p_k = int_(t_(k-2))^(t_k) (T - |t - t_(k-1)|) p_ddot(t) dt`. The torque enters through
//! the two periods around `t_(k-1)` with weights 1/2 each, and the spring through `eps(t_(k-1))`.
//! The pairing that matches the data is therefore ([`Pairing::Centred`])
//! `u_k = [T (tau_(k-2,k-1) + tau_(k-1,k)) / 2; -T K_s eps_(k-1) - K_d (eps_k - eps_(k-2)) / 2]`,
//! with `tau_(a,b)` the torque applied over `[t_a, t_b)`, excitation included.
//! The literal reading of (4.3) with the backward-difference model (2.7) ([`Pairing::Literal`])
//! pairs `Delta^2 p_k` with the single torque held over `[t_(k-1), t_k)` and with `eps_k`; when the
//! excitation changes every sample that is a different regression, and its estimate is biased.
//!
//! Control. At sample `k` (paper's `k+1`, see the crate docs), with the estimate `E^e`,
//! `A^e = (E^e)^-1`, `c^e = -T^-1 A^e theta_c` and
//! `w = Delta^2 p^d + (Z1_bar + 2I) e_k + (Z2_bar - I) e_(k-1)`:
//! `tau_bar = T^-2 A^e_pp w + c^e_p` (4.7),
//! `tau_hat = K1_hat eps_k + K2_hat eps_(k-1) + (K1_hat + K2_hat) K_s^-1 (c^e_eps + T^-2 A^e_ep w)` (4.8),
//! with the fast gains (3.8) from the blocks of `E^e` directly. Persistent excitation (§5.3):
//! zero-mean triangular torques of amplitude 50 N m, period `3T` on joint 1 and `5T` on joint 2
//! (joint `i` gets `(2i + 1) T`); a sampled triangle of odd period is made zero-mean by removing
//! its mean over one period. It is added from the second sample on, so that the default initial
//! state of the simulator (static equilibrium under the first torque) is that of the control torque.
//!
//! The step needs no robot model: only `K_s`, `K_d`, `T`, the poles and the estimator. The model
//! is used once, at the first sample, for the prior `Theta_0` (E and c at the measured start,
//! "calculated using inverse kinematic relations at the start of the trajectory assuming static
//! deflections"), unless a prior is given.
//!
//! Files: [`core`] (the model-free, `no_std` core: estimator, history, laws (4.7)-(4.8)),
//! `regression.rs` (the regression (4.1)-(4.4) and its pairing, fed to the estimator), and the
//! `std` wrapper (the prior from the model, the simulator interface).

pub mod core;
mod regression;
#[cfg(feature = "std")]
mod wrapper;

pub use self::core::AdaptiveCore;
#[cfg(feature = "std")]
pub use wrapper::{Adaptive, model_theta};

use crate::poles::Pole;
use flexarm_estimation::RlsConfig;

/// How the regression pairs `Delta^2 p_k` with torques and deflections (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub enum Pairing {
    /// Centred at `t_(k-1)`: the mean of the two torques held around it, `eps_(k-1)`. Matches the data.
    Centred,
    /// The paper's (4.3) read with (2.7): the torque held over `[t_(k-1), t_k)`, `eps_k`, `Delta eps_k`.
    Literal,
}

/// The persistent excitation of §5.3.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct Excitation {
    /// Amplitude (N m).
    pub amplitude: f64,
}

impl Excitation {
    /// §5.3: 50 N m.
    pub fn bodur_sezer_1993() -> Excitation {
        Excitation { amplitude: 50.0 }
    }
    /// The period of joint `i`'s excitation: `2i + 3` samples.
    pub fn period(joint: usize) -> usize {
        2 * joint + 3
    }
    /// Zero-mean triangular value for joint `i` at sample `k`, of period [`Excitation::period`].
    pub fn value(&self, joint: usize, k: usize) -> f64 {
        let period = Excitation::period(joint);
        let tri = |j: usize| {
            let phase = (j % period) as f64 / period as f64;
            let d = phase - 0.5;
            self.amplitude * (1.0 - 4.0 * if d < 0.0 { -d } else { d })
        };
        let mean = (0..period).map(tri).sum::<f64>() / period as f64;
        tri(k) - mean
    }
}

/// Settings of [`Adaptive`].
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveConfig {
    /// Slow double pole.
    pub slow: Pole,
    /// Fast double pole.
    pub fast: Pole,
    /// The estimator.
    pub rls: RlsConfig,
    /// Regression pairing.
    pub pairing: Pairing,
    /// Persistent excitation (None: off).
    pub excitation: Option<Excitation>,
}

impl AdaptiveConfig {
    /// §5.3: poles from s = -20 / -60 (with T = 5 ms), RLS (0.8, 20 I, reset above 50), 50 N m excitation, centred pairing.
    pub fn bodur_sezer_1993() -> AdaptiveConfig {
        AdaptiveConfig {
            slow: Pole::bodur_sezer_slow(),
            fast: Pole::bodur_sezer_fast(),
            rls: RlsConfig::bodur_sezer_1993(),
            pairing: Pairing::Centred,
            excitation: Some(Excitation::bodur_sezer_1993()),
        }
    }
}

#[cfg(test)]
mod tests;
