//! Modal analysis of the flexible coordinates: the undamped modes of the linearisation about a
//! configuration, `(K - omega^2 M) phi = 0` on the fictitious joints, with the actuated joints
//! locked (`M_dd`, a clamped hub) or free (no actuator torque: the joints move with the
//! deflection, `M_dd - M_dq M_qq^-1 M_qd`, the Schur complement). `K = K_s` (the springs of
//! (2.2)); gravity's geometric stiffness is not included. Solved by a Cholesky factor of the
//! mass matrix and faer's symmetric eigen-solver.

#![allow(non_snake_case)]

use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector};

/// Whether the actuated joints are held during the modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Joints {
    /// Held (a clamped hub): `M_dd`.
    Locked,
    /// Free, no torque: the Schur complement `M_dd - M_dq M_qq^-1 M_qd`.
    Free,
}

/// The modes of the fictitious coordinates at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Natural frequencies `omega` (rad/s), ascending.
    pub omega: Vec<f64>,
    /// The same in Hz.
    pub hz: Vec<f64>,
    /// Mode shapes as columns (m x m, fictitious-joint angles), mass-normalised.
    pub shapes: DMatrix<f64>,
}

/// The `m` flexible modes of `model` at coordinates `x` (`n + m`), see the module documentation.
/// `None` when the model has no fictitious joints or the mass matrix is not positive definite.
pub fn modes(model: &Model, x: &DVector<f64>, joints: Joints) -> Option<Modes> {
    let (n, m) = (model.n(), model.m());
    if m == 0 {
        return None;
    }
    let mut d = Data::<f64>::new(model);
    let A = dy::inertia(model, &mut d, x).clone_owned();
    let Mdd = A.view((n, n), (m, m)).clone_owned();
    let M = match joints {
        Joints::Locked => Mdd,
        Joints::Free => {
            let Mqq = A.view((0, 0), (n, n)).clone_owned();
            let Mqd = A.view((0, n), (n, m)).clone_owned();
            let X = Mqq.cholesky()?.solve(&Mqd);
            Mdd - Mqd.transpose() * X
        }
    };
    let L = M.cholesky()?.l();
    let Li = L.clone().try_inverse()?;
    let K = DMatrix::from_diagonal(&DVector::from_column_slice(model.stiffness()));
    let S = &Li * K * Li.transpose();
    let f = faer::Mat::<f64>::from_fn(m, m, |i, j| 0.5 * (S[(i, j)] + S[(j, i)]));
    let evd = f.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let lam: Vec<f64> = (0..m).map(|i| evd.S()[i]).collect();
    let U = DMatrix::from_fn(m, m, |i, j| evd.U()[(i, j)]);
    let shapes = Li.transpose() * U;
    let omega: Vec<f64> = lam.iter().map(|l| l.max(0.0).sqrt()).collect();
    let hz = omega.iter().map(|w| w / std::f64::consts::TAU).collect();
    Some(Modes { omega, hz, shapes })
}
