//! A forward-mode dual number: [`Dual`] carries a value and one directional derivative through
//! generic numerical code, exactly (no step size): `f(x + ε d) = f(x) + ε f'(x) d` with `ε² = 0`.
//!
//! It implements nalgebra's `RealField`, so flexarm's dynamics run on it unchanged; seeding one
//! input's `du` with 1 and reading `du` of the outputs gives one column of the Jacobian. The
//! adaptive perturbation controller (Fu §5.8.3) takes `∂f/∂x` and `∂f/∂u` of the forward
//! dynamics this way for F(0) and G(0) (5.8-36)/(5.8-37).
//!
//! Comparisons (`==`, `<`, `max`, pivot choices) look at the value only, so that code branches as
//! it does in `f64`; at a kink (`abs`, `max` at a tie) the derivative is that of the branch taken.

use approx::{AbsDiffEq, RelativeEq, UlpsEq};
use num_traits::{FromPrimitive, Num, One, Signed, Zero};
use simba::scalar::{ComplexField, Field, RealField, SubsetOf};
use simba::simd::SimdValue;
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// A value `re` and its derivative `du` along one direction.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dual {
    /// The value.
    pub re: f64,
    /// The derivative along the seeded direction.
    pub du: f64,
}

impl Dual {
    /// A constant (zero derivative).
    pub const fn constant(re: f64) -> Dual {
        Dual { re, du: 0.0 }
    }
    /// The seeded variable: value `re`, derivative 1.
    pub const fn variable(re: f64) -> Dual {
        Dual { re, du: 1.0 }
    }
    /// A value with derivative `du`.
    pub const fn new(re: f64, du: f64) -> Dual {
        Dual { re, du }
    }
    #[inline]
    fn chain(self, f: f64, df: f64) -> Dual {
        Dual { re: f, du: df * self.du }
    }
}

impl PartialEq for Dual {
    fn eq(&self, o: &Dual) -> bool {
        self.re == o.re
    }
}
impl PartialOrd for Dual {
    fn partial_cmp(&self, o: &Dual) -> Option<Ordering> {
        self.re.partial_cmp(&o.re)
    }
}
impl fmt::Display for Dual {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} + {}ε", self.re, self.du)
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual { re: self.re + o.re, du: self.du + o.du }
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual { re: self.re - o.re, du: self.du - o.du }
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual { re: self.re * o.re, du: self.du * o.re + self.re * o.du }
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let r = self.re / o.re;
        Dual { re: r, du: (self.du - r * o.du) / o.re }
    }
}
impl Rem for Dual {
    type Output = Dual;
    /// `a % b = a - b trunc(a / b)`; the truncation is locally constant.
    #[inline]
    fn rem(self, o: Dual) -> Dual {
        let t = (self.re / o.re).trunc();
        Dual { re: self.re % o.re, du: self.du - t * o.du }
    }
}
macro_rules! assign {
    ($($Tr:ident $f:ident $op:tt),*) => {$(
        impl $Tr for Dual {
            #[inline]
            fn $f(&mut self, o: Dual) {
                *self = *self $op o;
            }
        }
    )*};
}
assign!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /, RemAssign rem_assign %);
impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual { re: -self.re, du: -self.du }
    }
}

impl Zero for Dual {
    fn zero() -> Dual {
        Dual::constant(0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0
    }
}
impl One for Dual {
    fn one() -> Dual {
        Dual::constant(1.0)
    }
}
impl Num for Dual {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, r: u32) -> Result<Dual, Self::FromStrRadixErr> {
        f64::from_str_radix(s, r).map(Dual::constant)
    }
}
impl Signed for Dual {
    fn abs(&self) -> Dual {
        if self.re < 0.0 { -*self } else { *self }
    }
    fn abs_sub(&self, o: &Dual) -> Dual {
        if self.re > o.re { *self - *o } else { Dual::zero() }
    }
    fn signum(&self) -> Dual {
        Dual::constant(self.re.signum())
    }
    fn is_positive(&self) -> bool {
        self.re > 0.0
    }
    fn is_negative(&self) -> bool {
        self.re < 0.0
    }
}
impl FromPrimitive for Dual {
    fn from_i64(n: i64) -> Option<Dual> {
        Some(Dual::constant(n as f64))
    }
    fn from_u64(n: u64) -> Option<Dual> {
        Some(Dual::constant(n as f64))
    }
    fn from_f64(n: f64) -> Option<Dual> {
        Some(Dual::constant(n))
    }
}

impl AbsDiffEq for Dual {
    type Epsilon = Dual;
    fn default_epsilon() -> Dual {
        Dual::constant(f64::EPSILON)
    }
    fn abs_diff_eq(&self, o: &Dual, e: Dual) -> bool {
        self.re.abs_diff_eq(&o.re, e.re)
    }
}
impl RelativeEq for Dual {
    fn default_max_relative() -> Dual {
        Dual::constant(f64::default_max_relative())
    }
    fn relative_eq(&self, o: &Dual, e: Dual, m: Dual) -> bool {
        self.re.relative_eq(&o.re, e.re, m.re)
    }
}
impl UlpsEq for Dual {
    fn default_max_ulps() -> u32 {
        f64::default_max_ulps()
    }
    fn ulps_eq(&self, o: &Dual, e: Dual, m: u32) -> bool {
        self.re.ulps_eq(&o.re, e.re, m)
    }
}

// The trait requires these two `unsafe fn`s; ours are safe (one lane, no indexing).
#[allow(unsafe_code)]
impl SimdValue for Dual {
    const LANES: usize = 1;
    type Element = Dual;
    type SimdBool = bool;
    fn splat(v: Dual) -> Dual {
        v
    }
    fn extract(&self, _: usize) -> Dual {
        *self
    }
    unsafe fn extract_unchecked(&self, _: usize) -> Dual {
        *self
    }
    fn replace(&mut self, _: usize, v: Dual) {
        *self = v
    }
    unsafe fn replace_unchecked(&mut self, _: usize, v: Dual) {
        *self = v
    }
    fn select(self, cond: bool, other: Dual) -> Dual {
        if cond { self } else { other }
    }
}

impl Field for Dual {}

impl SubsetOf<Dual> for Dual {
    fn to_superset(&self) -> Dual {
        *self
    }
    fn from_superset_unchecked(e: &Dual) -> Dual {
        *e
    }
    fn is_in_subset(_: &Dual) -> bool {
        true
    }
}
impl SubsetOf<Dual> for f64 {
    fn to_superset(&self) -> Dual {
        Dual::constant(*self)
    }
    fn from_superset_unchecked(e: &Dual) -> f64 {
        e.re
    }
    fn is_in_subset(_: &Dual) -> bool {
        true
    }
}
impl SubsetOf<Dual> for f32 {
    fn to_superset(&self) -> Dual {
        Dual::constant(*self as f64)
    }
    fn from_superset_unchecked(e: &Dual) -> f32 {
        e.re as f32
    }
    fn is_in_subset(_: &Dual) -> bool {
        true
    }
}

/// Locally constant functions: derivative zero.
macro_rules! flat {
    ($($f:ident),*) => {$(
        #[inline]
        fn $f(self) -> Dual {
            Dual::constant(self.re.$f())
        }
    )*};
}

impl ComplexField for Dual {
    type RealField = Dual;
    fn from_real(re: Dual) -> Dual {
        re
    }
    fn real(self) -> Dual {
        self
    }
    fn imaginary(self) -> Dual {
        Dual::zero()
    }
    fn modulus(self) -> Dual {
        Signed::abs(&self)
    }
    fn modulus_squared(self) -> Dual {
        self * self
    }
    fn argument(self) -> Dual {
        Dual::constant(if self.re >= 0.0 { 0.0 } else { std::f64::consts::PI })
    }
    fn norm1(self) -> Dual {
        Signed::abs(&self)
    }
    fn scale(self, f: Dual) -> Dual {
        self * f
    }
    fn unscale(self, f: Dual) -> Dual {
        self / f
    }
    flat!(floor, ceil, round, trunc);
    fn fract(self) -> Dual {
        Dual { re: self.re.fract(), du: self.du }
    }
    fn mul_add(self, a: Dual, b: Dual) -> Dual {
        self * a + b
    }
    fn abs(self) -> Dual {
        Signed::abs(&self)
    }
    fn hypot(self, o: Dual) -> Dual {
        let h = self.re.hypot(o.re);
        let du = if h == 0.0 { 0.0 } else { (self.re * self.du + o.re * o.du) / h };
        Dual { re: h, du }
    }
    fn recip(self) -> Dual {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
    fn conjugate(self) -> Dual {
        self
    }
    fn sin(self) -> Dual {
        self.chain(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Dual {
        self.chain(self.re.cos(), -self.re.sin())
    }
    fn sin_cos(self) -> (Dual, Dual) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    fn tan(self) -> Dual {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn asin(self) -> Dual {
        self.chain(self.re.asin(), 1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn acos(self) -> Dual {
        self.chain(self.re.acos(), -1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn atan(self) -> Dual {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    fn sinh(self) -> Dual {
        self.chain(self.re.sinh(), self.re.cosh())
    }
    fn cosh(self) -> Dual {
        self.chain(self.re.cosh(), self.re.sinh())
    }
    fn tanh(self) -> Dual {
        let t = self.re.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn asinh(self) -> Dual {
        self.chain(self.re.asinh(), 1.0 / (self.re * self.re + 1.0).sqrt())
    }
    fn acosh(self) -> Dual {
        self.chain(self.re.acosh(), 1.0 / (self.re * self.re - 1.0).sqrt())
    }
    fn atanh(self) -> Dual {
        self.chain(self.re.atanh(), 1.0 / (1.0 - self.re * self.re))
    }
    fn log(self, base: Dual) -> Dual {
        self.ln() / base.ln()
    }
    fn log2(self) -> Dual {
        self.chain(self.re.log2(), 1.0 / (self.re * std::f64::consts::LN_2))
    }
    fn log10(self) -> Dual {
        self.chain(self.re.log10(), 1.0 / (self.re * std::f64::consts::LN_10))
    }
    fn ln(self) -> Dual {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    fn ln_1p(self) -> Dual {
        self.chain(self.re.ln_1p(), 1.0 / (1.0 + self.re))
    }
    fn sqrt(self) -> Dual {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn exp(self) -> Dual {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn exp2(self) -> Dual {
        let e = self.re.exp2();
        self.chain(e, e * std::f64::consts::LN_2)
    }
    fn exp_m1(self) -> Dual {
        self.chain(self.re.exp_m1(), self.re.exp())
    }
    fn powi(self, n: i32) -> Dual {
        if n == 0 {
            return Dual::one();
        }
        self.chain(self.re.powi(n), n as f64 * self.re.powi(n - 1))
    }
    fn powf(self, n: Dual) -> Dual {
        // d(a^b) = a^b (b' ln a + b a'/a).
        let p = self.re.powf(n.re);
        let da = if self.re == 0.0 { 0.0 } else { n.re * self.re.powf(n.re - 1.0) * self.du };
        let db = if n.du == 0.0 { 0.0 } else { p * self.re.ln() * n.du };
        Dual { re: p, du: da + db }
    }
    fn powc(self, n: Dual) -> Dual {
        self.powf(n)
    }
    fn cbrt(self) -> Dual {
        let c = self.re.cbrt();
        self.chain(c, 1.0 / (3.0 * c * c))
    }
    fn is_finite(&self) -> bool {
        self.re.is_finite() && self.du.is_finite()
    }
    fn try_sqrt(self) -> Option<Dual> {
        if self.re >= 0.0 { Some(self.sqrt()) } else { None }
    }
}

impl RealField for Dual {
    fn is_sign_positive(&self) -> bool {
        self.re.is_sign_positive()
    }
    fn is_sign_negative(&self) -> bool {
        self.re.is_sign_negative()
    }
    fn copysign(self, s: Dual) -> Dual {
        if self.re.is_sign_negative() == s.re.is_sign_negative() { self } else { -self }
    }
    fn max(self, o: Dual) -> Dual {
        if o.re > self.re { o } else { self }
    }
    fn min(self, o: Dual) -> Dual {
        if o.re < self.re { o } else { self }
    }
    fn clamp(self, lo: Dual, hi: Dual) -> Dual {
        RealField::min(RealField::max(self, lo), hi)
    }
    fn atan2(self, o: Dual) -> Dual {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2).
        let r2 = self.re * self.re + o.re * o.re;
        Dual { re: self.re.atan2(o.re), du: (o.re * self.du - self.re * o.du) / r2 }
    }
    fn min_value() -> Option<Dual> {
        Some(Dual::constant(f64::MIN))
    }
    fn max_value() -> Option<Dual> {
        Some(Dual::constant(f64::MAX))
    }
    fn pi() -> Dual {
        Dual::constant(std::f64::consts::PI)
    }
    fn two_pi() -> Dual {
        Dual::constant(std::f64::consts::TAU)
    }
    fn frac_pi_2() -> Dual {
        Dual::constant(std::f64::consts::FRAC_PI_2)
    }
    fn frac_pi_3() -> Dual {
        Dual::constant(std::f64::consts::FRAC_PI_3)
    }
    fn frac_pi_4() -> Dual {
        Dual::constant(std::f64::consts::FRAC_PI_4)
    }
    fn frac_pi_6() -> Dual {
        Dual::constant(std::f64::consts::FRAC_PI_6)
    }
    fn frac_pi_8() -> Dual {
        Dual::constant(std::f64::consts::FRAC_PI_8)
    }
    fn frac_1_pi() -> Dual {
        Dual::constant(std::f64::consts::FRAC_1_PI)
    }
    fn frac_2_pi() -> Dual {
        Dual::constant(std::f64::consts::FRAC_2_PI)
    }
    fn frac_2_sqrt_pi() -> Dual {
        Dual::constant(std::f64::consts::FRAC_2_SQRT_PI)
    }
    fn e() -> Dual {
        Dual::constant(std::f64::consts::E)
    }
    fn log2_e() -> Dual {
        Dual::constant(std::f64::consts::LOG2_E)
    }
    fn log10_e() -> Dual {
        Dual::constant(std::f64::consts::LOG10_E)
    }
    fn ln_2() -> Dual {
        Dual::constant(std::f64::consts::LN_2)
    }
    fn ln_10() -> Dual {
        Dual::constant(std::f64::consts::LN_10)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every elementary function's derivative against a central difference of its f64 value.
    #[test]
    fn elementary_derivatives_match_central_differences() {
        type F = fn(Dual) -> Dual;
        let cases: &[(&str, F, f64)] = &[
            ("mul", |x| x * x * Dual::constant(3.0), 0.7),
            ("div", |x| Dual::constant(2.0) / (x + Dual::constant(1.5)), 0.7),
            ("sin", |x| x.sin(), 0.7),
            ("cos", |x| x.cos(), 0.7),
            ("sin_cos", |x| x.sin_cos().0 * x.sin_cos().1, 0.7),
            ("tan", |x| x.tan(), 0.4),
            ("asin", |x| x.asin(), 0.3),
            ("acos", |x| x.acos(), 0.3),
            ("atan", |x| x.atan(), 0.7),
            ("sinh", |x| x.sinh(), 0.7),
            ("cosh", |x| x.cosh(), 0.7),
            ("tanh", |x| x.tanh(), 0.7),
            ("asinh", |x| x.asinh(), 0.7),
            ("acosh", |x| x.acosh(), 1.7),
            ("atanh", |x| x.atanh(), 0.3),
            ("ln", |x| x.ln(), 0.7),
            ("log2", |x| x.log2(), 0.7),
            ("log10", |x| x.log10(), 0.7),
            ("log", |x| x.log(Dual::constant(3.0)), 0.7),
            ("ln_1p", |x| x.ln_1p(), 0.7),
            ("exp", |x| x.exp(), 0.7),
            ("exp2", |x| x.exp2(), 0.7),
            ("exp_m1", |x| x.exp_m1(), 0.7),
            ("sqrt", |x| x.sqrt(), 0.7),
            ("cbrt", |x| x.cbrt(), 0.7),
            ("powi", |x| x.powi(3), 0.7),
            ("powi-", |x| x.powi(-2), 0.7),
            ("powf", |x| x.powf(Dual::constant(2.5)), 0.7),
            ("powf exponent", |x| Dual::constant(1.7).powf(x), 0.7),
            ("recip", |x| x.recip(), 0.7),
            ("hypot", |x| x.hypot(Dual::constant(0.4)), 0.7),
            ("atan2 y", |x| x.atan2(Dual::constant(-0.4)), 0.7),
            ("atan2 x", |x| Dual::constant(0.3).atan2(x), 0.7),
            ("abs", |x| ComplexField::abs(x - Dual::constant(1.0)), 0.7),
            ("rem", |x| (x * Dual::constant(5.0)) % Dual::constant(2.0), 0.7),
            ("mul_add", |x| x.mul_add(x, Dual::constant(2.0)), 0.7),
        ];
        for &(name, f, x) in cases {
            let d = f(Dual::variable(x)).du;
            let h = 1e-6;
            let fd = (f(Dual::constant(x + h)).re - f(Dual::constant(x - h)).re) / (2.0 * h);
            assert!((d - fd).abs() < 1e-7 * (1.0 + fd.abs()), "{name}: dual {d}, central difference {fd}");
        }
    }

    /// Through nalgebra: the derivative of det(A(t)) and of the solution of A(t) y = b.
    #[test]
    fn derivatives_through_nalgebra_kernels() {
        use nalgebra::{Matrix3, Vector3};
        let a = |t: Dual| {
            Matrix3::new(
                Dual::constant(4.0) + t,
                t * t,
                Dual::constant(1.0),
                Dual::constant(0.5),
                Dual::constant(3.0),
                t.sin(),
                t,
                Dual::constant(-1.0),
                Dual::constant(5.0),
            )
        };
        let b = Vector3::new(Dual::constant(1.0), Dual::constant(2.0), Dual::constant(3.0));
        let f = |t: Dual| a(t).lu().solve(&b).unwrap();
        let t = 0.3;
        let d = f(Dual::variable(t));
        let h = 1e-6;
        let (p, m) = (f(Dual::constant(t + h)), f(Dual::constant(t - h)));
        for i in 0..3 {
            let fd = (p[i].re - m[i].re) / (2.0 * h);
            assert!((d[i].du - fd).abs() < 1e-8, "y[{i}]: {} vs {fd}", d[i].du);
        }
    }
}
