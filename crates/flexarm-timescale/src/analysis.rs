//! Verification of the time-scale separation (§3: "the validity of this result should be verified").
//!
//! At a point of a trajectory, with the coefficients of (2.7) frozen, the full discrete model under
//! the composite control (3.10) + (3.15) is linear in `X = [p; eps]`:
//! `G X_(k+1) = (2 T^-2 A + T^-1 B) X_k - T^-2 A X_(k-1) + [tau_k; 0]`, `G = T^-2 A + T^-1 B + diag(0, K_s)`,
//! `tau_k = L1 X_k + L2 X_(k-1)` (the controller's feedback part; feedforward and `c` terms are affine).
//! The eigenvalues of its companion matrix are compared with the placed slow and fast poles.
//!
//! (2.7) is itself a backward-difference approximation of the arm. The analysis therefore also
//! linearises the sampled-data loop that the simulator runs: the continuous model (2.5) with the
//! same frozen coefficients (gravity stiffness neglected, as in the design), discretised exactly
//! for the zero-order hold, `s_(k+1) = Phi s_k + Gamma tau_k`, `s = [X; X_dot]`, with
//! `tau_k = L1 X_k + L2 X_(k-1)`.

use crate::{DiscreteModel, companion, eigenvalues};
use nalgebra::DMatrix;

/// The closed-loop eigen-analysis at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// All `2(n+m)` eigenvalues `(re, im)`, by modulus.
    pub eigenvalues: Vec<(f64, f64)>,
    /// Largest modulus: `< 1` means the frozen closed loop is stable.
    pub spectral_radius: f64,
    /// The `2n` eigenvalues with the slowest decay (largest `|z|`).
    pub slow: Vec<(f64, f64)>,
    /// The `2m` eigenvalues with the fastest decay.
    pub fast: Vec<(f64, f64)>,
    /// `min |ln|z||` of the fast group over `max |ln|z||` of the slow group: the decay-rate ratio.
    pub separation_ratio: f64,
    /// Largest distance of a slow eigenvalue from the placed slow pole.
    pub slow_deviation: f64,
    /// Largest distance of a fast eigenvalue from the placed fast pole.
    pub fast_deviation: f64,
    /// Eigenvalues of the sampled-data loop (continuous plant, zero-order hold), by modulus.
    pub sampled_eigenvalues: Vec<(f64, f64)>,
    /// Their largest modulus.
    pub sampled_spectral_radius: f64,
    /// Plain-words verdict.
    pub verdict: String,
}

/// Companion matrix of the frozen closed loop (see the module docs).
///
/// `K1_bar, K2_bar` are the slow gains (3.12), `K1_hat, K2_hat` the fast gains (3.8). The
/// controller's quasi-static term uses the measured `Delta p_k`, as flexarm's composite controller does.
/// The feedback part of the composite law, `tau_k = L1 X_k + L2 X_(k-1)`, and the plant's `B` and `diag(0, K_s)`.
fn feedback(
    dm: &DiscreteModel<f64>,
    K1_bar: &DMatrix<f64>,
    K2_bar: &DMatrix<f64>,
    K1_hat: &DMatrix<f64>,
    K2_hat: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    let (n, m, Tp) = (dm.n, dm.m, dm.T);
    let nm = n + m;
    let mut Lb1 = DMatrix::<f64>::zeros(n, nm);
    let mut Lb2 = DMatrix::<f64>::zeros(n, nm);
    Lb1.view_mut((0, 0), (n, n)).copy_from(&(-K1_bar));
    Lb2.view_mut((0, 0), (n, n)).copy_from(&(-K2_bar));
    let mut Bp = DMatrix::<f64>::zeros(n, nm);
    Bp.view_mut((0, 0), (n, n)).copy_from(&(&dm.B_pp / Tp));
    let mut Sel = DMatrix::<f64>::zeros(m, nm);
    Sel.view_mut((0, n), (m, m)).copy_from(&DMatrix::identity(m, m));
    // Q = -K_s^-1 A_ep A_pp^-1
    let A_pp = dm.A.view((0, 0), (n, n)).into_owned();
    let A_ep = dm.A.view((n, 0), (m, n)).into_owned();
    let Ks_inv = DMatrix::from_diagonal(&dm.K_s.map(|k| 1.0 / k));
    let Q = -(Ks_inv * A_ep * A_pp.try_inverse()?);
    let Ksum = K1_hat + K2_hat;
    let L1 = &Lb1 + K1_hat * &Sel - &Ksum * &Q * (&Lb1 - &Bp);
    let L2 = &Lb2 + K2_hat * &Sel - &Ksum * &Q * (&Lb2 + &Bp);
    let mut Bf = DMatrix::<f64>::zeros(nm, nm);
    Bf.view_mut((0, 0), (n, n)).copy_from(&dm.B_pp);
    Bf.view_mut((0, n), (n, m)).copy_from(&dm.B_pe);
    for i in 0..m {
        Bf[(n + i, n + i)] = dm.K_d[i];
    }
    let mut S = DMatrix::<f64>::zeros(nm, nm);
    for i in 0..m {
        S[(n + i, n + i)] = dm.K_s[i];
    }
    Some((L1, L2, Bf, S))
}

/// The composite law's linear feedback at a frozen point, `tau_k = L1 X_k + L2 X_(k-1)` with
/// `X = [p; eps]` (`n x (n + m)` each): the slow gains (3.12) on the end-point error, the fast gains
/// (3.8) on the deflection, and the quasi-static deflection (3.5) through the measured `Delta p_k`.
/// The feedforward and the `c` terms are affine and left out. `None` when `A_pp` is singular.
pub fn composite_feedback(
    dm: &DiscreteModel<f64>,
    K1_bar: &DMatrix<f64>,
    K2_bar: &DMatrix<f64>,
    K1_hat: &DMatrix<f64>,
    K2_hat: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    feedback(dm, K1_bar, K2_bar, K1_hat, K2_hat).map(|(L1, L2, _, _)| (L1, L2))
}

/// Transition matrix of a sampled-data loop on any plant discretised for the zero-order hold,
/// `s_(k+1) = Phi s_k + Gamma tau_k`, under a law that reads `X_k = C s_k` and feeds back
/// `tau_k = L1 X_k + L2 X_(k-1)` (as [`composite_feedback`]): state `[s_k; X_(k-1)]`.
///
/// With the plant the law was designed on, linearised about rest without gravity, its eigenvalues
/// are those of [`sampled_data_matrix`] (the same loop in other coordinates; a test). With a finer
/// plant (more fictitious joints than the design has, `C` summing them per link) it is the loop
/// that [`crate`]'s users run on a beam: its unstable eigenvalues are the spillover.
pub fn output_feedback_loop(
    Phi: &DMatrix<f64>,
    Gamma: &DMatrix<f64>,
    C: &DMatrix<f64>,
    L1: &DMatrix<f64>,
    L2: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (ns, ny) = (Phi.nrows(), C.nrows());
    let mut M = DMatrix::<f64>::zeros(ns + ny, ns + ny);
    let top: DMatrix<f64> = Phi + Gamma * L1 * C;
    M.view_mut((0, 0), (ns, ns)).copy_from(&top);
    M.view_mut((0, ns), (ns, ny)).copy_from(&(Gamma * L2));
    M.view_mut((ns, 0), (ny, ns)).copy_from(C);
    M
}

/// The composite gains designed at the state `(x, v)` of `model`: the discrete model (2.7) there,
/// slow gains (3.12) for the double pole `z_slow`, fast gains (3.8) for `z_fast`.
pub type Design = (DiscreteModel<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// See [`Design`].
pub fn design_at(
    model: &flexarm_model::Model,
    x: &nalgebra::DVector<f64>,
    v: &nalgebra::DVector<f64>,
    T: f64,
    z_slow: f64,
    z_fast: f64,
) -> Result<Design, String> {
    let (n, m) = (model.n(), model.m());
    let mut data = flexarm_dynamics::Data::<f64>::new(model);
    let cm = flexarm_dynamics::cartesian_model(model, &mut data, x, v, 1e8).map_err(|e| e.to_string())?;
    let mut dm = DiscreteModel::<f64>::new(model, T);
    dm.update(cm).map_err(|e| e.to_string())?;
    let (mut K1, mut K2) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    crate::slow_gains(&dm.A.view((0, 0), (n, n)), &dm.B_pp, T, -2.0 * z_slow, z_slow * z_slow, &mut K1, &mut K2);
    let (mut H1, mut H2) = (DMatrix::zeros(n, m), DMatrix::zeros(n, m));
    crate::fast_gains(&dm, -2.0 * z_fast, z_fast * z_fast, &mut crate::FastWorkspace::new(n, m), &mut H1, &mut H2)
        .map_err(|e| e.to_string())?;
    Ok((dm, K1, K2, H1, H2))
}

/// Companion matrix of the frozen closed loop on the discrete model (2.7) (see the module docs).
///
/// `K1_bar, K2_bar` are the slow gains (3.12), `K1_hat, K2_hat` the fast gains (3.8). The
/// controller's quasi-static term uses the measured `Delta p_k`, as flexarm's composite controller does.
pub fn closed_loop_matrix(
    dm: &DiscreteModel<f64>,
    K1_bar: &DMatrix<f64>,
    K2_bar: &DMatrix<f64>,
    K1_hat: &DMatrix<f64>,
    K2_hat: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let (n, m, Tp) = (dm.n, dm.m, dm.T);
    let nm = n + m;
    let (L1, L2, Bf, S) = feedback(dm, K1_bar, K2_bar, K1_hat, K2_hat)?;
    let mut U = DMatrix::<f64>::zeros(nm, n);
    U.view_mut((0, 0), (n, n)).copy_from(&DMatrix::identity(n, n));
    let A2: DMatrix<f64> = &dm.A / (Tp * Tp);
    let Bt: DMatrix<f64> = &Bf / Tp;
    let G: DMatrix<f64> = &A2 + &Bt + S;
    // G X_(k+1) - (2 A2 + Bf/T + U L1) X_k - (-A2 + U L2) X_(k-1) = 0
    let UL1: DMatrix<f64> = &U * L1;
    let UL2: DMatrix<f64> = &U * L2;
    let P1: DMatrix<f64> = -(&A2 * 2.0 + &Bt + UL1);
    let P2: DMatrix<f64> = &A2 - UL2;
    companion(&G, &P1, &P2)
}

/// Transition matrix of the sampled-data loop: the continuous cartesian plant (2.5) with frozen
/// coefficients, exact zero-order-hold discretisation over `T`, and the composite law's feedback.
/// State `[X_k; X_dot_k; X_(k-1)]`.
pub fn sampled_data_matrix(
    dm: &DiscreteModel<f64>,
    K1_bar: &DMatrix<f64>,
    K2_bar: &DMatrix<f64>,
    K1_hat: &DMatrix<f64>,
    K2_hat: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let (n, Tp) = (dm.n, dm.T);
    let nm = dm.n + dm.m;
    let (L1, L2, Bf, S) = feedback(dm, K1_bar, K2_bar, K1_hat, K2_hat)?;
    let Ainv = dm.A.clone().try_inverse()?;
    // The continuous plant s_dot = Ac s + Bc tau, s = [X; X_dot], held over T.
    let mut Ac = DMatrix::<f64>::zeros(2 * nm, 2 * nm);
    Ac.view_mut((0, nm), (nm, nm)).copy_from(&DMatrix::identity(nm, nm));
    Ac.view_mut((nm, 0), (nm, nm)).copy_from(&(-(&Ainv * S)));
    Ac.view_mut((nm, nm), (nm, nm)).copy_from(&(-(&Ainv * Bf)));
    let mut Bc = DMatrix::<f64>::zeros(2 * nm, n);
    Bc.view_mut((nm, 0), (nm, n)).copy_from(&Ainv.view((0, 0), (nm, n)));
    let (Phi, Gam) = flexarm_dynamics::linear::zero_order_hold(&Ac, &Bc, Tp);
    let mut M = DMatrix::<f64>::zeros(3 * nm, 3 * nm);
    M.view_mut((0, 0), (2 * nm, 2 * nm)).copy_from(&Phi);
    let GL1 = &Gam * L1;
    let GL2 = &Gam * L2;
    // s_(k+1) = Phi s_k + Gam (L1 X_k + L2 X_(k-1)), X_k = s_k[0..nm].
    let mut top_left = M.view((0, 0), (2 * nm, nm)).into_owned();
    top_left += &GL1;
    M.view_mut((0, 0), (2 * nm, nm)).copy_from(&top_left);
    M.view_mut((0, 2 * nm), (2 * nm, nm)).copy_from(&GL2);
    M.view_mut((2 * nm, 0), (nm, nm)).copy_from(&DMatrix::identity(nm, nm));
    Some(M)
}

/// Eigen-analysis of the frozen closed loop against the placed poles `z_slow`, `z_fast`.
pub fn analyse(
    dm: &DiscreteModel<f64>,
    K1_bar: &DMatrix<f64>,
    K2_bar: &DMatrix<f64>,
    K1_hat: &DMatrix<f64>,
    K2_hat: &DMatrix<f64>,
    z_slow: f64,
    z_fast: f64,
) -> Option<Analysis> {
    let M = closed_loop_matrix(dm, K1_bar, K2_bar, K1_hat, K2_hat)?;
    let ev = eigenvalues(&M);
    let modulus = |z: &(f64, f64)| z.0.hypot(z.1);
    let rate = |z: &(f64, f64)| -modulus(z).ln();
    let spectral_radius = ev.iter().map(modulus).fold(0.0, f64::max);
    let mut by_rate = ev.clone();
    by_rate.sort_by(|a, b| rate(b).total_cmp(&rate(a)));
    let fast: Vec<(f64, f64)> = by_rate[..2 * dm.m].to_vec();
    let slow: Vec<(f64, f64)> = by_rate[2 * dm.m..].to_vec();
    let min_fast = fast.iter().map(rate).fold(f64::INFINITY, f64::min);
    let max_slow = slow.iter().map(rate).fold(0.0, f64::max);
    let separation_ratio = if dm.m == 0 { f64::INFINITY } else { min_fast / max_slow };
    let dist = |zs: &[(f64, f64)], z0: f64| zs.iter().map(|z| (z.0 - z0).hypot(z.1)).fold(0.0, f64::max);
    let slow_deviation = dist(&slow, z_slow);
    let fast_deviation = dist(&fast, z_fast);
    let sampled_eigenvalues = eigenvalues(&sampled_data_matrix(dm, K1_bar, K2_bar, K1_hat, K2_hat)?);
    let sampled_spectral_radius = sampled_eigenvalues.iter().map(modulus).fold(0.0, f64::max);
    let verdict = if !(spectral_radius < 1.0) {
        format!("UNSTABLE on the discrete model (2.7): spectral radius {spectral_radius:.4} >= 1")
    } else if !(sampled_spectral_radius < 1.0) {
        format!(
            "stable on (2.7) but UNSTABLE as a sampled-data loop: spectral radius {sampled_spectral_radius:.4} >= 1"
        )
    } else if separation_ratio >= 2.0 && slow_deviation < 0.05 && fast_deviation < 0.1 {
        format!(
            "stable, time scales separated (decay-rate ratio {separation_ratio:.2}), eigenvalues near the placed poles"
        )
    } else if separation_ratio >= 2.0 {
        format!(
            "stable, time scales separated (ratio {separation_ratio:.2}) but eigenvalues moved from the placed poles"
        )
    } else {
        format!("stable, but time scales NOT separated (decay-rate ratio {separation_ratio:.2} < 2)")
    };
    Some(Analysis {
        eigenvalues: ev,
        spectral_radius,
        slow,
        fast,
        separation_ratio,
        slow_deviation,
        fast_deviation,
        sampled_eigenvalues,
        sampled_spectral_radius,
        verdict,
    })
}

/// Designs the composite gains at the state `(x, v)` and analyses the frozen closed loop there.
pub fn analyse_state(
    model: &flexarm_model::Model,
    x: &nalgebra::DVector<f64>,
    v: &nalgebra::DVector<f64>,
    T: f64,
    z_slow: f64,
    z_fast: f64,
) -> Result<Analysis, String> {
    let (dm, K1, K2, H1, H2) = design_at(model, x, v, T, z_slow, z_fast)?;
    analyse(&dm, &K1, &K2, &H1, &H2, z_slow, z_fast).ok_or_else(|| "singular closed-loop matrix".to_string())
}
