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
pub use wrapper::{Adaptive, ModelThetaWorkspace, model_theta, model_theta_into};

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

/// Filtered regression: both sides of (4.3) through the same stable low-pass filter
/// `F(z) = ((1 - a) / (1 - a z^-1))^order`, `a` the discrete pole of `pole` at the sampling period.
/// `y = Theta phi` holds for the filtered pair exactly when `Theta` is constant (the filter is
/// linear and acts on each side alike; its DC gain is one, so the regressor's constant stays one),
/// while the noise of the second difference, which sits near the Nyquist frequency, is cut (Ioannou
/// & Sun 1996, §4.2 and §8.5: the filtered parametric model; Ljung 1999, §14.4: prefiltering).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(deny_unknown_fields))]
pub struct RegressionFilter {
    /// The filter's pole (a continuous `s < 0`, or a discrete `0 <= z < 1`).
    pub pole: Pole,
    /// The number of first-order sections, 1 to 4.
    pub order: usize,
}

impl RegressionFilter {
    /// The filter's discrete pole at `T`, or an error naming what is wrong.
    pub fn pole_at(&self, T: f64) -> Result<f64, &'static str> {
        let a = self.pole.z(T);
        if !(0.0..1.0).contains(&a) {
            return Err("the filter's pole must be stable and non-oscillating: 0 <= z < 1 (or s < 0)");
        }
        if !(1..=MAX_FILTER_ORDER).contains(&self.order) {
            return Err("the filter's order must be 1 to 4");
        }
        Ok(a)
    }

    /// The factor by which the filtered second difference scales white noise: the root sum of
    /// squares of the impulse response of `((1 - a) / (1 - a z^-1))^order (1 - z^-1)^2`, for a
    /// pole `a` from [`RegressionFilter::pole_at`] (sqrt(6) with `order = 0`, no filter).
    pub fn second_difference_noise_gain(a: f64, order: usize) -> f64 {
        // Impulse response of (1 - z^-1)^2 = [1, -2, 1], then `order` first-order sections.
        let len = 4000;
        let mut h = alloc::vec![0.0; len];
        h[0] = 1.0;
        h[1] = -2.0;
        h[2] = 1.0;
        for _ in 0..order {
            let mut state = 0.0;
            for v in h.iter_mut() {
                state = a * state + (1.0 - a) * *v;
                *v = state;
            }
        }
        <f64 as nalgebra::ComplexField>::sqrt(h.iter().map(|v| v * v).sum::<f64>())
    }
}

/// The largest order of a [`RegressionFilter`].
pub const MAX_FILTER_ORDER: usize = 4;

/// The robust variants of the estimator (4.5)-(4.6): filtered regression, a dead zone on the
/// prediction error sized from the declared sensor noise, parameter projection onto a box around
/// the prior, and a bounded covariance. All off by default: the paper's estimator, every number of
/// Fig. 7 unchanged.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(default, deny_unknown_fields))]
pub struct RobustEstimation {
    /// Filtered regression ([`RegressionFilter`]); None: the regression (4.3) as printed.
    pub filter: Option<RegressionFilter>,
    /// The declared standard deviation of the sensor noise on `p` and `eps` (m, rad), which sizes
    /// the dead zone.
    pub noise_std: f64,
    /// The dead zone's width as a multiple of the noise's part in the prediction error:
    /// `d0 = dead_zone * noise_std * g * sqrt(n + m) / T`, `g` the second difference's noise gain
    /// through the filter ([`RegressionFilter::second_difference_noise_gain`]), i.e. that many
    /// standard deviations of the norm of `y`'s noise. 0: off.
    pub dead_zone: f64,
    /// Parameter projection: each entry of `Theta` kept within `projection * s_i` of the prior's,
    /// `s_i` the largest magnitude in row `i` of the prior's `E` (a box around `Theta_0`). None: off.
    pub projection: Option<f64>,
    /// Upper bound on the trace of `P` ([`flexarm_estimation::Robust::max_trace`]). None: off.
    pub max_trace: Option<f64>,
    /// Model-referenced estimation: at each sample the model's `Theta_m = [E, -T E c]` at the
    /// measured configuration (at rest, as the paper's prior) is computed, the estimator identifies
    /// the correction `Theta - Theta_m` from `y - Theta_m phi = (Theta - Theta_m) phi`, and the law
    /// uses `Theta_m + ` the correction. The correction (stiffness, payload and inertia errors) varies
    /// slowly along the path where `Theta` itself does not, so it can be averaged over many samples
    /// of noisy data. The step then needs the model (not the `no_std` core alone). False: the
    /// paper's model-free estimator, the model used once for the prior.
    pub model_reference: bool,
}

impl RobustEstimation {
    /// Whether any option is on.
    pub fn is_active(&self) -> bool {
        *self != RobustEstimation::default()
    }

    /// Whether every option is off (the paper's estimator).
    pub fn is_inactive(&self) -> bool {
        !self.is_active()
    }

    /// The estimator's dead zone `d0` for `N = n + m` outputs at period `T`, with `g` the filter's
    /// [`RegressionFilter::second_difference_noise_gain`].
    pub fn dead_zone_width(&self, N: usize, T: f64, g: f64) -> f64 {
        self.dead_zone * self.noise_std * g * <f64 as nalgebra::ComplexField>::sqrt(N as f64) / T
    }
}

/// Settings of [`Adaptive`]: the poles, the estimator (4.5)-(4.6) with its reset, the pairing, the
/// excitation and the robust options.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(deny_unknown_fields))]
pub struct AdaptiveConfig {
    /// Slow double pole.
    pub slow: Pole,
    /// Fast double pole.
    pub fast: Pole,
    /// Forgetting factor `gamma` of (4.5)-(4.6), in (0, 1].
    pub forgetting: f64,
    /// Initial covariance `P_0 = p0 I`, > 0.
    pub p0: f64,
    /// Reset `P` to `P_0` when a diagonal element exceeds this (§5.3).
    pub reset_above: f64,
    /// Regression pairing.
    pub pairing: Pairing,
    /// Persistent-excitation amplitude (N m, [`Excitation`]); None for none.
    pub excitation: Option<f64>,
    /// The robust variants of the estimator (filtered regression, dead zone, projection,
    /// bounded covariance); absent: the paper's estimator.
    #[cfg_attr(feature = "std", serde(default, skip_serializing_if = "RobustEstimation::is_inactive"))]
    pub robust: RobustEstimation,
    /// Washout of the fast control's deflection error, corner `omega_w` (rad/s; not in the
    /// paper; 0 = the paper's law, bit for bit): as [`crate::composite::CompositeConfig::washout`],
    /// the law (4.8) regulates `eps` to its quasi-static value plus the low frequencies of the
    /// residual, so that on a plant whose static bending differs from the model's the fast gains
    /// no longer hold the end point off. Finite and `>= 0`.
    #[cfg_attr(feature = "std", serde(default, skip_serializing_if = "is_zero"))]
    pub washout: f64,
}

#[cfg(feature = "std")]
#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl AdaptiveConfig {
    /// §5.3: poles from s = -20 / -60 (with T = 5 ms), RLS (0.8, 20 I, reset above 50), 50 N m excitation, centred pairing.
    pub fn bodur_sezer_1993() -> AdaptiveConfig {
        let rls = RlsConfig::bodur_sezer_1993();
        AdaptiveConfig {
            slow: Pole::bodur_sezer_slow(),
            fast: Pole::bodur_sezer_fast(),
            forgetting: rls.forgetting,
            p0: rls.p0,
            reset_above: 50.0,
            pairing: Pairing::Centred,
            excitation: Some(Excitation::bodur_sezer_1993().amplitude),
            robust: RobustEstimation::default(),
            washout: 0.0,
        }
    }

    /// The estimator (4.5)-(4.6): the paper's form, reset when a diagonal element of `P` exceeds
    /// `reset_above`.
    pub fn rls(&self) -> RlsConfig {
        RlsConfig {
            forgetting: self.forgetting,
            p0: self.p0,
            reset: flexarm_estimation::ResetRule::DiagonalAbove(self.reset_above),
            form: flexarm_estimation::RlsForm::BodurSezer,
        }
    }

    /// The persistent excitation, if any.
    pub fn excitation(&self) -> Option<Excitation> {
        self.excitation.map(|amplitude| Excitation { amplitude })
    }
}

#[cfg(test)]
mod tests;
