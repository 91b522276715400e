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
    /// A requested discrete pole outside the open unit disc.
    #[error("{which} pole z = {z} is not inside the unit circle: the closed loop would be unstable")]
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
    let T2 = T::one() / (Tp * Tp);
    let two = T::one() + T::one();
    // R = -T^-2 [(I + E_ee K'_s) Z + c I], K'_s = T^2 K_s.
    for i in 0..m {
        for j in 0..m {
            let mut v = E_ee[(i, j)] * Tp * Tp * K_s[j];
            if i == j {
                v += T::one();
            }
            let id = if i == j { T::one() } else { T::zero() };
            ws.R1[(i, j)] = -T2 * (v * Z1 + two * id);
            ws.R2[(i, j)] = -T2 * (v * Z2 - id);
        }
    }
    // EEt = E_ep E_ep^T, then K = E_ep^T EEt^-1 R column by column.
    for i in 0..m {
        for j in 0..m {
            let mut acc = T::zero();
            for r in 0..n {
                acc += E_ep[(i, r)] * E_ep[(j, r)];
            }
            ws.EEt[(i, j)] = acc;
        }
    }
    if !ws.lu.factor(&ws.EEt) {
        return Err(TimescaleError::Singular(
            "E_ep E_ep^T in (3.8): the fast modes are not controllable from the torques",
        ));
    }
    for (R, K) in [(&ws.R1, &mut *K1), (&ws.R2, &mut *K2)] {
        for j in 0..m {
            ws.col.copy_from(&R.column(j));
            ws.lu.solve_in_place(&mut ws.col);
            for r in 0..n {
                let mut s = T::zero();
                for i in 0..m {
                    s += E_ep[(i, r)] * ws.col[i];
                }
                K[(r, j)] = s;
            }
        }
    }
    Ok(())
}
