#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! The two-time-scale decomposition of the discrete cartesian model, Bodur & Sezer (1993) §3 and Appendix.
//!
//! The discrete model (2.7), with `Delta f_k = f_k - f_(k-1)`:
//! `T^-2 A_pp D2p + T^-2 A_pe D2eps + T^-1 B_pp Dp + T^-1 B_pe Deps + c_p = tau`,
//! `T^-2 A_ep D2p + T^-2 A_ee D2eps + K_s eps + T^-1 K_d Deps + c_eps = 0`, with `K_s = T^-2 K'_s`.
//! With `E = A^-1` (3.4) it splits into the slow subsystem (3.2) / (A5) and the fast subsystem
//! (3.3) / (A6), and the quasi-constant deflection (3.5).
//!
//! Gains: slow (3.12) place the `2n` poles of (3.13); fast (3.8) place the `2m` poles of (3.9).
//! For `m < n`, (3.8) is underdetermined and the minimum-norm solution `K = E_ep^T (E_ep E_ep^T)^-1 R`
//! is taken (the smallest fast torques that place the poles); for `m > n` it is generally
//! unsolvable and [`TimescaleError::Underactuated`] is returned.
//!
//! [`analysis`] checks the decomposition ("the validity of this result should be verified", §3):
//! eigenvalues of the closed-loop linearisation of the full discrete model under the composite control.
//!
//! Without the default `std` feature only the gain design ([`slow_gains`], [`fast_gains_from`],
//! [`check_pole`]) is built, `#![no_std]`, for the adaptive controller on an embedded target.

#![cfg_attr(not(feature = "std"), no_std)]
#![allow(non_snake_case)]

extern crate alloc;

#[cfg(feature = "std")]
pub mod analysis;
mod gains;
#[cfg(feature = "std")]
pub mod lti;
#[cfg(feature = "std")]
mod model;
#[cfg(feature = "std")]
pub mod modes;

pub use gains::{FastWorkspace, TimescaleError, check_pole, fast_gains_from, slow_gains};
#[cfg(feature = "std")]
pub use model::*;
