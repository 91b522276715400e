//! Unit tests of the private helpers; the physics is tested against oracles in `tests/`.

use crate::dynamics::cholesky_solve;
use crate::{Real, axis_angle};
use nalgebra::{DMatrix, DVector, Vector3};

#[test]
fn rodrigues_is_a_rotation_about_the_axis() {
    let a = Vector3::new(1.0, 2.0, -0.5).normalize();
    let r = axis_angle(&a, 0.7_f64);
    assert!((r * r.transpose() - nalgebra::Matrix3::identity()).norm() < 1e-15);
    assert!((r * a - a).norm() < 1e-15);
    let expect = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), 0.7);
    assert!((r - expect.matrix()).norm() < 1e-15);
}

fn solve<T: Real>(A: DMatrix<T>, b: DVector<T>) -> DVector<T> {
    let mut L = DMatrix::zeros(A.nrows(), A.nrows());
    let mut x = b;
    cholesky_solve(&A, &mut L, &mut x);
    x
}

#[test]
fn cholesky_solves_spd_and_flags_indefinite_with_nan() {
    let A = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
    let b = DVector::from_vec(vec![1.0, -2.0, 0.5]);
    let x = solve(A.clone(), b.clone());
    assert!((&A * &x - &b).norm() < 1e-14);
    let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let x = solve(bad, DVector::from_vec(vec![1.0, 1.0]));
    assert!(x.iter().any(|v: &f64| v.is_nan()), "an indefinite matrix must not give a finite answer");
}
