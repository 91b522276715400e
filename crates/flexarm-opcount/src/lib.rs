#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! A counting scalar: [`Counted`] wraps `f64`, implements nalgebra's `RealField`, and counts every
//! arithmetic operation it performs, so that generic numerical code (dynamics, timescale,
//! estimation, control) runs unchanged and reports its operation count, as the paper's Tables 1-2 do.
//!
//! Counted: additions (and subtractions), multiplications, divisions (including reciprocals),
//! square roots, and transcendental calls (sin, cos, atan2, exp, ln, ...; `sin_cos` counts one call).
//! Not counted: negation, absolute value, comparisons, min/max, copies and conversions.
//! `mul_add` counts one multiplication and one addition.
//!
//! The counter is thread-local and exact: [`measure`] resets it, runs a closure and returns the counts.
//!
//! Beside it, [`Dual`]: a forward-mode dual number, the same kind of drop-in scalar, that carries
//! one exact directional derivative (for linearisations such as Fu's F(0) and G(0), 5.8-36/37).

#![allow(clippy::should_implement_trait)]
// The operator impls count operations (`c.add += 1` inside `Mul` etc.), which clippy finds suspicious.
#![allow(clippy::suspicious_arithmetic_impl)]

mod dual;
pub use dual::Dual;

use approx::{AbsDiffEq, RelativeEq, UlpsEq};
use num_traits::{FromPrimitive, Num, One, Signed, Zero};
use simba::scalar::{ComplexField, Field, RealField, SubsetOf};
use simba::simd::SimdValue;
use std::cell::Cell;
use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// Operation counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Ops {
    /// Additions and subtractions.
    pub add: u64,
    /// Multiplications.
    pub mul: u64,
    /// Divisions and reciprocals.
    pub div: u64,
    /// Square roots.
    pub sqrt: u64,
    /// Transcendental function calls.
    pub transcendental: u64,
}

impl Ops {
    /// Multiplications and divisions together (the paper's tables count divisions as multiplications).
    pub fn mul_div(&self) -> u64 {
        self.mul + self.div
    }
}

impl std::ops::Sub for Ops {
    type Output = Ops;
    fn sub(self, o: Ops) -> Ops {
        Ops {
            add: self.add - o.add,
            mul: self.mul - o.mul,
            div: self.div - o.div,
            sqrt: self.sqrt - o.sqrt,
            transcendental: self.transcendental - o.transcendental,
        }
    }
}

thread_local! {
    static OPS: Cell<Ops> = const { Cell::new(Ops { add: 0, mul: 0, div: 0, sqrt: 0, transcendental: 0 }) };
}

#[inline]
fn bump(f: impl FnOnce(&mut Ops)) {
    OPS.with(|c| {
        let mut o = c.get();
        f(&mut o);
        c.set(o);
    });
}

/// The counts so far on this thread.
pub fn read() -> Ops {
    OPS.with(|c| c.get())
}

/// Resets this thread's counter.
pub fn reset() {
    OPS.with(|c| c.set(Ops::default()));
}

/// Runs `f` and returns the operations it performed on this thread.
pub fn measure<R>(f: impl FnOnce() -> R) -> (Ops, R) {
    let before = read();
    let r = f();
    (read() - before, r)
}

/// An `f64` that counts its arithmetic.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
pub struct Counted(pub f64);

impl fmt::Display for Counted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

macro_rules! binop {
    ($Tr:ident, $f:ident, $TrA:ident, $fa:ident, $op:tt, $field:ident) => {
        impl $Tr for Counted {
            type Output = Counted;
            #[inline]
            fn $f(self, o: Counted) -> Counted {
                bump(|c| c.$field += 1);
                Counted(self.0 $op o.0)
            }
        }
        impl $TrA for Counted {
            #[inline]
            fn $fa(&mut self, o: Counted) {
                *self = *self $op o;
            }
        }
    };
}
binop!(Add, add, AddAssign, add_assign, +, add);
binop!(Sub, sub, SubAssign, sub_assign, -, add);
binop!(Mul, mul, MulAssign, mul_assign, *, mul);
binop!(Div, div, DivAssign, div_assign, /, div);
binop!(Rem, rem, RemAssign, rem_assign, %, div);

impl Neg for Counted {
    type Output = Counted;
    #[inline]
    fn neg(self) -> Counted {
        Counted(-self.0)
    }
}

impl Zero for Counted {
    fn zero() -> Counted {
        Counted(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}
impl One for Counted {
    fn one() -> Counted {
        Counted(1.0)
    }
}
impl Num for Counted {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, r: u32) -> Result<Counted, Self::FromStrRadixErr> {
        f64::from_str_radix(s, r).map(Counted)
    }
}
impl Signed for Counted {
    fn abs(&self) -> Counted {
        Counted(self.0.abs())
    }
    fn abs_sub(&self, o: &Counted) -> Counted {
        bump(|c| c.add += 1);
        Counted((self.0 - o.0).max(0.0))
    }
    fn signum(&self) -> Counted {
        Counted(self.0.signum())
    }
    fn is_positive(&self) -> bool {
        self.0 > 0.0
    }
    fn is_negative(&self) -> bool {
        self.0 < 0.0
    }
}
impl FromPrimitive for Counted {
    fn from_i64(n: i64) -> Option<Counted> {
        Some(Counted(n as f64))
    }
    fn from_u64(n: u64) -> Option<Counted> {
        Some(Counted(n as f64))
    }
    fn from_f64(n: f64) -> Option<Counted> {
        Some(Counted(n))
    }
}

impl AbsDiffEq for Counted {
    type Epsilon = Counted;
    fn default_epsilon() -> Counted {
        Counted(f64::EPSILON)
    }
    fn abs_diff_eq(&self, o: &Counted, e: Counted) -> bool {
        self.0.abs_diff_eq(&o.0, e.0)
    }
}
impl RelativeEq for Counted {
    fn default_max_relative() -> Counted {
        Counted(f64::default_max_relative())
    }
    fn relative_eq(&self, o: &Counted, e: Counted, m: Counted) -> bool {
        self.0.relative_eq(&o.0, e.0, m.0)
    }
}
impl UlpsEq for Counted {
    fn default_max_ulps() -> u32 {
        f64::default_max_ulps()
    }
    fn ulps_eq(&self, o: &Counted, e: Counted, m: u32) -> bool {
        self.0.ulps_eq(&o.0, e.0, m)
    }
}

// The trait requires these two `unsafe fn`s; ours are safe (one lane, no indexing).
#[allow(unsafe_code)]
impl SimdValue for Counted {
    const LANES: usize = 1;
    type Element = Counted;
    type SimdBool = bool;
    fn splat(v: Counted) -> Counted {
        v
    }
    fn extract(&self, _: usize) -> Counted {
        *self
    }
    unsafe fn extract_unchecked(&self, _: usize) -> Counted {
        *self
    }
    fn replace(&mut self, _: usize, v: Counted) {
        *self = v
    }
    unsafe fn replace_unchecked(&mut self, _: usize, v: Counted) {
        *self = v
    }
    fn select(self, cond: bool, other: Counted) -> Counted {
        if cond { self } else { other }
    }
}

impl Field for Counted {}

impl SubsetOf<Counted> for Counted {
    fn to_superset(&self) -> Counted {
        *self
    }
    fn from_superset_unchecked(e: &Counted) -> Counted {
        *e
    }
    fn is_in_subset(_: &Counted) -> bool {
        true
    }
}
impl SubsetOf<Counted> for f64 {
    fn to_superset(&self) -> Counted {
        Counted(*self)
    }
    fn from_superset_unchecked(e: &Counted) -> f64 {
        e.0
    }
    fn is_in_subset(_: &Counted) -> bool {
        true
    }
}
impl SubsetOf<Counted> for f32 {
    fn to_superset(&self) -> Counted {
        Counted(*self as f64)
    }
    fn from_superset_unchecked(e: &Counted) -> f32 {
        e.0 as f32
    }
    fn is_in_subset(_: &Counted) -> bool {
        true
    }
}

macro_rules! transcendental {
    ($($f:ident),*) => {$(
        #[inline]
        fn $f(self) -> Counted {
            bump(|c| c.transcendental += 1);
            Counted(self.0.$f())
        }
    )*};
}
macro_rules! uncounted {
    ($($f:ident),*) => {$(
        #[inline]
        fn $f(self) -> Counted {
            Counted(self.0.$f())
        }
    )*};
}

impl ComplexField for Counted {
    type RealField = Counted;
    fn from_real(re: Counted) -> Counted {
        re
    }
    fn real(self) -> Counted {
        self
    }
    fn imaginary(self) -> Counted {
        Counted(0.0)
    }
    fn modulus(self) -> Counted {
        Counted(self.0.abs())
    }
    fn modulus_squared(self) -> Counted {
        self * self
    }
    fn argument(self) -> Counted {
        Counted(if self.0 >= 0.0 { 0.0 } else { std::f64::consts::PI })
    }
    fn norm1(self) -> Counted {
        Counted(self.0.abs())
    }
    fn scale(self, f: Counted) -> Counted {
        self * f
    }
    fn unscale(self, f: Counted) -> Counted {
        self / f
    }
    uncounted!(floor, ceil, round, trunc);
    fn fract(self) -> Counted {
        bump(|c| c.add += 1);
        Counted(self.0.fract())
    }
    fn mul_add(self, a: Counted, b: Counted) -> Counted {
        bump(|c| {
            c.mul += 1;
            c.add += 1
        });
        Counted(self.0 * a.0 + b.0)
    }
    fn abs(self) -> Counted {
        Counted(self.0.abs())
    }
    fn hypot(self, o: Counted) -> Counted {
        bump(|c| {
            c.mul += 2;
            c.add += 1;
            c.sqrt += 1
        });
        Counted(self.0.hypot(o.0))
    }
    fn recip(self) -> Counted {
        bump(|c| c.div += 1);
        Counted(1.0 / self.0)
    }
    fn conjugate(self) -> Counted {
        self
    }
    transcendental!(
        sin, cos, tan, asin, acos, atan, sinh, cosh, tanh, asinh, acosh, atanh, log2, log10, ln, ln_1p, exp, exp2,
        exp_m1, cbrt
    );
    fn sin_cos(self) -> (Counted, Counted) {
        bump(|c| c.transcendental += 1);
        let (s, c) = self.0.sin_cos();
        (Counted(s), Counted(c))
    }
    fn log(self, base: Counted) -> Counted {
        bump(|c| c.transcendental += 1);
        Counted(self.0.log(base.0))
    }
    fn sqrt(self) -> Counted {
        bump(|c| c.sqrt += 1);
        Counted(self.0.sqrt())
    }
    fn try_sqrt(self) -> Option<Counted> {
        if self.0 >= 0.0 { Some(self.sqrt()) } else { None }
    }
    fn powi(self, n: i32) -> Counted {
        bump(|c| c.mul += (n.unsigned_abs() as u64).saturating_sub(1));
        Counted(self.0.powi(n))
    }
    fn powf(self, n: Counted) -> Counted {
        bump(|c| c.transcendental += 1);
        Counted(self.0.powf(n.0))
    }
    fn powc(self, n: Counted) -> Counted {
        self.powf(n)
    }
    fn is_finite(&self) -> bool {
        self.0.is_finite()
    }
}

impl RealField for Counted {
    fn is_sign_positive(&self) -> bool {
        self.0.is_sign_positive()
    }
    fn is_sign_negative(&self) -> bool {
        self.0.is_sign_negative()
    }
    fn copysign(self, s: Counted) -> Counted {
        Counted(self.0.copysign(s.0))
    }
    fn max(self, o: Counted) -> Counted {
        Counted(self.0.max(o.0))
    }
    fn min(self, o: Counted) -> Counted {
        Counted(self.0.min(o.0))
    }
    fn clamp(self, lo: Counted, hi: Counted) -> Counted {
        Counted(self.0.clamp(lo.0, hi.0))
    }
    fn atan2(self, o: Counted) -> Counted {
        bump(|c| c.transcendental += 1);
        Counted(self.0.atan2(o.0))
    }
    fn min_value() -> Option<Counted> {
        Some(Counted(f64::MIN))
    }
    fn max_value() -> Option<Counted> {
        Some(Counted(f64::MAX))
    }
    fn pi() -> Counted {
        Counted(std::f64::consts::PI)
    }
    fn two_pi() -> Counted {
        Counted(std::f64::consts::TAU)
    }
    fn frac_pi_2() -> Counted {
        Counted(std::f64::consts::FRAC_PI_2)
    }
    fn frac_pi_3() -> Counted {
        Counted(std::f64::consts::FRAC_PI_3)
    }
    fn frac_pi_4() -> Counted {
        Counted(std::f64::consts::FRAC_PI_4)
    }
    fn frac_pi_6() -> Counted {
        Counted(std::f64::consts::FRAC_PI_6)
    }
    fn frac_pi_8() -> Counted {
        Counted(std::f64::consts::FRAC_PI_8)
    }
    fn frac_1_pi() -> Counted {
        Counted(std::f64::consts::FRAC_1_PI)
    }
    fn frac_2_pi() -> Counted {
        Counted(std::f64::consts::FRAC_2_PI)
    }
    fn frac_2_sqrt_pi() -> Counted {
        Counted(std::f64::consts::FRAC_2_SQRT_PI)
    }
    fn e() -> Counted {
        Counted(std::f64::consts::E)
    }
    fn log2_e() -> Counted {
        Counted(std::f64::consts::LOG2_E)
    }
    fn log10_e() -> Counted {
        Counted(std::f64::consts::LOG10_E)
    }
    fn ln_2() -> Counted {
        Counted(std::f64::consts::LN_2)
    }
    fn ln_10() -> Counted {
        Counted(std::f64::consts::LN_10)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector, Matrix3};

    fn c(x: f64) -> Counted {
        Counted(x)
    }

    #[test]
    fn dot_product_of_length_k() {
        for k in 1..10 {
            let a = DVector::from_fn(k, |i, _| c(i as f64 + 1.0));
            let b = DVector::from_fn(k, |i, _| c(2.0 * i as f64 - 3.0));
            let (ops, d) = measure(|| {
                let mut s = a[0] * b[0];
                for i in 1..k {
                    s += a[i] * b[i];
                }
                s
            });
            assert_eq!((ops.mul, ops.add), (k as u64, k as u64 - 1));
            assert_eq!(d.0, (0..k).map(|i| (i as f64 + 1.0) * (2.0 * i as f64 - 3.0)).sum::<f64>());
        }
    }

    #[test]
    fn matrix_3x3_product() {
        let a = Matrix3::from_fn(|i, j| c((i * 3 + j) as f64));
        let b = Matrix3::from_fn(|i, j| c((i + j) as f64 - 1.0));
        // The textbook product: 9 dot products of length 3, 27 multiplications and 18 additions.
        let (ops, p) =
            measure(|| Matrix3::from_fn(|i, j| a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)]));
        assert_eq!((ops.mul, ops.add), (27, 18));
        let expect =
            Matrix3::from_fn(|i, j| (0..3).map(|k| ((i * 3 + k) as f64) * ((k + j) as f64 - 1.0)).sum::<f64>());
        assert_eq!(p.map(|v| v.0), expect);
        // nalgebra's generic kernel (gemm with alpha and beta) does more for a non-native scalar:
        // pin what it does so that a change shows up in the operation-count tables.
        let (ops_na, p_na) = measure(|| a * b);
        assert_eq!(p_na, p);
        assert_eq!((ops_na.mul, ops_na.add), (72, 18), "nalgebra's Matrix3 product: {ops_na:?}");
    }

    #[test]
    fn cholesky_of_size_k() {
        for k in 1..7 {
            let m =
                DMatrix::from_fn(k, k, |i, j| c(if i == j { k as f64 + 1.0 } else { 1.0 / (1.0 + (i + j) as f64) }));
            let (ops, ch) = measure(|| m.clone().cholesky());
            assert!(ch.is_some());
            // k square roots; the multiplications are the k^3/6 leading term plus lower order.
            assert_eq!(ops.sqrt, k as u64, "{ops:?}");
            // At least the (k^3 - k)/6 multiplications of the textbook algorithm, at most a k^2 overhead.
            let (lo, hi) = (((k * k * k - k) / 6) as u64, (k * k * k / 6 + 3 * k * k) as u64);
            assert!(ops.mul_div() >= lo && ops.mul_div() <= hi, "k = {k}: {ops:?}");
        }
    }

    #[test]
    fn transcendental_and_conversions() {
        let (ops, _) = measure(|| {
            let x = c(0.3);
            let _ = x.sin_cos();
            let _ = x.atan2(c(1.0));
            let _: Counted = nalgebra::convert(2.5f64);
            -x
        });
        assert_eq!(ops, Ops { transcendental: 2, ..Ops::default() });
    }
}
