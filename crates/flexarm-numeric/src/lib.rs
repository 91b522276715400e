//! The numeric vocabulary shared by flexarm's numerical crates: the scalar bound [`Real`], the
//! constant helper [`lit`], and one allocation-free dense LU with partial pivoting, [`Lu`].
//!
//! `#![no_std]` (with `alloc` for construction), nalgebra only: it sits below every other layer,
//! so that the estimator, the dynamics, the gain design and the controllers speak one dialect.

#![no_std]
#![allow(non_snake_case)]

extern crate alloc;

mod lu;

pub use lu::{Lu, one_norm};

use nalgebra::RealField;

/// The scalar bound of flexarm's numerical core: `nalgebra::RealField + Copy` (f64, f32, the
/// counting scalar of `flexarm-opcount`, dual numbers).
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// Widens a value of the scalar `T` to f64 (NaN when it does not convert). In f64 it is the
/// value itself, without nalgebra's generic `try_convert` (which costs a few ns per call there).
#[inline(always)]
pub fn to_f64<T: Real>(v: T) -> f64 {
    if let Some(x) = (&v as &dyn core::any::Any).downcast_ref::<f64>() {
        return *x;
    }
    nalgebra::try_convert::<T, f64>(v).unwrap_or(f64::NAN)
}

/// A literal: converts the `f64` constant `x` to the scalar `T` (named so that it cannot be
/// mistaken for the paper's `c`, the bias vector).
#[inline(always)]
pub fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}
