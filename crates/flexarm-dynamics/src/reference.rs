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

/// `[a]x` as a 3x3 matrix.
fn skew<T: Real>(a: &Vector3<T>) -> Matrix3<T> {
    Matrix3::new(T::zero(), -a.z, a.y, a.z, T::zero(), -a.x, -a.y, a.x, T::zero())
}

/// 4x4 homogeneous transform of rotation `R` and translation `p`.
fn homogeneous<T: Real>(R: &Matrix3<T>, p: &Vector3<T>) -> nalgebra::Matrix4<T> {
    let mut M = nalgebra::Matrix4::identity();
    M.fixed_view_mut::<3, 3>(0, 0).copy_from(R);
    M.fixed_view_mut::<3, 1>(0, 3).copy_from(p);
    M
}

/// The dynamics as Fu, Gonzalez & Lee write the Lagrange-Euler equations (5.3-57)-(5.3-61), literally:
/// `D_ik = sum_(j >= max(i,k)) Tr(dT_j/dq_k J_j dT_j/dq_i^T)` (5.3-59),
/// `h_ikm = sum_(j >= max(i,k,m)) Tr(d2T_j/dq_k dq_m J_j dT_j/dq_i^T)` (5.3-61),
/// `c_i = -sum_(j >= i) m_j g^T dT_j/dq_i rbar_j` (5.3-60), with 4x4 homogeneous transforms
/// `0T_j` built here from the joint origins (Rodrigues' formula, not the kernels' kinematics), their
/// derivatives `dT_j/dq_k = S_k 0T_j` and `d2T_j/dq_k dq_m = S_min(k,m) S_max(k,m) 0T_j` with the
/// joints' 4x4 world twists `S_k`, and pseudo-inertias `J_j = [tr(I_o)/2 - I_o, m c; m c^T, m]`.
///
/// Returns `(D, h, c)` over all `n + m` coordinates (the armature on the diagonal of `D`), so that
/// `D a + h + c` equals RNEA's `A(x) a + C(x, v)` of eq. (2.1). `O((n+m)^4)` by construction:
/// the seed's O(n^4) method, an oracle and an operation-count subject, never a hot path.
pub fn lagrange_euler<T: Real>(model: &Model, x: &DVector<T>, v: &DVector<T>) -> (DMatrix<T>, DVector<T>, DVector<T>) {
    let data = Data::<T>::new(model);
    let nb = data.bodies.len();
    let nv = model.nv();
    // 0T_j, body by body along the chain.
    let mut T_w: Vec<nalgebra::Matrix4<T>> = Vec::with_capacity(nb);
    let mut S: Vec<nalgebra::Matrix4<T>> = Vec::with_capacity(nb);
    let mut parent = nalgebra::Matrix4::<T>::identity();
    for b in &data.bodies {
        let q = x[b.coord];
        let joint = if b.revolute {
            let K = skew(&b.axis);
            let R = Matrix3::identity() + K * q.sin() + K * K * (T::one() - q.cos());
            homogeneous(&R, &Vector3::zeros())
        } else {
            homogeneous(&Matrix3::identity(), &(b.axis * q))
        };
        let Tj = parent * homogeneous(&b.origin_rot, &b.origin_pos) * joint;
        // The joint's world twist: the axis through the body origin.
        let R = Tj.fixed_view::<3, 3>(0, 0).clone_owned();
        let p = Tj.fixed_view::<3, 1>(0, 3).clone_owned();
        let z = R * b.axis;
        let mut Sj = nalgebra::Matrix4::zeros();
        if b.revolute {
            Sj.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&z));
            Sj.fixed_view_mut::<3, 1>(0, 3).copy_from(&(-z.cross(&p)));
        } else {
            Sj.fixed_view_mut::<3, 1>(0, 3).copy_from(&z);
        }
        S.push(Sj);
        T_w.push(Tj);
        parent = Tj;
    }
    // Pseudo-inertias (Fu 3.2-18) from the inertia about the body origin.
    let two = T::one() + T::one();
    let J: Vec<nalgebra::Matrix4<T>> = data
        .bodies
        .iter()
        .map(|b| {
            let tr = b.I_o.trace();
            let mut Jj = nalgebra::Matrix4::zeros();
            Jj.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * (tr / two) - b.I_o));
            Jj.fixed_view_mut::<3, 1>(0, 3).copy_from(&b.h);
            Jj.fixed_view_mut::<1, 3>(3, 0).copy_from(&b.h.transpose());
            Jj[(3, 3)] = b.mass;
            Jj
        })
        .collect();
    let trace_prod = |A: &nalgebra::Matrix4<T>, Jj: &nalgebra::Matrix4<T>, B: &nalgebra::Matrix4<T>| {
        (A * Jj * B.transpose()).trace()
    };
    // dT_j/dq_k (k <= j).
    let dT: Vec<Vec<nalgebra::Matrix4<T>>> = (0..nb).map(|j| (0..=j).map(|k| S[k] * T_w[j]).collect()).collect();
    let mut D = DMatrix::zeros(nv, nv);
    let mut h = DVector::zeros(nv);
    let mut c = DVector::zeros(nv);
    let g = &data.gravity;
    let g4 = nalgebra::Vector4::new(g.x, g.y, g.z, T::zero());
    for i in 0..nb {
        let ci = data.bodies[i].coord;
        for k in 0..nb {
            let ck = data.bodies[k].coord;
            // (5.3-59)
            let mut d = T::zero();
            for j in i.max(k)..nb {
                d += trace_prod(&dT[j][k], &J[j], &dT[j][i]);
            }
            D[(ci, ck)] = d;
            // (5.3-61), summed with the rates: h_i = sum_k sum_m h_ikm v_k v_m.
            for m in 0..nb {
                let cm = data.bodies[m].coord;
                let (lo, hi) = (k.min(m), k.max(m));
                let mut him = T::zero();
                for j in i.max(hi)..nb {
                    let d2 = S[lo] * S[hi] * T_w[j];
                    him += trace_prod(&d2, &J[j], &dT[j][i]);
                }
                h[ci] += him * v[ck] * v[cm];
            }
        }
        // (5.3-60)
        let mut ci_val = T::zero();
        for j in i..nb {
            let b = &data.bodies[j];
            let rbar = nalgebra::Vector4::new(b.com.x, b.com.y, b.com.z, T::one());
            ci_val -= b.mass * g4.dot(&(dT[j][i] * rbar));
        }
        c[ci] = ci_val;
    }
    for (k, a) in data.armature.iter().enumerate() {
        D[(k, k)] += *a;
    }
    (D, h, c)
}
