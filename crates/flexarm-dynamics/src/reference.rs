//! Independent, deliberately naive implementations used as oracles in tests.
//!
//! They share no recursion with the fast kernels: everything is built from world-frame spatial
//! quantities, body by body, in `O((n+m)^3)` with allocation. Not for hot paths.

use crate::{Data, Real, forward_kinematics};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// World-frame joint motion vectors `S_j = (axis, p_j x axis)` (revolute) or `(0, axis)` (prismatic), at the base origin.
fn motion_vectors<T: Real>(model: &Model, data: &mut Data<T>, x: &DVector<T>) -> Vec<[Vector3<T>; 2]> {
    forward_kinematics(model, data, x);
    (0..data.bodies.len())
        .map(|j| {
            let b = &data.bodies[j];
            let z = data.R_world[j] * b.axis;
            if b.revolute { [z, data.p_world[j].cross(&z)] } else { [Vector3::zeros(), z] }
        })
        .collect()
}

/// Inertia matrix as `sum_i J_i^T I_i J_i` with 6x6 world-frame spatial inertias, plus the armature.
pub fn mass_matrix_spatial<T: Real>(model: &Model, x: &DVector<T>) -> DMatrix<T> {
    let mut data = Data::<T>::new(model);
    let S = motion_vectors(model, &mut data, x);
    let nv = model.nv();
    let mut M = DMatrix::zeros(nv, nv);
    for i in 0..data.bodies.len() {
        let b = &data.bodies[i];
        let m = b.mass;
        let c_w = data.p_world[i] + data.R_world[i] * b.com;
        let Ibar = data.R_world[i] * b.I_c * data.R_world[i].transpose();
        let I_O = Ibar + (Matrix3::identity() * c_w.dot(&c_w) - c_w * c_w.transpose()) * m;
        for k in 0..=i {
            let u = S[k];
            let f = [I_O * u[0] + c_w.cross(&u[1]) * m, u[1] * m - c_w.cross(&u[0]) * m];
            for l in 0..=i {
                let s = S[l];
                M[(data.bodies[l].coord, data.bodies[k].coord)] += s[0].dot(&f[0]) + s[1].dot(&f[1]);
            }
        }
    }
    for i in 0..nv {
        M[(i, i)] += data.armature[i];
    }
    M
}
