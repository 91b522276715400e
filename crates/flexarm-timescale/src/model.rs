//! The discrete model (2.7), `E` (3.4), the state space (A3), the quasi-constant deflection (3.5),
//! [`fast_gains`] on a [`DiscreteModel`], and the companion matrices of the design loops.

use crate::gains::{FastWorkspace, TimescaleError, fast_gains_from};
use flexarm_dynamics::CartesianModel;
use flexarm_model::Model;
use flexarm_numeric::Lu;
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector};

/// The coefficients of the discrete model (2.7) at one point, and `E = A^-1` (3.4).
#[derive(Clone, Debug)]
pub struct DiscreteModel<T: Real = f64> {
    /// Number of actual joints.
    pub n: usize,
    /// Number of fictitious joints.
    pub m: usize,
    /// Sampling period.
    pub T: T,
    /// `[A_pp A_pe; A_ep A_ee]`, (n+m) square.
    pub A: DMatrix<T>,
    /// `E = A^-1` (3.4).
    pub E: DMatrix<T>,
    /// `B_pp`.
    pub B_pp: DMatrix<T>,
    /// `B_p_eps`.
    pub B_pe: DMatrix<T>,
    /// `c_p`.
    pub c_p: DVector<T>,
    /// `c_eps`.
    pub c_e: DVector<T>,
    /// Diagonal of `K_s`.
    pub K_s: DVector<T>,
    /// Diagonal of `K_d`.
    pub K_d: DVector<T>,
    lu: Lu<T>,
}

impl<T: Real> DiscreteModel<T> {
    /// Buffers for `model`, sampling period `T`.
    pub fn new(model: &Model, T: f64) -> DiscreteModel<T> {
        let (n, m) = (model.n(), model.m());
        let nm = n + m;
        DiscreteModel {
            n,
            m,
            T: lit(T),
            A: DMatrix::zeros(nm, nm),
            E: DMatrix::zeros(nm, nm),
            B_pp: DMatrix::zeros(n, n),
            B_pe: DMatrix::zeros(n, m),
            c_p: DVector::zeros(n),
            c_e: DVector::zeros(m),
            K_s: DVector::from_iterator(m, model.stiffness().iter().map(|&k| lit(k))),
            K_d: DVector::from_iterator(m, model.spring_damping().iter().map(|&k| lit(k))),
            lu: Lu::new(nm),
        }
    }

    /// Loads the coefficients of (2.7) from the cartesian model (2.5)-(2.6) and forms `E` (3.4).
    /// Allocation-free.
    pub fn update(&mut self, cm: &CartesianModel<T>) -> Result<(), TimescaleError> {
        let (n, m) = (self.n, self.m);
        self.A.view_mut((0, 0), (n, n)).copy_from(&cm.A_pp);
        self.A.view_mut((0, n), (n, m)).copy_from(&cm.A_pe);
        self.A.view_mut((n, 0), (m, n)).copy_from(&cm.A_ep);
        self.A.view_mut((n, n), (m, m)).copy_from(&cm.A_ee);
        self.B_pp.copy_from(&cm.B_pp);
        self.B_pe.copy_from(&cm.B_pe);
        self.c_p.copy_from(&cm.c_p);
        self.c_e.copy_from(&cm.c_e);
        self.invert()
    }

    /// `E = A^-1` (3.4), in place.
    pub fn invert(&mut self) -> Result<(), TimescaleError> {
        if !self.lu.factor(&self.A) {
            return Err(TimescaleError::Singular("A = [A_pp A_pe; A_ep A_ee] in (3.4)"));
        }
        self.lu.inverse_to(&mut self.E);
        Ok(())
    }

    /// `K'_s = T^2 K_s` (diagonal).
    pub fn K_s_prime(&self, i: usize) -> T {
        self.T * self.T * self.K_s[i]
    }

    /// The explicit state-space matrices of (A3): `Delta xi_k = F xi_k + G (tau_k - c_p) + H c_eps`
    /// with `xi = [x1; x2; z1; z2] = [p; T^-1 Delta p; T^-2 eps; T^-2 Delta eps]` (A1).
    pub fn state_space(&self) -> (DMatrix<T>, DMatrix<T>, DMatrix<T>) {
        let (n, m, Tp) = (self.n, self.m, self.T);
        let N = 2 * n + 2 * m;
        let (E_pp, E_pe) = (self.E.view((0, 0), (n, n)), self.E.view((0, n), (n, m)));
        let (E_ep, E_ee) = (self.E.view((n, 0), (m, n)), self.E.view((n, n), (m, m)));
        let Ksp = DMatrix::from_diagonal(&DVector::from_fn(m, |i, _| self.K_s_prime(i)));
        let Kd = DMatrix::from_diagonal(&self.K_d);
        let mut F = DMatrix::zeros(N, N);
        let (x1, x2, z1, z2) = (0, n, 2 * n, 2 * n + m);
        F.view_mut((x1, x2), (n, n)).copy_from(&(DMatrix::identity(n, n) * Tp));
        F.view_mut((x2, x2), (n, n)).copy_from(&(-(E_pp * &self.B_pp) * Tp));
        F.view_mut((x2, z1), (n, m)).copy_from(&(-(E_pe * &Ksp) * Tp));
        F.view_mut((x2, z2), (n, m)).copy_from(&(-(E_pp * &self.B_pe + E_pe * &Kd) * (Tp * Tp)));
        F.view_mut((z1, z2), (m, m)).copy_from(&DMatrix::identity(m, m));
        F.view_mut((z2, x2), (m, n)).copy_from(&(-(E_ep * &self.B_pp)));
        F.view_mut((z2, z1), (m, m)).copy_from(&(-(E_ee * &Ksp)));
        F.view_mut((z2, z2), (m, m)).copy_from(&(-(E_ep * &self.B_pe + E_ee * &Kd) * Tp));
        let mut G = DMatrix::zeros(N, n);
        G.view_mut((x2, 0), (n, n)).copy_from(&(E_pp * Tp));
        G.view_mut((z2, 0), (m, n)).copy_from(&E_ep);
        let mut H = DMatrix::zeros(N, m);
        H.view_mut((x2, 0), (n, m)).copy_from(&(-(E_pe * Tp)));
        H.view_mut((z2, 0), (m, m)).copy_from(&(-E_ee.into_owned()));
        (F, G, H)
    }
}

/// Quasi-constant deflection (3.5): `eps_bar = -K_s^-1 [A_ep A_pp^-1 (tau_bar - T^-1 B_pp Delta p_bar - c_p) + c_eps]`.
///
/// `A_ep A_pp^-1 = -E_ee^-1 E_ep` is used through a solve with `A_pp`; `ws` holds the scratch.
pub fn quasi_static_deflection<T: Real>(
    dm: &DiscreteModel<T>,
    tau_bar: &DVector<T>,
    dp_bar: &DVector<T>,
    ws: &mut SlowWorkspace<T>,
    out: &mut DVector<T>,
) -> Result<(), TimescaleError> {
    let n = dm.n;
    // w = tau_bar - T^-1 B_pp dp_bar - c_p
    ws.w.copy_from(tau_bar);
    ws.w.gemv(-T::one() / dm.T, &dm.B_pp, dp_bar, T::one());
    ws.w -= &dm.c_p;
    // y = A_pp^-1 w
    if !ws.lu.factor(&dm.A.view((0, 0), (n, n))) {
        return Err(TimescaleError::Singular("A_pp in (3.5)"));
    }
    ws.lu.solve_in_place(&mut ws.w);
    out.copy_from(&dm.c_e);
    out.gemv(T::one(), &dm.A.view((n, 0), (dm.m, n)), &ws.w, T::one());
    for i in 0..dm.m {
        out[i] = -out[i] / dm.K_s[i];
    }
    Ok(())
}

/// Scratch for the slow-side computations.
#[derive(Clone, Debug)]
pub struct SlowWorkspace<T: Real> {
    w: DVector<T>,
    lu: Lu<T>,
}

impl<T: Real> SlowWorkspace<T> {
    /// Buffers for `n` actual joints.
    pub fn new(n: usize) -> SlowWorkspace<T> {
        SlowWorkspace { w: DVector::zeros(n), lu: Lu::new(n) }
    }
}

/// Fast gains (3.8): `E_ep K1 = -T^-2 [(I + E_ee K'_s) Z1 + 2I]`, `E_ep K2 = -T^-2 [(I + E_ee K'_s) Z2 - I]`
/// with `Z1 = z1 I`, `Z2 = z2 I`; the paper's `K'_3` is `K'_s`. Minimum-norm solution for `m < n`
/// (exact for `m = n`), `K = E_ep^T (E_ep E_ep^T)^-1 R`. Allocation-free.
pub fn fast_gains<T: Real>(
    dm: &DiscreteModel<T>,
    Z1: T,
    Z2: T,
    ws: &mut FastWorkspace<T>,
    K1: &mut DMatrix<T>,
    K2: &mut DMatrix<T>,
) -> Result<(), TimescaleError> {
    let (n, m) = (dm.n, dm.m);
    let E_ep = dm.E.view((n, 0), (m, n));
    let E_ee = dm.E.view((n, n), (m, m));
    fast_gains_from(&E_ep, &E_ee, &dm.K_s, dm.T, Z1, Z2, ws, K1, K2)
}

/// Companion matrix of `(P0) x_k + (P1) x_(k-1) + (P2) x_(k-2) = 0`, i.e. the transition of
/// `[x_k; x_(k-1)]`, used to check where closed-loop recursions put their poles.
pub fn companion(P0: &DMatrix<f64>, P1: &DMatrix<f64>, P2: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let d = P0.nrows();
    let inv = P0.clone().try_inverse()?;
    let mut M = DMatrix::zeros(2 * d, 2 * d);
    M.view_mut((0, 0), (d, d)).copy_from(&(-(&inv * P1)));
    M.view_mut((0, d), (d, d)).copy_from(&(-(&inv * P2)));
    M.view_mut((d, 0), (d, d)).copy_from(&DMatrix::identity(d, d));
    Some(M)
}

/// The slow closed loop (3.11) as a companion matrix: `(A_pp + T B_pp) e_k + (-2A_pp - T B_pp + T^2 K1) e_(k-1) + (A_pp + T^2 K2) e_(k-2) = 0`.
pub fn slow_closed_loop(dm: &DiscreteModel<f64>, K1: &DMatrix<f64>, K2: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = dm.n;
    let A = dm.A.view((0, 0), (n, n)).into_owned();
    let Tp = dm.T;
    let P0 = &A + &dm.B_pp * Tp;
    let P1 = -&A * 2.0 - &dm.B_pp * Tp + K1 * (Tp * Tp);
    let P2 = &A + K2 * (Tp * Tp);
    companion(&P0, &P1, &P2)
}

/// The fast closed loop (3.7): `(I + E_ee K'_s) e_k - (2I + T^2 E_ep K1) e_(k-1) + (I - T^2 E_ep K2) e_(k-2) = 0`.
pub fn fast_closed_loop(dm: &DiscreteModel<f64>, K1: &DMatrix<f64>, K2: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let (n, m, Tp) = (dm.n, dm.m, dm.T);
    let E_ep = dm.E.view((n, 0), (m, n)).into_owned();
    let E_ee = dm.E.view((n, n), (m, m)).into_owned();
    let Ksp = DMatrix::from_diagonal(&DVector::from_fn(m, |i, _| dm.K_s_prime(i)));
    let I = DMatrix::identity(m, m);
    let P0 = &I + &E_ee * &Ksp;
    let P1 = -(&I * 2.0 + &E_ep * K1 * (Tp * Tp));
    let P2 = &I - &E_ep * K2 * (Tp * Tp);
    companion(&P0, &P1, &P2)
}

/// Eigenvalues `(re, im)` of a real square matrix (faer's general eigen-solver).
pub fn eigenvalues(M: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let n = M.nrows();
    let f = faer::Mat::<f64>::from_fn(n, n, |i, j| M[(i, j)]);
    match f.eigenvalues() {
        Ok(ev) => {
            let mut v: Vec<(f64, f64)> = ev.iter().map(|z| (z.re, z.im)).collect();
            v.sort_by(|a, b| (a.0.hypot(a.1)).total_cmp(&b.0.hypot(b.1)).then(a.1.total_cmp(&b.1)));
            v
        }
        Err(_) => vec![(f64::NAN, f64::NAN); n],
    }
}
