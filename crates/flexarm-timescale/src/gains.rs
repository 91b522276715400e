//! Gain design of the two subsystems, the part of flexarm-timescale that builds without `std`:
//! slow gains (3.12), fast gains (3.8) from the blocks of `E`, and pole checks. Allocation-free.

use flexarm_numeric::{Lu, Real};
use nalgebra::{DMatrix, DVector};

/// Why a design cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimescaleError {
    /// More fictitious than actual joints: (3.8) has no solution for arbitrary fast poles.
    #[error(
        "m = {m} fictitious joints > n = {n} actuators: the fast gains (3.8) cannot place arbitrary poles; design the controller on a reduced model with at most one spring per link and run it on this plant with `flexarm_sim::run_reduced`"
    )]
    Underactuated {
        /// Actual joints.
        n: usize,
        /// Fictitious joints.
        m: usize,
    },
    /// A requested discrete pole outside the open unit disc (or not a number).
    #[error("{which} pole z = {z} {}", pole_problem(.z))]
    UnstablePole {
        /// "slow" or "fast".
        which: &'static str,
        /// The pole.
        z: f64,
    },
    /// `A` (or `E_ep E_ep^T`) is singular at this state.
    #[error("singular matrix in the design: {0}")]
    Singular(&'static str),
}

/// What is wrong with a refused pole: not a number, or outside the unit circle.
fn pole_problem(z: &f64) -> &'static str {
    if z.is_finite() {
        "is not inside the unit circle: the closed loop would be unstable"
    } else {
        "is not a finite number: give a finite time constant or pole (a continuous pole s < 0, a discrete |z| < 1)"
    }
}

/// Checks a discrete pole for stability.
pub fn check_pole(which: &'static str, z: f64) -> Result<(), TimescaleError> {
    if z.is_finite() && z.abs() < 1.0 { Ok(()) } else { Err(TimescaleError::UnstablePole { which, z }) }
}

/// Slow gains (3.12): `K1 = T^-2 [A_pp + (A_pp + T B_pp)(Z1 + I)]`, `K2 = T^-1 B_pp + T^-2 (A_pp + T B_pp)(Z2 - I)`,
/// for `Z1 = z1 I`, `Z2 = z2 I`; then (3.11) reduces to (3.13). Allocation-free.
pub fn slow_gains<T: Real>(
    A_pp: &nalgebra::DMatrixView<'_, T>,
    B_pp: &DMatrix<T>,
    Tp: T,
    Z1: T,
    Z2: T,
    K1: &mut DMatrix<T>,
    K2: &mut DMatrix<T>,
) {
    let n = A_pp.nrows();
    let T2 = T::one() / (Tp * Tp);
    for i in 0..n {
        for j in 0..n {
            let apb = A_pp[(i, j)] + Tp * B_pp[(i, j)];
            K1[(i, j)] = T2 * (A_pp[(i, j)] + apb * (Z1 + T::one()));
            K2[(i, j)] = B_pp[(i, j)] / Tp + T2 * apb * (Z2 - T::one());
        }
    }
}

/// Scratch of the fast-gain solve (3.8).
#[derive(Clone, Debug)]
pub struct FastWorkspace<T: Real> {
    R1: DMatrix<T>,
    R2: DMatrix<T>,
    EEt: DMatrix<T>,
    lu: Lu<T>,
    col: DVector<T>,
}

impl<T: Real> FastWorkspace<T> {
    /// Buffers for `n` actual and `m` fictitious joints.
    pub fn new(n: usize, m: usize) -> FastWorkspace<T> {
        let _ = n;
        FastWorkspace {
            R1: DMatrix::zeros(m, m),
            R2: DMatrix::zeros(m, m),
            EEt: DMatrix::zeros(m, m),
            lu: Lu::new(m),
            col: DVector::zeros(m),
        }
    }
}

/// The fast gains (3.8) from the blocks `E_ep` (m x n), `E_ee` (m x m) and the diagonal of `K_s` directly,
/// e.g. from an estimated `E` (4.4) without forming `A`.
pub fn fast_gains_from<T: Real>(
    E_ep: &nalgebra::DMatrixView<'_, T>,
    E_ee: &nalgebra::DMatrixView<'_, T>,
    K_s: &DVector<T>,
    Tp: T,
    Z1: T,
    Z2: T,
    ws: &mut FastWorkspace<T>,
    K1: &mut DMatrix<T>,
    K2: &mut DMatrix<T>,
) -> Result<(), TimescaleError> {
    let (m, n) = E_ep.shape();
    if m > n {
        return Err(TimescaleError::Underactuated { n, m });
    }
    if m == 1 {
        return fast_gains_one(E_ep, E_ee[(0, 0)], K_s[0], Z1, Z2, diagonal_terms(Tp, Z1, Z2), K1, K2);
    }
    fast_gains_general(E_ep, E_ee, K_s, Z1, Z2, diagonal_terms(Tp, Z1, Z2), ws, K1, K2)
}

/// The diagonal terms of `R` in (3.8): `(-T^-2 (Z1 + 2), T^-2 (1 - Z2))` (`T^-2 T^2 = 1`).
fn diagonal_terms<T: Real>(Tp: T, Z1: T, Z2: T) -> (T, T) {
    let T2 = T::one() / (Tp * Tp);
    let two = T::one() + T::one();
    (-T2 * (Z1 + two), T2 * (T::one() - Z2))
}

/// The error of a singular `E_ep` (square) or `E_ep E_ep^T` in (3.8).
fn not_controllable(square: bool) -> TimescaleError {
    TimescaleError::Singular(if square {
        "E_ep in (3.8): the fast modes are not controllable from the torques"
    } else {
        "E_ep E_ep^T in (3.8): the fast modes are not controllable from the torques"
    })
}

/// [`fast_gains_from`] for one fictitious joint (`m = 1`, the paper's arm): the same operations
/// as the general path in the same order, on scalars (`E_ep E_ep^T` and `R` are `1 x 1`, the
/// factorisation one reciprocal), so the same numbers bit for bit without its loops and buffers.
#[allow(clippy::too_many_arguments)]
fn fast_gains_one<T: Real>(
    E_ep: &nalgebra::DMatrixView<'_, T>,
    E_ee: T,
    K_s: T,
    Z1: T,
    Z2: T,
    (d1, d2): (T, T),
    K1: &mut DMatrix<T>,
    K2: &mut DMatrix<T>,
) -> Result<(), TimescaleError> {
    let n = E_ep.ncols();
    let (R1, R2) = ((-Z1 * K_s) * E_ee + d1, (-Z2 * K_s) * E_ee + d2);
    let square = n == 1;
    let d = if square {
        E_ep[(0, 0)]
    } else {
        let mut acc = E_ep[(0, 0)] * E_ep[(0, 0)];
        for r in 1..n {
            acc += E_ep[(0, r)] * E_ep[(0, r)];
        }
        acc
    };
    let r = T::one() / d;
    if d == T::zero() || !d.is_finite() || !r.is_finite() {
        return Err(not_controllable(square));
    }
    let (c1, c2) = (R1 * r, R2 * r);
    if square {
        K1[(0, 0)] = c1;
        K2[(0, 0)] = c2;
    } else {
        for j in 0..n {
            K1[(j, 0)] = E_ep[(0, j)] * c1;
            K2[(j, 0)] = E_ep[(0, j)] * c2;
        }
    }
    Ok(())
}

/// [`fast_gains_from`] for any `m <= n`.
#[allow(clippy::too_many_arguments)]
fn fast_gains_general<T: Real>(
    E_ep: &nalgebra::DMatrixView<'_, T>,
    E_ee: &nalgebra::DMatrixView<'_, T>,
    K_s: &DVector<T>,
    Z1: T,
    Z2: T,
    (d1, d2): (T, T),
    ws: &mut FastWorkspace<T>,
    K1: &mut DMatrix<T>,
    K2: &mut DMatrix<T>,
) -> Result<(), TimescaleError> {
    let (m, n) = E_ep.shape();
    // R = -T^-2 [(I + E_ee K'_s) Z + c I], K'_s = T^2 K_s, entry by entry with the factors of
    // each column taken once: R1 = (-Z1 K_s,j) E_ee,ij - T^-2 (Z1 + 2) delta_ij and
    // R2 = (-Z2 K_s,j) E_ee,ij + T^-2 (1 - Z2) delta_ij (T^-2 T^2 = 1).
    for j in 0..m {
        let (f1, f2) = (-Z1 * K_s[j], -Z2 * K_s[j]);
        for i in 0..m {
            let e = E_ee[(i, j)];
            ws.R1[(i, j)] = if i == j { f1 * e + d1 } else { f1 * e };
            ws.R2[(i, j)] = if i == j { f2 * e + d2 } else { f2 * e };
        }
    }
    // Square E_ep: E_ep^T (E_ep E_ep^T)^-1 = E_ep^-1, so K = E_ep^-1 R by one factorisation
    // (and the conditioning of E_ep, not of its square). Otherwise EEt = E_ep E_ep^T (the upper
    // triangle, mirrored) and K = E_ep^T EEt^-1 R.
    let square = m == n;
    let factored = if square {
        ws.lu.factor(E_ep)
    } else {
        for j in 0..m {
            for i in 0..=j {
                let mut acc = E_ep[(i, 0)] * E_ep[(j, 0)];
                for r in 1..n {
                    acc += E_ep[(i, r)] * E_ep[(j, r)];
                }
                ws.EEt[(i, j)] = acc;
                ws.EEt[(j, i)] = acc;
            }
        }
        ws.lu.factor(&ws.EEt)
    };
    if !factored {
        return Err(not_controllable(square));
    }
    for (R, K) in [(&ws.R1, &mut *K1), (&ws.R2, &mut *K2)] {
        for j in 0..m {
            ws.col.copy_from(&R.column(j));
            ws.lu.solve_in_place(&mut ws.col);
            if square {
                K.set_column(j, &ws.col);
                continue;
            }
            for r in 0..n {
                let mut s = E_ep[(0, r)] * ws.col[0];
                for i in 1..m {
                    s += E_ep[(i, r)] * ws.col[i];
                }
                K[(r, j)] = s;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (3.8) as written, by nalgebra's general inverse: `K = E_ep^T (E_ep E_ep^T)^-1 R` with
    /// `R = -T^-2 [(I + E_ee T^2 K_s) Z + c I]`, against both paths of `fast_gains_from`
    /// (square `E_ep` for m = n, the minimum-norm solve for m < n), on seeded blocks.
    #[test]
    fn fast_gains_equal_the_formula_for_square_and_wide_E_ep() {
        let mut s = flexarm_numeric::rng::Lcg64::from_state(0x2545_f491_4f6c_dd1d);
        let mut next = || s.unit() - 0.5;
        let (Tp, Z1, Z2) = (0.005, -1.4, 0.49);
        for (n, m) in [(1, 1), (2, 1), (2, 2), (3, 2), (3, 3), (6, 3), (6, 6)] {
            let E_ep = DMatrix::from_fn(m, n, |i, j| if i == j { 2.0 + next() } else { 0.3 * next() });
            let E_ee = DMatrix::from_fn(m, m, |i, j| if i == j { 1.0 + next() } else { 0.2 * next() });
            let K_s = DVector::from_fn(m, |_, _| 300.0 + 200.0 * next());
            let mut ws = FastWorkspace::new(n, m);
            let (mut K1, mut K2) = (DMatrix::zeros(n, m), DMatrix::zeros(n, m));
            fast_gains_from(
                &E_ep.view((0, 0), (m, n)),
                &E_ee.view((0, 0), (m, m)),
                &K_s,
                Tp,
                Z1,
                Z2,
                &mut ws,
                &mut K1,
                &mut K2,
            )
            .unwrap();
            let I = DMatrix::<f64>::identity(m, m);
            let V = &I + &E_ee * DMatrix::from_diagonal(&K_s) * (Tp * Tp);
            let R1 = -(&V * Z1 + &I * 2.0) / (Tp * Tp);
            let R2 = -(&V * Z2 - &I) / (Tp * Tp);
            let G = E_ep.transpose() * (&E_ep * E_ep.transpose()).try_inverse().unwrap();
            for (K, R) in [(&K1, &R1), (&K2, &R2)] {
                let want = &G * R;
                let d = (K - &want).abs().max() / want.abs().max();
                assert!(d < 1e-12, "(n, m) = ({n}, {m}): relative difference {d:e}");
            }
            if m == 1 {
                // The scalar path is the general one bit for bit.
                let (mut G1, mut G2) = (DMatrix::zeros(n, m), DMatrix::zeros(n, m));
                let (ep, ee) = (E_ep.view((0, 0), (m, n)), E_ee.view((0, 0), (m, m)));
                fast_gains_general(&ep, &ee, &K_s, Z1, Z2, diagonal_terms(Tp, Z1, Z2), &mut ws, &mut G1, &mut G2)
                    .unwrap();
                assert_eq!((&K1, &K2), (&G1, &G2), "(n, m) = ({n}, {m}): the m = 1 path");
            }
        }
    }

    /// A singular `E_ep` is refused by the scalar path as by the general one, with the same message.
    #[test]
    fn a_singular_E_ep_is_refused_on_both_paths() {
        for n in [1usize, 3] {
            let (E_ep, E_ee, K_s) =
                (DMatrix::<f64>::zeros(1, n), DMatrix::from_element(1, 1, 1.0), DVector::from_element(1, 400.0));
            let mut ws = FastWorkspace::new(n, 1);
            let (mut K1, mut K2) = (DMatrix::zeros(n, 1), DMatrix::zeros(n, 1));
            let (ep, ee) = (E_ep.view((0, 0), (1, n)), E_ee.view((0, 0), (1, 1)));
            let one = fast_gains_from(&ep, &ee, &K_s, 0.005, -1.4, 0.49, &mut ws, &mut K1, &mut K2).unwrap_err();
            let terms = diagonal_terms(0.005, -1.4, 0.49);
            let general = fast_gains_general(&ep, &ee, &K_s, -1.4, 0.49, terms, &mut ws, &mut K1, &mut K2).unwrap_err();
            assert_eq!(one.to_string(), general.to_string(), "n = {n}");
        }
    }
}
