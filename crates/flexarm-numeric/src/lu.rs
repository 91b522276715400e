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
    /// The factors `L \ U` row by row: entry `(i, k)` at `lu[i n + k]`, so that the row
    /// operations of the factorisation and the solves run along contiguous memory.
    lu: Vec<T>,
    n: usize,
    /// `1 / U_ii`, taken once per factorisation: the solves multiply (a division's latency on
    /// every row of a back substitution is the serial bottleneck of a small solve).
    rdiag: DVector<T>,
    perm: Vec<usize>,
    col: DVector<T>,
    scratch: DVector<T>,
    ok: bool,
}

impl<T: Real> Lu<T> {
    /// Buffers for `n x n` matrices (the only allocation).
    pub fn new(n: usize) -> Lu<T> {
        Lu {
            lu: vec![T::zero(); n * n],
            n,
            rdiag: DVector::zeros(n),
            perm: vec![0; n],
            col: DVector::zeros(n),
            scratch: DVector::zeros(n),
            ok: false,
        }
    }

    /// The dimension `n`.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Factors a copy of `a` (`n x n`, any storage: a matrix or a view). Returns `false` on a zero
    /// or non-finite pivot (a singular matrix); the solves are then meaningless.
    pub fn factor<S: RawStorage<T, Dyn, Dyn>>(&mut self, a: &Matrix<T, Dyn, Dyn, S>) -> bool {
        let n = self.n;
        assert_eq!(a.shape(), (n, n), "Lu::factor: matrix shape");
        let (lu, perm, rdiag) = (&mut self.lu[..], &mut self.perm[..], self.rdiag.as_mut_slice());
        self.ok = crate::small_size!(n, |n| copy_and_factor(a, lu, n, perm, rdiag));
        self.ok
    }

    /// Whether the last [`Lu::factor`] succeeded.
    pub fn is_ok(&self) -> bool {
        self.ok
    }

    /// Solves `A y = b` in place from the last factorisation.
    pub fn solve_in_place(&mut self, b: &mut DVector<T>) {
        let n = self.n;
        assert_eq!(b.len(), n, "Lu::solve_in_place: vector length");
        let (lu, rdiag, perm, y) = (&self.lu[..], self.rdiag.as_slice(), &self.perm[..], self.scratch.as_mut_slice());
        crate::small_size!(n, |n| solve(lu, n, rdiag, perm, b.as_mut_slice(), y));
    }

    /// Writes `A^-1` into `out` (`n x n`), column by column. The forward substitution of the unit
    /// column `e_j` starts at the row `i0` that `P` moves its one to (the rows above stay zero)
    /// and takes that one without a multiplication: about `n^3 / 6` multiplications fewer than
    /// `n` general solves (`n^3` in all with the factorisation, as the hand count of a direct
    /// inversion).
    pub fn inverse_to(&mut self, out: &mut DMatrix<T>) {
        let n = self.n;
        let lu = &self.lu;
        for j in 0..n {
            let i0 = self.perm.iter().position(|&p| p == j).unwrap_or(0);
            let y = &mut self.scratch;
            // L y = P e_j: y_i = 0 for i < i0, y_i0 = 1, then y_i = -L_i,i0 - sum_(i0<k<i) L_ik y_k.
            for i in 0..i0 {
                y[i] = T::zero();
            }
            y[i0] = T::one();
            for i in i0 + 1..n {
                let mut s = -lu[i * n + i0];
                for k in i0 + 1..i {
                    s -= lu[i * n + k] * y[k];
                }
                y[i] = s;
            }
            back_substitute(lu, n, self.rdiag.as_slice(), y.as_mut_slice());
            out.set_column(j, y);
        }
    }

    /// The 1-norm of `A^-1` from the last factorisation (n solves, no allocation).
    pub fn inverse_one_norm(&mut self) -> T {
        let mut best = T::zero();
        for j in 0..self.n {
            self.col.fill(T::zero());
            self.col[j] = T::one();
            solve(
                &self.lu,
                self.n,
                self.rdiag.as_slice(),
                &self.perm,
                self.col.as_mut_slice(),
                self.scratch.as_mut_slice(),
            );
            let s = self.col.iter().fold(T::zero(), |a, v| a + v.abs());
            if s > best {
                best = s;
            }
        }
        best
    }
}

/// Copies `a` into `lu` row by row, then [`factor_in_place`].
#[inline(always)]
fn copy_and_factor<T: Real, S: RawStorage<T, Dyn, Dyn>>(
    a: &Matrix<T, Dyn, Dyn, S>,
    lu: &mut [T],
    n: usize,
    perm: &mut [usize],
    rdiag: &mut [T],
) -> bool {
    let lu = &mut lu[..n * n];
    for j in 0..n {
        for i in 0..n {
            lu[i * n + j] = a[(i, j)];
        }
    }
    factor_in_place(lu, n, perm, rdiag)
}

/// `P A = L U` in place, with `rdiag = 1 / diag(U)`: each pivot's reciprocal is taken once and
/// the multipliers of its column are products by it (one division a column instead of one a row).
#[inline(always)]
fn factor_in_place<T: Real>(lu: &mut [T], n: usize, perm: &mut [usize], rdiag: &mut [T]) -> bool {
    let (lu, perm, rdiag) = (&mut lu[..n * n], &mut perm[..n], &mut rdiag[..n]);
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..n {
        let mut piv = k;
        let mut best = lu[k * n + k].abs();
        for i in k + 1..n {
            let v = lu[i * n + k].abs();
            if v > best {
                piv = i;
                best = v;
            }
        }
        if piv != k {
            // Rows k and piv are the disjoint ranges [k n, k n + n) and [piv n, piv n + n).
            let (head, tail) = lu.split_at_mut(piv * n);
            head[k * n..k * n + n].swap_with_slice(&mut tail[..n]);
            perm.swap(k, piv);
        }
        let d = lu[k * n + k];
        if d == T::zero() || !d.is_finite() {
            return false;
        }
        let r = T::one() / d;
        if !r.is_finite() {
            return false;
        }
        rdiag[k] = r;
        let (upper, lower) = lu.split_at_mut((k + 1) * n);
        let row_k = &upper[k * n + k + 1..k * n + n];
        for i in 0..n - k - 1 {
            let row_i = &mut lower[i * n + k..i * n + n];
            let l = row_i[0] * r;
            row_i[0] = l;
            for (a, &u) in row_i[1..].iter_mut().zip(row_k) {
                *a -= l * u;
            }
        }
    }
    true
}

/// `A x = b` in place from the factors: `L y = P b` into `y`, then `U x = y`, copied to `b`.
#[inline(always)]
fn solve<T: Real>(lu: &[T], n: usize, rdiag: &[T], perm: &[usize], b: &mut [T], y: &mut [T]) {
    let (lu, rdiag, perm, b, y) = (&lu[..n * n], &rdiag[..n], &perm[..n], &mut b[..n], &mut y[..n]);
    for i in 0..n {
        let row = &lu[i * n..i * n + i];
        let mut s = b[perm[i]];
        for (l, &yk) in row.iter().zip(y.iter()) {
            s -= *l * yk;
        }
        y[i] = s;
    }
    back_substitute(lu, n, rdiag, y);
    b.copy_from_slice(y);
}

/// `U x = y` in place, `U` the upper triangle of `lu` (row by row) with the reciprocals `rdiag`
/// of its diagonal.
#[inline(always)]
fn back_substitute<T: Real>(lu: &[T], n: usize, rdiag: &[T], y: &mut [T]) {
    let (lu, rdiag, y) = (&lu[..n * n], &rdiag[..n], &mut y[..n]);
    for i in (0..n).rev() {
        let row = &lu[i * n + i + 1..i * n + n];
        let mut s = y[i];
        for (u, &yk) in row.iter().zip(&y[i + 1..]) {
            s -= *u * yk;
        }
        y[i] = s * rdiag[i];
    }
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

    /// A seeded stream in [-0.5, 0.5) (Knuth's 64-bit LCG, the top 53 bits).
    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = crate::rng::Lcg64::from_state(seed);
        move || s.unit() - 0.5
    }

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

    /// The shortened unit-column solves of `inverse_to` against general solves of the unit
    /// columns, on seeded matrices of sizes 1..=8 whose pivoting permutes every row.
    #[test]
    fn inverse_equals_general_solves_of_unit_columns() {
        let mut next = lcg(0x9e37_79b9_7f4a_7c15);
        for n in 1..=8 {
            // Small diagonal, large anti-diagonal: partial pivoting must reorder the rows.
            let a = DMatrix::from_fn(n, n, |i, j| if i + j == n - 1 { 3.0 + next() } else { 0.1 * next() });
            let mut lu = Lu::<f64>::new(n);
            assert!(lu.factor(&a));
            let mut inv = DMatrix::zeros(n, n);
            lu.inverse_to(&mut inv);
            for j in 0..n {
                let mut e = DVector::zeros(n);
                e[j] = 1.0;
                lu.solve_in_place(&mut e);
                let d = (inv.column(j) - &e).norm();
                assert!(d < 1e-14, "n = {n}, column {j}: {d:e}");
            }
            assert!((&a * &inv - DMatrix::identity(n, n)).norm() < 1e-13);
        }
    }

    /// The sizes 1 to 6 are compiled with a literal `n` (`small_size`): their factors, pivots
    /// and solves equal, bit for bit, those of the same kernels with `n` hidden from the compiler,
    /// on seeded pivoting matrices of sizes 1 to 8.
    #[test]
    fn size_compiled_kernels_equal_the_run_time_size_code_bit_for_bit() {
        use core::hint::black_box;
        let mut next = lcg(0x2545_f491_4f6c_dd1d);
        for n in 1..=8usize {
            for _ in 0..20 {
                let a = DMatrix::from_fn(n, n, |_, _| next());
                let b = DVector::from_fn(n, |_, _| next());
                let mut fast = Lu::<f64>::new(n);
                let ok = fast.factor(&a);
                let (mut lu, mut perm, mut rdiag) = (vec![0.0; n * n], vec![0; n], vec![0.0; n]);
                let ok2 = copy_and_factor(&a, &mut lu, black_box(n), &mut perm, &mut rdiag);
                assert_eq!(ok, ok2, "n = {n}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast.lu), bits(&lu), "factors at n = {n}");
                assert_eq!(bits(fast.rdiag.as_slice()), bits(&rdiag), "reciprocals at n = {n}");
                assert_eq!(fast.perm, perm, "pivots at n = {n}");
                let mut x = b.clone();
                fast.solve_in_place(&mut x);
                let (mut x2, mut y) = (b.clone(), vec![0.0; n]);
                solve(&lu, black_box(n), &rdiag, &perm, x2.as_mut_slice(), &mut y);
                assert_eq!(bits(x.as_slice()), bits(x2.as_slice()), "solve at n = {n}");
                assert!((&a * &x - &b).norm() < 1e-9 * (1.0 + x.norm()), "residual at n = {n}");
            }
        }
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
