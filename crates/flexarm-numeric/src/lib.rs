#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! The numeric vocabulary shared by flexarm's numerical crates: the scalar bound [`Real`], the
//! constant helper [`lit`], and one allocation-free dense LU with partial pivoting, [`Lu`].
//!
//! `#![no_std]` (with `alloc` for construction), nalgebra only: it sits below every other layer,
//! so that the estimator, the dynamics, the gain design and the controllers speak one dialect.

#![no_std]
#![allow(non_snake_case)]

extern crate alloc;

mod lu;
pub mod rng;

/// Evaluates `$body` (written `|n| expr`) with `n` bound to a literal for the sizes 1 to 6 and to
/// the run-time `$n` above them. Called on `#[inline(always)]` kernels, each small size is
/// compiled with its loops unrolled and its bounds checks folded away: the same source, the same
/// operations in the same order at every size (so the same numbers bit for bit), chosen by one
/// predictable branch. The paper's arm has `n + m = 3`; Table 2's sizes reach 12.
#[macro_export]
macro_rules! small_size {
    ($n:expr, |$v:ident| $body:expr) => {
        $crate::small_size!(@sizes $n, $v, $body, [1, 2, 3, 4, 5, 6])
    };
    (@sizes $n:expr, $v:ident, $body:expr, [$($k:literal),*]) => {
        match $n {
            $($k => {
                let $v = $k;
                $body
            })*
            $v => $body,
        }
    };
}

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
