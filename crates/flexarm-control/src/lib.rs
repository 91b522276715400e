//! Controllers of flexible manipulators, Bodur & Sezer (1993) §§3-5.
//!
//! Every controller implements [`Controller`]: once per sampling period `T` it takes the sample
//! index, the [`Measurement`] `(q_k, delta_k, p_k)` and the [`Desired`] end points, and writes the
//! actuator torque into a buffer it owns. Construction allocates; a step never does.
//!
//! Timing convention. The discrete model (2.7) uses backward differences: the torque `tau_k`
//! held over `[t_(k-1), t_k)` moves the arm from `p_(k-1)` to `p_k`. A controller stepping at
//! sample `k` (measurement `p_k`) therefore computes the paper's `tau_(k+1)`: with the paper's
//! indices shifted by one, `Delta^2 p^d_(k+1)`, `e_k` and `e_(k-1)` enter the law. The error
//! recursions (3.13), (5.5) then hold with the placed poles.
//!
//! Without the default `std` feature the crate is `#![no_std]` and holds only what a real-time
//! target needs: the [`Controller`] trait and its types, [`poles`], and the model-free
//! [`adaptive::AdaptiveCore`] (estimator + laws (4.7)-(4.8)); it allocates at construction only.
//!
//! - [`collocated`]: the rigid-model joint-space law (5.3)-(5.4), optionally with static compensation (§5.2).
//! - [`composite`]: the non-collocated two-time-scale law (3.10) + (3.15) with calculated parameters.
//! - [`adaptive`]: the self-tuning law (4.7) + (4.8) with recursive least squares (§4).
//! - [`poles`]: pole specifications and the mapping `z = 1/(1 - sT)` used in §5.

#![cfg_attr(not(feature = "std"), no_std)]
#![allow(non_snake_case)]

extern crate alloc;

pub mod adaptive;
#[cfg(feature = "std")]
pub mod collocated;
#[cfg(feature = "std")]
pub mod composite;
pub mod poles;

use alloc::string::String;
use alloc::vec::Vec;
pub use flexarm_estimation::Real;
use nalgebra::DVector;

/// What the controller sees at a sample: the paper measures the end point and the deflections.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement<T: Real = f64> {
    /// Actual joint angles `q_k` (n).
    pub q: DVector<T>,
    /// Fictitious-joint deflections `delta_k = eps_k` (m).
    pub delta: DVector<T>,
    /// End point `p_k` in task coordinates.
    pub p: DVector<T>,
}

impl<T: Real> Measurement<T> {
    /// Zero measurement of the right sizes.
    pub fn zeros(n: usize, m: usize, dim: usize) -> Measurement<T> {
        Measurement { q: DVector::zeros(n), delta: DVector::zeros(m), p: DVector::zeros(dim) }
    }
}

/// Desired end points around sample `k`: `p^d_(k+1)`, `p^d_k`, `p^d_(k-1)`.
#[derive(Clone, Copy, Debug)]
pub struct Desired<'a, T: Real = f64> {
    /// `p^d_(k+1)`: where the torque computed now should bring the end point.
    pub next: &'a DVector<T>,
    /// `p^d_k`.
    pub now: &'a DVector<T>,
    /// `p^d_(k-1)`.
    pub prev: &'a DVector<T>,
}

/// What happened in a step, reported as data (hot paths do not return `Result`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// The step could not compute its parameters as designed (a singular Jacobian, an IK failure,
    /// a non-finite measurement) and kept its previous values.
    pub degraded: bool,
    /// The estimator's covariance was reset this step.
    pub estimator_reset: bool,
    /// The estimator rejected this step's data as non-finite.
    pub estimator_rejected: bool,
}

/// A sampled-data controller.
pub trait Controller {
    /// Short name for reports.
    fn name(&self) -> &str;
    /// Returns to the state just after construction (history, estimates).
    fn reset(&mut self);
    /// Computes the torque for the next period; allocation-free.
    fn step(&mut self, k: usize, y: &Measurement<f64>, desired: &Desired<'_, f64>) -> &DVector<f64>;
    /// What happened in the last step.
    fn report(&self) -> StepReport;
    /// Names of the controller's diagnostic values (called once, outside the loop).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Diagnostic values of the last step, in the order of [`Controller::diagnostic_names`] (e.g. estimates).
    fn diagnostics(&self) -> &[f64] {
        &[]
    }
}
