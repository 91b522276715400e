//! Small fixed-size products written out, shared by the recursions.
//!
//! nalgebra's generic `Matrix3 * Matrix3` and `Matrix3 * Vector3` go through gemm/gemv with
//! `alpha` and `beta`, which the counting scalar sees as extra multiplications (72 instead of
//! 27 for a 3x3 product) and which the optimiser cannot always remove for a generic `T`.

#![allow(non_snake_case)]

use crate::Real;
use nalgebra::{Matrix3, Vector3};

/// `[v]x`, the cross-product matrix.
#[inline(always)]
pub(crate) fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

/// `M v`, written out (nalgebra's generic product scales by alpha and beta).
#[inline(always)]
pub(crate) fn mv<T: Real>(M: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        M[(0, 0)] * v.x + M[(0, 1)] * v.y + M[(0, 2)] * v.z,
        M[(1, 0)] * v.x + M[(1, 1)] * v.y + M[(1, 2)] * v.z,
        M[(2, 0)] * v.x + M[(2, 1)] * v.y + M[(2, 2)] * v.z,
    )
}

/// `M^T v`, written out.
#[inline(always)]
pub(crate) fn mtv<T: Real>(M: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        M[(0, 0)] * v.x + M[(1, 0)] * v.y + M[(2, 0)] * v.z,
        M[(0, 1)] * v.x + M[(1, 1)] * v.y + M[(2, 1)] * v.z,
        M[(0, 2)] * v.x + M[(1, 2)] * v.y + M[(2, 2)] * v.z,
    )
}

/// `a x b`, written out.
#[inline(always)]
pub(crate) fn cross<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// `R M R^T`, written out.
#[inline(always)]
pub(crate) fn rotate<T: Real>(R: &Matrix3<T>, M: &Matrix3<T>) -> Matrix3<T> {
    mm(&mm(R, M), &R.transpose())
}

/// `[r]x M`: each column `r x m_j`.
#[inline(always)]
pub(crate) fn skew_mul<T: Real>(r: &Vector3<T>, M: &Matrix3<T>) -> Matrix3<T> {
    let mut out = Matrix3::zeros();
    for j in 0..3 {
        let c = cross(r, &Vector3::new(M[(0, j)], M[(1, j)], M[(2, j)]));
        out[(0, j)] = c.x;
        out[(1, j)] = c.y;
        out[(2, j)] = c.z;
    }
    out
}

/// `M [r]x = -([r]x M^T)^T`: row i is `m_i x r` for the rows `m_i` of `M`.
#[inline(always)]
pub(crate) fn mul_skew<T: Real>(M: &Matrix3<T>, r: &Vector3<T>) -> Matrix3<T> {
    let mut out = Matrix3::zeros();
    for i in 0..3 {
        let c = cross(&Vector3::new(M[(i, 0)], M[(i, 1)], M[(i, 2)]), r);
        out[(i, 0)] = c.x;
        out[(i, 1)] = c.y;
        out[(i, 2)] = c.z;
    }
    out
}

/// `a b^T`, written out.
#[inline(always)]
pub(crate) fn outer<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Matrix3<T> {
    Matrix3::new(a.x * b.x, a.x * b.y, a.x * b.z, a.y * b.x, a.y * b.y, a.y * b.z, a.z * b.x, a.z * b.y, a.z * b.z)
}

/// `R M R^T` for a symmetric `M`: the product `R M` and then only the upper triangle of the
/// result (45 multiplications instead of 54), mirrored.
#[inline(always)]
pub(crate) fn rotate_sym<T: Real>(R: &Matrix3<T>, M: &Matrix3<T>) -> Matrix3<T> {
    let RM = mm(R, M);
    let e = |a: usize, b: usize| RM[(a, 0)] * R[(b, 0)] + RM[(a, 1)] * R[(b, 1)] + RM[(a, 2)] * R[(b, 2)];
    let (m00, m01, m02, m11, m12, m22) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22)
}

/// `A B`, written out (27 multiplications).
#[inline(always)]
pub(crate) fn mm<T: Real>(A: &Matrix3<T>, B: &Matrix3<T>) -> Matrix3<T> {
    let mut out = Matrix3::zeros();
    for j in 0..3 {
        let c = mv(A, &Vector3::new(B[(0, j)], B[(1, j)], B[(2, j)]));
        out[(0, j)] = c.x;
        out[(1, j)] = c.y;
        out[(2, j)] = c.z;
    }
    out
}
