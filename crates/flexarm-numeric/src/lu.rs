//! Small dense LU with partial pivoting (`P A = L U`, unit lower `L`), in place and allocation-free
//! after [`Lu::new`]: the `n x n` solves of the cartesian model, inverse kinematics, the fast gains,
//! `E = A^-1` (3.4) and the adaptive controller's inversion all use it.

use crate::Real;
use alloc::vec;
use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector, Dyn, Matrix, RawStorage};

/// An LU factorisation of an `n x n` matrix, with its own buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Lu<T: Real> {
    lu: DMatrix<T>,
    perm: Vec<usize>,
    col: DVector<T>,
    scratch: DVector<T>,
    ok: bool,
}

impl<T: Real> Lu<T> {
    /// Buffers for `n x n` matrices (the only allocation).
    pub fn new(n: usize) -> Lu<T> {
        Lu { lu: DMatrix::zeros(n, n), perm: vec![0; n], col: DVector::zeros(n), scratch: DVector::zeros(n), ok: false }
    }

    /// The dimension `n`.
    pub fn dim(&self) -> usize {
        self.lu.nrows()
    }

    /// Factors a copy of `a` (`n x n`, any storage: a matrix or a view). Returns `false` on a zero
    /// or non-finite pivot (a singular matrix); the solves are then meaningless.
    pub fn factor<S: RawStorage<T, Dyn, Dyn>>(&mut self, a: &Matrix<T, Dyn, Dyn, S>) -> bool {
        assert_eq!(a.shape(), self.lu.shape(), "Lu::factor: matrix shape");
        self.lu.copy_from(a);
        self.ok = factor_in_place(&mut self.lu, &mut self.perm);
        self.ok
    }

    /// Whether the last [`Lu::factor`] succeeded.
    pub fn is_ok(&self) -> bool {
        self.ok
    }

    /// Solves `A y = b` in place from the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut DVector<T>) {
        solve(&self.lu, &self.perm, b, &mut self.scratch);
    }

    /// Writes `A^-1` into `out` (`n x n`), column by column.
    pub fn inverse_to(&mut self, out: &mut DMatrix<T>) {
        for j in 0..self.lu.nrows() {
            self.col.fill(T::zero());
            self.col[j] = T::one();
            solve(&self.lu, &self.perm, &mut self.col, &mut self.scratch);
            out.set_column(j, &self.col);
        }
    }

    /// The 1-norm of `A^-1` from the last factorisation (n solves, no allocation).
    pub fn inverse_one_norm(&mut self) -> T {
        let mut best = T::zero();
        for j in 0..self.lu.nrows() {
            self.col.fill(T::zero());
            self.col[j] = T::one();
            solve(&self.lu, &self.perm, &mut self.col, &mut self.scratch);
            let s = self.col.iter().fold(T::zero(), |a, v| a + v.abs());
            if s > best {
                best = s;
            }
        }
        best
    }
}

fn factor_in_place<T: Real>(lu: &mut DMatrix<T>, perm: &mut [usize]) -> bool {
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

fn solve<T: Real>(lu: &DMatrix<T>, perm: &[usize], b: &mut DVector<T>, scratch: &mut DVector<T>) {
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

/// 1-norm of a matrix or view (largest absolute column sum).
pub fn one_norm<T: Real, S: RawStorage<T, Dyn, Dyn>>(M: &Matrix<T, Dyn, Dyn, S>) -> T {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_inverts_a_pivoting_case() {
        // Needs a row swap at the first column.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 4.0]);
        let mut lu = Lu::<f64>::new(3);
        assert_eq!(lu.dim(), 3);
        assert!(!lu.is_ok(), "nothing factored yet");
        assert!(lu.factor(&a));
        assert!(lu.is_ok());
        let mut b = DVector::from_row_slice(&[1.0, 2.0, 3.0]);
        let b0 = b.clone();
        lu.solve_in_place(&mut b);
        assert!((&a * &b - &b0).norm() < 1e-14);
        let mut inv = DMatrix::zeros(3, 3);
        lu.inverse_to(&mut inv);
        assert!((&a * &inv - DMatrix::identity(3, 3)).norm() < 1e-14);
        assert!((lu.inverse_one_norm() - one_norm(&inv)).abs() < 1e-14);
    }

    #[test]
    fn refuses_a_singular_matrix() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut lu = Lu::<f64>::new(2);
        assert!(!lu.factor(&a));
        assert!(!lu.is_ok());
        let nan = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert!(!lu.factor(&nan));
    }
}
