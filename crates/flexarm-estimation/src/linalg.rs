//! Small dense LU with partial pivoting, in place and allocation-free, for the `n x n` solves of the
//! cartesian model, inverse kinematics, the fast gains and the adaptive controller's inversion.

use crate::Real;
use nalgebra::{DMatrix, DVector};

/// Factors `lu` in place (`P A = L U`, unit lower `L`); `perm[i]` is the original row of row `i`.
/// Returns `false` on a zero or non-finite pivot (singular matrix).
pub fn lu_factor<T: Real>(lu: &mut DMatrix<T>, perm: &mut [usize]) -> bool {
    let n = lu.nrows();
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        let mut piv = k;
        for i in k + 1..n {
            if lu[(i, k)].abs() > lu[(piv, k)].abs() {
                piv = i;
            }
        }
        if piv != k {
            lu.swap_rows(k, piv);
            perm.swap(k, piv);
        }
        let d = lu[(k, k)];
        if d == T::zero() || !d.is_finite() {
            return false;
        }
        for i in k + 1..n {
            let l = lu[(i, k)] / d;
            lu[(i, k)] = l;
            for j in k + 1..n {
                let u = lu[(k, j)];
                lu[(i, j)] -= l * u;
            }
        }
    }
    true
}

/// Solves `A y = b` in place from the factors of [`lu_factor`]; `scratch` has `n` entries.
pub fn lu_solve<T: Real>(lu: &DMatrix<T>, perm: &[usize], b: &mut DVector<T>, scratch: &mut DVector<T>) {
    let n = lu.nrows();
    for i in 0..n {
        let mut s = b[perm[i]];
        for k in 0..i {
            s -= lu[(i, k)] * scratch[k];
        }
        scratch[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = scratch[i];
        for k in i + 1..n {
            s -= lu[(i, k)] * scratch[k];
        }
        scratch[i] = s / lu[(i, i)];
    }
    b.copy_from(scratch);
}

/// The inverse from the factors of [`lu_factor`], column by column into `out`; `col` and `scratch`
/// have `n` entries. Allocation-free.
pub fn lu_inverse<T: Real>(
    lu: &DMatrix<T>,
    perm: &[usize],
    out: &mut DMatrix<T>,
    col: &mut DVector<T>,
    scratch: &mut DVector<T>,
) {
    for j in 0..lu.nrows() {
        col.fill(T::zero());
        col[j] = T::one();
        lu_solve(lu, perm, col, scratch);
        out.set_column(j, col);
    }
}

/// 1-norm of a matrix (largest absolute column sum).
pub fn one_norm<T: Real>(M: &DMatrix<T>) -> T {
    let mut best = T::zero();
    for j in 0..M.ncols() {
        let mut s = T::zero();
        for i in 0..M.nrows() {
            s += M[(i, j)].abs();
        }
        if s > best {
            best = s;
        }
    }
    best
}
