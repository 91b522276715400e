//! The Kalman filter against answers computed another way: the closed-form scalar Riccati root,
//! the doubling solution of the DARE, the batch update, and the whiteness of its innovations.
#![allow(non_snake_case)]

use crate::kalman::{Kalman, autocorrelation, dare_filter, steady_gain};
use nalgebra::{DMatrix, DVector};

/// A seeded standard normal stream (Box-Muller on `flexarm_numeric::rng::XorShift64Star`).
fn normals(seed: u64) -> impl FnMut() -> f64 {
    let mut s = flexarm_numeric::rng::XorShift64Star::new(seed);
    move || {
        let (u1, u2) = (s.uniform(), s.uniform());
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
}

/// Two lightly damped oscillators (1 and 3 rad/s, coupled), sampled at 0.1 s by a Taylor series
/// of the exponential, positions measured: an observable 4-state plant.
fn plant() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let Ac = DMatrix::from_row_slice(
        4,
        4,
        &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 0.2, -0.05, 0.0, 0.2, -9.0, 0.0, -0.1],
    );
    let T = 0.1;
    let mut F = DMatrix::identity(4, 4);
    let mut term = DMatrix::identity(4, 4);
    for k in 1..30 {
        term = &term * &Ac * (T / k as f64);
        F += &term;
    }
    let H = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    // Q from a white acceleration on each oscillator, held over the period.
    let G = DMatrix::from_row_slice(4, 2, &[T * T / 2.0, 0.0, 0.0, T * T / 2.0, T, 0.0, 0.0, T]);
    let Q = &G * DMatrix::from_diagonal(&DVector::from_vec(vec![0.04, 0.09])) * G.transpose();
    let R = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-3, 4e-4]));
    (F, H, Q, R)
}

/// One filter step with the scalar updates: every row of `H` in turn, innovations against the
/// current estimate (a linear `H`: the batch update exactly).
fn step(kf: &mut Kalman<f64>, H: &DMatrix<f64>, R: &DMatrix<f64>, z: &DVector<f64>, out: &mut [f64]) {
    for i in 0..H.nrows() {
        let h: Vec<f64> = H.row(i).iter().copied().collect();
        let e = z[i] - (H.row(i) * kf.state())[0];
        out[i] = kf.update_scalar(&h, R[(i, i)], e).unwrap().normalised;
    }
}

#[test]
fn scalar_riccati_matches_its_closed_form() {
    // P = a^2 P r / (P + r) + q: the positive root of P^2 + (r (1 - a^2) - q) P - q r = 0.
    for (a, q, r) in [(0.9f64, 0.1f64, 1.0f64), (1.0, 1e-4, 1e-2), (1.2, 0.5, 0.3)] {
        let b = r * (1.0 - a * a) - q;
        let closed = (-b + (b * b + 4.0 * q * r).sqrt()) / 2.0;
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        let P = dare_filter(&m(a), &m(1.0), &m(q), &m(r), 60).unwrap()[(0, 0)];
        assert!((P - closed).abs() <= 1e-12 * closed, "a {a}: doubling {P} against closed form {closed}");
        // The filter's own recursion converges to the same root.
        let mut kf = Kalman::new(DVector::zeros(1), m(10.0));
        for _ in 0..2000 {
            kf.predict(&m(a), &m(q));
            kf.update_scalar(&[1.0], r, 0.0).unwrap();
        }
        kf.predict(&m(a), &m(q));
        let Pf = kf.covariance()[(0, 0)];
        assert!((Pf - closed).abs() <= 1e-10 * closed, "a {a}: recursion {Pf} against {closed}");
    }
}

#[test]
fn steady_gain_is_the_doubling_solution_of_the_dare() {
    let (F, H, Q, R) = plant();
    let P = dare_filter(&F, &H, &Q, &R, 60).expect("converges");
    // The DARE's residual.
    let S = &H * &P * H.transpose() + &R;
    let rhs =
        &F * &P * F.transpose() - &F * &P * H.transpose() * S.try_inverse().unwrap() * &H * &P * F.transpose() + &Q;
    assert!((&rhs - &P).norm() <= 1e-12 * P.norm(), "DARE residual {:e}", (&rhs - &P).norm());
    // The filter, iterated from a far covariance, reaches it (a priori) and its gain.
    let mut kf = Kalman::new(DVector::zeros(4), DMatrix::identity(4, 4) * 50.0);
    let mut e = [0.0; 2];
    let z = DVector::zeros(2);
    for _ in 0..3000 {
        kf.predict(&F, &Q);
        step(&mut kf, &H, &R, &z, &mut e);
    }
    kf.predict(&F, &Q);
    let Pf = kf.covariance().clone();
    assert!((&Pf - &P).norm() <= 1e-9 * P.norm(), "recursion against doubling: {:e}", (&Pf - &P).norm());
    let K = steady_gain(&P, &H, &R).unwrap();
    let Kf = steady_gain(&Pf, &H, &R).unwrap();
    assert!((&K - &Kf).norm() <= 1e-9 * K.norm());
    // A stable estimation error: the spectral radius of (I - K H) F is below one.
    let E = (DMatrix::identity(4, 4) - &K * &H) * &F;
    let radius = E.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
    assert!(radius < 1.0, "error dynamics radius {radius}");
}

#[test]
fn scalar_updates_equal_the_batch_update() {
    let (_, H, _, R) = plant();
    let mut next = normals(5);
    let L = DMatrix::from_fn(4, 4, |_, _| next());
    let P0 = &L * L.transpose() + DMatrix::identity(4, 4) * 0.1;
    let s0 = DVector::from_fn(4, |_, _| next());
    let z = DVector::from_fn(2, |_, _| next());
    let mut kf = Kalman::new(s0.clone(), P0.clone());
    let mut e = [0.0; 2];
    step(&mut kf, &H, &R, &z, &mut e);
    // The batch form, by an explicit inverse.
    let S = &H * &P0 * H.transpose() + &R;
    let K = &P0 * H.transpose() * S.try_inverse().unwrap();
    let s = &s0 + &K * (&z - &H * &s0);
    let P = &P0 - &K * &H * &P0;
    assert!((kf.state() - &s).norm() <= 1e-12 * s.norm(), "state {:e}", (kf.state() - &s).norm());
    assert!((kf.covariance() - &P).norm() <= 1e-12 * P.norm(), "covariance {:e}", (kf.covariance() - &P).norm());
    // Refusals change nothing.
    let before = kf.covariance().clone();
    assert!(kf.update_scalar(&[f64::NAN, 0.0, 0.0, 0.0], 1.0, 0.0).is_none());
    assert!(kf.update_scalar(&[1.0, 0.0, 0.0, 0.0], -1e9, 0.0).is_none());
    assert!(kf.update_scalar(&[0.0; 4], 0.0, 1.0).is_none(), "zero variance");
    assert_eq!(kf.covariance(), &before);
}

/// Runs the plant with seeded noise and a filter designed with `R * r_scale`; the normalised
/// innovations of each channel after a burn-in.
fn innovations(r_scale: f64, n: usize) -> [Vec<f64>; 2] {
    let (F, H, Q, R) = plant();
    let Lq = Q.clone().cholesky().map(|c| c.l()).unwrap_or_else(|| {
        // Q is rank 2: its square root through the eigen decomposition.
        let e = Q.clone().symmetric_eigen();
        &e.eigenvectors * DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()))
    });
    let mut w = normals(11);
    let mut s = DVector::from_vec(vec![0.3, -0.2, 0.0, 0.1]);
    let mut kf = Kalman::new(DVector::zeros(4), DMatrix::identity(4, 4));
    let Rd = &R * r_scale;
    let mut out = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut e = [0.0; 2];
    for k in 0..n + 200 {
        let z = &H * &s + DVector::from_fn(2, |i, _| R[(i, i)].sqrt() * w());
        step(&mut kf, &H, &Rd, &z, &mut e);
        if k >= 200 {
            out[0].push(e[0]);
            out[1].push(e[1]);
        }
        kf.predict(&F, &Q);
        kf.propagate(&F);
        s = &F * &s + &Lq * DVector::from_fn(4, |_, _| w());
    }
    out
}

#[test]
fn innovations_are_white_with_unit_variance_and_a_mistuned_filter_is_caught() {
    let n = 20_000;
    let bound = 3.0 / (n as f64).sqrt();
    for (c, e) in innovations(1.0, n).iter().enumerate() {
        let rho = autocorrelation(e, 10);
        assert!(rho.iter().all(|r| r.abs() < bound), "channel {c}: {rho:?} beyond +-{bound:.4}");
        let var = e.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 3.0 * (2.0 / n as f64).sqrt(), "channel {c}: variance {var}");
    }
    // Designed for a hundred times the real sensor noise, the filter is too slow: its innovations
    // are correlated and too small, and the same checks fail.
    let bad = innovations(100.0, n);
    let rho = autocorrelation(&bad[0], 10);
    assert!(rho[0].abs() > 10.0 * bound, "a mistuned filter's lag-1 correlation {} should be large", rho[0]);
}
