//! `linear::linearise` against central differences of the same kernels (the paper's arm, moving,
//! gravity on) and against the closed form of one flexible link on a hub.

use crate::linear::{linearise, zero_order_hold};
use crate::{Data, end_point, forward_dynamics};
use flexarm_model::beam::BeamRule;
use flexarm_model::generate::beam_on_hub;
use nalgebra::{DMatrix, DVector};

#[test]
fn linearisation_equals_central_differences_on_the_papers_arm() {
    let model = flexarm_model::sample::bodur_sezer_2link();
    let nv = model.nv();
    let x = DVector::from_vec(vec![0.3, 1.1, -0.02]);
    let v = DVector::from_vec(vec![0.7, -0.4, 0.3]);
    let tau = DVector::from_vec(vec![12.0, -3.0]);
    let lin = linearise(&model, &x, &v, &tau);
    let mut d = Data::<f64>::new(&model);
    let f = |d: &mut Data<f64>, x: &DVector<f64>, v: &DVector<f64>, t: &DVector<f64>| {
        let a = forward_dynamics(&model, d, x, v, t).clone();
        let mut s = DVector::zeros(2 * nv);
        s.rows_mut(0, nv).copy_from(v);
        s.rows_mut(nv, nv).copy_from(&a);
        s
    };
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for dir in 0..2 * nv + 2 {
        let (mut xp, mut vp, mut tp) = (x.clone(), v.clone(), tau.clone());
        let (mut xm, mut vm, mut tm) = (x.clone(), v.clone(), tau.clone());
        match dir {
            i if i < nv => (xp[i] += h, xm[i] -= h),
            i if i < 2 * nv => (vp[i - nv] += h, vm[i - nv] -= h),
            i => (tp[i - 2 * nv] += h, tm[i - 2 * nv] -= h),
        };
        let cd = (f(&mut d, &xp, &vp, &tp) - f(&mut d, &xm, &vm, &tm)) / (2.0 * h);
        let col = if dir < 2 * nv { lin.A.column(dir).into_owned() } else { lin.B.column(dir - 2 * nv).into_owned() };
        worst = worst.max((cd - &col).amax() / col.amax().max(1.0));
        if dir < nv {
            let pp = end_point(&model, &mut d, &xp).clone();
            let pm = end_point(&model, &mut d, &xm).clone();
            let cp = (pp - pm) / (2.0 * h);
            assert!((cp - lin.C_p.column(dir)).amax() < 1e-8, "C_p column {dir}");
        }
    }
    assert!(worst < 1e-6, "dual derivatives against central differences: {worst:e}");
    // The rates do not move the end point.
    assert_eq!(lin.C_p.columns(nv, nv).amax(), 0.0);
}

#[test]
fn one_flexible_link_on_a_hub_has_the_closed_form_linearisation() {
    // One segment by Hencky's rule: a rigid uniform rod of mass rho_A L on a root spring k = 2EI/L,
    // the hub's inertia J_h on q. About rest, without gravity:
    // M = [[J_h + I, I], [I, I]], I = rho_A L^3 / 3, K = diag(0, k); A = [[0, 1], [-M^-1 K, 0]].
    let (EI, rho_A, L, J_h) = (2.0, 3.0, 1.5, 0.7);
    let model = beam_on_hub(1, BeamRule::Hencky, EI, rho_A, L, J_h, 0.0).unwrap();
    assert_eq!((model.n(), model.m()), (1, 1));
    let z = DVector::zeros(2);
    let lin = linearise(&model, &z, &z, &DVector::zeros(1));
    let I = rho_A * L.powi(3) / 3.0;
    let k = 2.0 * EI / L;
    let M = DMatrix::from_row_slice(2, 2, &[J_h + I, I, I, I]);
    let Mi = M.try_inverse().unwrap();
    let K = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, k]);
    let mut A = DMatrix::zeros(4, 4);
    A.view_mut((0, 2), (2, 2)).copy_from(&DMatrix::identity(2, 2));
    A.view_mut((2, 0), (2, 2)).copy_from(&(-(&Mi * K)));
    let B = DMatrix::from_row_slice(4, 1, &[0.0, 0.0, Mi[(0, 0)], Mi[(1, 0)]]);
    assert!((&lin.A - &A).amax() < 1e-12 * A.amax(), "A:\n{}\nclosed form:\n{A}", lin.A);
    assert!((&lin.B - &B).amax() < 1e-12 * B.amax(), "B");
    // The tip at (L, 0): both coordinates move it by L along y.
    let C = DMatrix::from_row_slice(2, 4, &[0.0, 0.0, 0.0, 0.0, L, L, 0.0, 0.0]);
    assert!((&lin.C_p - C).amax() < 1e-14);
    // Its free mode: omega^2 = k (J_h + I) / (J_h I), the eigenvalue of -M^-1 K.
    let (Phi, Gam) = zero_order_hold(&lin.A, &lin.B, 0.01);
    let w = (k * (J_h + I) / (J_h * I)).sqrt();
    let tr = Phi.trace();
    // Eigenvalues of Phi: 1, 1 (the rigid hub) and exp(+-i w T): trace 2 + 2 cos(w T).
    assert!((tr - (2.0 + 2.0 * (w * 0.01).cos())).abs() < 1e-12, "trace {tr}");
    // Gamma of the rigid mode under a constant torque: q advances by (M^-1 B)_q T^2 / 2 + flex.
    let s: DVector<f64> = (0..40).fold(DVector::zeros(4), |s, _| &Phi * s + &Gam * 1.0);
    let sum_q = s[0] + s[1];
    // The total angle q + delta of the free system under unit torque after 0.4 s: the angular
    // momentum J_h q_dot + I (q_dot + delta_dot) grows as t, so the centroid of angle (J_h q + I (q + delta)) / (J_h + I) = t^2 / (2 (J_h + I)).
    let centroid = (J_h * s[0] + I * sum_q) / (J_h + I);
    assert!((centroid - 0.16 / (2.0 * (J_h + I))).abs() < 1e-12, "centroid {centroid}");
}
