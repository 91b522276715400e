//! The regression (4.1)-(4.4) by hand: after three samples the core's `y` and `phi` are the
//! printed formulas applied to the recorded measurements and torques, for both pairings.

use super::core::AdaptiveCore;
use super::{AdaptiveConfig, Pairing};
use nalgebra::{DMatrix, DVector};

/// `y_k = T^-1 (X_k - 2 X_(k-1) + X_(k-2))` and, centred, `phi = [T (tau_(k-1) + tau_(k-2)) / 2;
/// -T K_s eps_(k-1) - K_d (eps_k - eps_(k-2)) / 2]`, literally `[T tau_(k-1); -T K_s eps_k -
/// K_d (eps_k - eps_(k-1))]`, with `tau_(k-1)` the torque computed at sample `k - 1` (held over
/// the period that ends at `t_k`). Three joints, two springs, distinct values everywhere.
#[test]
fn the_regression_is_the_printed_one_for_both_pairings() {
    let (n, m, Tp) = (3usize, 2usize, 0.005);
    let (K_s, K_d) = ([400.0, 250.0], [1.5, 0.7]);
    let N = n + m;
    let theta0 =
        DMatrix::from_fn(N, N + 1, |i, j| if i == j { 0.5 + 0.1 * i as f64 } else { 0.01 / (1.0 + (i + j) as f64) });
    let xs: Vec<DVector<f64>> = (0..4)
        .map(|k| {
            DVector::from_fn(N, |i, _| {
                0.3 + 0.07 * i as f64 + 0.002 * ((k * (i + 1)) as f64).powi(2) + 0.001 * k as f64
            })
        })
        .collect();
    for pairing in [Pairing::Centred, Pairing::Literal] {
        let config = AdaptiveConfig { pairing, ..AdaptiveConfig::bodur_sezer_1993() };
        let mut core = AdaptiveCore::<f64>::new(n, m, &K_s, &K_d, &config, Tp, theta0.clone()).unwrap();
        let pd = DVector::from_element(n, 0.31);
        let mut taus = Vec::new();
        for (k, x) in xs.iter().enumerate().take(3) {
            let (p, eps) = (x.rows(0, n).into_owned(), x.rows(n, m).into_owned());
            taus.push(core.step(k, &p, &eps, &pd, &pd, &pd).clone());
        }
        // The fourth sample's regression, read back before its law runs.
        let (p, eps) = (xs[3].rows(0, n).into_owned(), xs[3].rows(n, m).into_owned());
        core.update_estimator(&p, &eps, &pd);
        let k = 3;
        for i in 0..N {
            let want = (xs[k][i] - 2.0 * xs[k - 1][i] + xs[k - 2][i]) / Tp;
            assert!(
                (core.y[i] - want).abs() < 1e-9 * want.abs().max(1.0),
                "{pairing:?} y[{i}] {} vs {want}",
                core.y[i]
            );
        }
        for i in 0..n {
            let want = match pairing {
                Pairing::Centred => Tp * (taus[2][i] + taus[1][i]) / 2.0,
                Pairing::Literal => Tp * taus[2][i],
            };
            assert!(
                (core.phi[i] - want).abs() < 1e-12 * want.abs().max(1.0),
                "{pairing:?} phi[{i}] {} vs {want}",
                core.phi[i]
            );
        }
        for j in 0..m {
            let e = |s: usize| xs[s][n + j];
            let want = match pairing {
                Pairing::Centred => -Tp * K_s[j] * e(k - 1) - K_d[j] * (e(k) - e(k - 2)) / 2.0,
                Pairing::Literal => -Tp * K_s[j] * e(k) - K_d[j] * (e(k) - e(k - 1)),
            };
            let got = core.phi[n + j];
            assert!((got - want).abs() < 1e-12 * want.abs().max(1.0), "{pairing:?} phi[{}] {got} vs {want}", n + j);
        }
    }
}
