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

/// The second difference's noise gain through the regression filter against its closed form:
/// `(1 - z^-1)^2 / (1 - a z^-1)` has the impulse response `1, a - 2, (a - 1)^2 a^(k-2)` (k >= 2), so
/// the gain of one section is `(1 - a) sqrt(1 + (a - 2)^2 + (a - 1)^4 / (1 - a^2))`; no filter: sqrt(6).
#[test]
fn the_noise_gain_is_the_closed_form() {
    use super::RegressionFilter;
    use crate::poles::Pole;
    let T = 0.005;
    assert!((RegressionFilter::second_difference_noise_gain(0.0, 0) - 6f64.sqrt()).abs() < 1e-14);
    for s in [-20.0, -100.0, -400.0] {
        let f = RegressionFilter { pole: Pole::Continuous(s), order: 1 };
        let a = f.pole_at(T).unwrap();
        let want = (1.0 - a) * (1.0 + (a - 2.0).powi(2) + (a - 1.0).powi(4) / (1.0 - a * a)).sqrt();
        let got = RegressionFilter::second_difference_noise_gain(a, 1);
        assert!((got - want).abs() < 1e-12 * want, "s = {s}: {got} against {want}");
        // A second section cuts the noise further.
        assert!(RegressionFilter::second_difference_noise_gain(a, 2) < got);
    }
    // Unstable, oscillating or out-of-range filters are refused.
    for (pole, order) in [(Pole::Continuous(10.0), 1), (Pole::Discrete(-0.5), 1), (Pole::Discrete(1.0), 1)] {
        assert!(RegressionFilter { pole, order }.pole_at(T).is_err(), "{pole:?}");
    }
    assert!(RegressionFilter { pole: Pole::Discrete(0.5), order: 0 }.pole_at(T).is_err());
    assert!(RegressionFilter { pole: Pole::Discrete(0.5), order: 5 }.pole_at(T).is_err());
}

/// The filtered regression is the convolution of the raw one with the filter's impulse response,
/// computed independently: two sections have `h_k = (1 - a)^2 (k + 1) a^k`; started at the first
/// sample's value (as if it had always been there), a constant passes unchanged.
#[test]
fn the_regression_filter_is_the_convolution_with_its_impulse_response() {
    use super::{RegressionFilter, RobustEstimation};
    use crate::poles::Pole;
    let (n, m, Tp) = (2usize, 1usize, 0.005);
    let N = n + m;
    let robust = RobustEstimation {
        filter: Some(RegressionFilter { pole: Pole::Discrete(0.6), order: 2 }),
        ..RobustEstimation::default()
    };
    let config = AdaptiveConfig { robust, ..AdaptiveConfig::bodur_sezer_1993() };
    let theta0 = DMatrix::from_fn(N, N + 1, |i, j| if i == j { 1.0 } else { 0.0 });
    let mut core = AdaptiveCore::<f64>::new(n, m, &[400.0], &[0.0], &config, Tp, theta0).unwrap();
    let a: f64 = 0.6;
    let raw = |k: usize, i: usize| (0.3 * k as f64 + i as f64).sin() + 0.1 * i as f64;
    let len = 40;
    for k in 0..len {
        for i in 0..N {
            core.y[i] = raw(k, i);
            core.phi[i] = 2.0 * raw(k, i) - 1.0;
        }
        core.filter_regression();
        for i in 0..N {
            // The first sample stands for the whole past: its weight is the tail of h.
            let h = |j: usize| (1.0 - a).powi(2) * (j + 1) as f64 * a.powi(j as i32);
            let tail: f64 = 1.0 - (0..k).map(h).sum::<f64>();
            let want_y: f64 = (0..k).map(|j| h(j) * raw(k - j, i)).sum::<f64>() + tail * raw(0, i);
            assert!((core.y[i] - want_y).abs() < 1e-12, "k {k} y[{i}]: {} against {want_y}", core.y[i]);
            let want_phi = 2.0 * want_y - 1.0;
            assert!((core.phi[i] - want_phi).abs() < 1e-12, "k {k} phi[{i}]");
        }
    }
}
