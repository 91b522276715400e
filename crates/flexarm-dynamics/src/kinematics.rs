//! Forward kinematics, the end-point map (2.3), its Jacobian and `J_dot x_dot` (2.4).
//!
//! World-frame (base-frame) quantities; the end-point Jacobian is the classical one, the
//! derivative of the task coordinates `p`, not a spatial or body Jacobian.

use crate::small::{cross, mm, mv};
use crate::{Data, Real, axis_angle, check_sizes};
use flexarm_model::{Model, TaskSpace};
use nalgebra::{DVector, Matrix3, Vector3};

/// Placements of every body frame, local and in the base frame, at `x = [q; delta]`.
///
/// Writes `R_local`, `p_local`, `R_world`, `p_world`, `end_pos`, `end_rot_world`.
pub fn forward_kinematics<T: Real>(model: &Model, data: &mut Data<T>, x: &DVector<T>) {
    check_sizes(model, data, x);
    local_placements(data, x);
    world_placements(data);
}

/// The base-frame placements (`R_world`, `p_world`, `end_pos`, `end_rot_world`) from the local
/// ones of the last [`local_placements`].
pub(crate) fn world_placements<T: Real>(data: &mut Data<T>) {
    if data.planar {
        planar_placements(data);
        return;
    }
    let mut R_p = Matrix3::identity();
    let mut p_p = Vector3::zeros();
    for i in 0..data.bodies.len() {
        if i == 0 {
            // The base frame is the identity: no product needed.
            R_p = data.R_local[0];
            p_p = data.p_local[0];
        } else {
            p_p += mv(&R_p, &data.p_local[i]);
            let b = &data.bodies[i];
            R_p = match (b.axis_k, b.origin_identity) {
                // R_p R_k(q): two columns of R_p mixed (12 multiplications instead of 27).
                (Some(k), true) => {
                    let R = &data.R_local[i];
                    let (a, bb) = ((k + 1) % 3, (k + 2) % 3);
                    mix_columns(&R_p, k, R[(a, a)], R[(bb, a)], true)
                }
                _ => mm(&R_p, &data.R_local[i]),
            };
        }
        data.R_world[i] = R_p;
        data.p_world[i] = p_p;
    }
    let b = data.end_body;
    data.end_pos = data.p_world[b] + mv(&data.R_world[b], &data.end_offset);
    data.end_rot_world = mm(&data.R_world[b], &data.end_rot);
}

/// The world placements of a planar chain (every rotation about z): the rotations composed as
/// `(cos, sin)` pairs (4 multiplications a body instead of 27), the origins moved by their 2-D
/// rotation (4 instead of 9; z offsets only add). The matrices written are those rotations.
fn planar_placements<T: Real>(data: &mut Data<T>) {
    let (zero, one) = (T::zero(), T::one());
    let rot = |c: T, s: T| Matrix3::new(c, -s, zero, s, c, zero, zero, zero, one);
    let (mut c, mut s) = (one, zero);
    let mut p = Vector3::zeros();
    for i in 0..data.bodies.len() {
        let (R, o) = (&data.R_local[i], data.p_local[i]);
        if i == 0 {
            p = o;
            (c, s) = (R[(0, 0)], R[(1, 0)]);
        } else {
            p = Vector3::new(p.x + (c * o.x - s * o.y), p.y + (s * o.x + c * o.y), p.z + o.z);
            let (cl, sl) = (R[(0, 0)], R[(1, 0)]);
            (c, s) = (c * cl - s * sl, s * cl + c * sl);
        }
        data.R_world[i] = rot(c, s);
        data.p_world[i] = p;
    }
    let b = data.end_body;
    let (R, pb, o) = (&data.R_world[b], data.p_world[b], data.end_offset);
    let (c, s) = (R[(0, 0)], R[(1, 0)]);
    data.end_pos = Vector3::new(pb.x + (c * o.x - s * o.y), pb.y + (s * o.x + c * o.y), pb.z + o.z);
    let (ce, se) = (data.end_rot[(0, 0)], data.end_rot[(1, 0)]);
    data.end_rot_world = rot(c * ce - s * se, s * ce + c * se);
}

/// `M R_k(angle)` for the rotation about `+e_k` with `(cos, sin) = (c, s)`: with `(a, b)` the
/// axes after `k` (cyclically), column `a` becomes `M_a c + M_b s` and column `b` becomes
/// `M_b c - M_a s`; column `k` stays. When `mul` is false, `M` is the identity and the rotation
/// is written without products.
#[inline(always)]
pub(crate) fn mix_columns<T: Real>(M: &Matrix3<T>, k: usize, c: T, s: T, mul: bool) -> Matrix3<T> {
    // Constant column indices per axis, so that each case compiles to straight-line code.
    match k {
        0 => mix::<T, 1, 2>(M, c, s, mul),
        1 => mix::<T, 2, 0>(M, c, s, mul),
        _ => mix::<T, 0, 1>(M, c, s, mul),
    }
}

#[inline(always)]
fn mix<T: Real, const A: usize, const B: usize>(M: &Matrix3<T>, c: T, s: T, mul: bool) -> Matrix3<T> {
    let mut R = *M;
    if mul {
        for r in 0..3 {
            let (ma, mb) = (M[(r, A)], M[(r, B)]);
            R[(r, A)] = ma * c + mb * s;
            R[(r, B)] = mb * c - ma * s;
        }
    } else {
        R[(A, A)] = c;
        R[(B, A)] = s;
        R[(A, B)] = -s;
        R[(B, B)] = c;
    }
    R
}

/// Local placements only (used by the dynamics recursions, which work in body frames).
#[inline]
pub(crate) fn local_placements<T: Real>(data: &mut Data<T>, x: &DVector<T>) {
    for (i, b) in data.bodies.iter().enumerate() {
        let qi = x[b.coord];
        if b.rot_z {
            // Rz(yaw_o) Rz(q) = Rz(yaw_o + q), composed as (cos, sin) pairs.
            let (s, co) = qi.sin_cos();
            let (c0, s0) = (b.origin_rot[(0, 0)], b.origin_rot[(1, 0)]);
            let (c, sn) = (c0 * co - s0 * s, s0 * co + c0 * s);
            let (zero, one) = (T::zero(), T::one());
            data.R_local[i] = Matrix3::new(c, -sn, zero, sn, c, zero, zero, zero, one);
            data.p_local[i] = b.origin_pos;
        } else if let Some(k) = b.axis_k {
            // origin_rot * R_k(q): R_k turns column a into b (a, b the axes after k, cyclically),
            // so the product mixes those two columns of origin_rot (or is R_k itself).
            let (s, co) = qi.sin_cos();
            data.R_local[i] = if b.origin_identity {
                mix_columns(&Matrix3::identity(), k, co, s, false)
            } else {
                mix_columns(&b.origin_rot, k, co, s, true)
            };
            data.p_local[i] = b.origin_pos;
        } else if b.revolute {
            data.R_local[i] = mm(&b.origin_rot, &axis_angle(&b.axis, qi));
            data.p_local[i] = b.origin_pos;
        } else {
            data.R_local[i] = b.origin_rot;
            data.p_local[i] = b.origin_pos + mv(&b.origin_rot, &(b.axis * qi));
        }
    }
}

/// Task coordinates of the end point, `p = f(q, delta)` of eq. (2.3), into `data.p`.
pub fn end_point<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>) -> &'a DVector<T> {
    forward_kinematics(model, data, x);
    write_task_point(model, data);
    &data.p
}

fn write_task_point<T: Real>(model: &Model, data: &mut Data<T>) {
    let e = data.end_pos;
    match model.task_space() {
        TaskSpace::PlanarXY => {
            data.p[0] = e.x;
            data.p[1] = e.y;
        }
        TaskSpace::PlanarXYTheta => {
            data.p[0] = e.x;
            data.p[1] = e.y;
            data.p[2] = data.end_rot_world[(1, 0)].atan2(data.end_rot_world[(0, 0)]);
        }
        TaskSpace::Position => {
            data.p.fixed_rows_mut::<3>(0).copy_from(&e);
        }
        TaskSpace::PositionYawPitchRoll | TaskSpace::PositionYawPitch => {
            data.p.fixed_rows_mut::<3>(0).copy_from(&e);
            let phi = crate::orientation::yaw_pitch_roll(&data.end_rot_world);
            for r in 3..data.p.len() {
                data.p[r] = phi[r - 3];
            }
        }
    }
}

/// Geometric Jacobian of the end frame, into `data.J6` (also computes the placements).
///
/// Column `k` holds the end point's linear velocity (rows 0..3) and the end frame's angular
/// velocity (rows 3..6), in base axes, per unit rate of coordinate `k`.
pub fn frame_jacobian<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>) -> &'a nalgebra::DMatrix<T> {
    forward_kinematics(model, data, x);
    let e = data.end_pos;
    let (zero, one) = (T::zero(), T::one());
    // Column-major with 6 rows: column `k` is `J[6k..6k + 6]`. A slice fill (a memset; nalgebra's
    // `fill` walks the matrix element by element) and one bounds check per column.
    let J = data.J6.as_mut_slice();
    J.fill(zero);
    for i in 0..=data.end_body {
        let b = &data.bodies[i];
        let col: &mut [T] = &mut J[6 * b.coord..6 * b.coord + 6];
        if data.planar {
            // z = (0, 0, 1) exactly: z x r = (-r_y, r_x, 0).
            let r = e - data.p_world[i];
            col[0] = -r.y;
            col[1] = r.x;
            col[5] = one;
            continue;
        }
        let R = &data.R_world[i];
        let z = if b.axis_z { Vector3::new(R[(0, 2)], R[(1, 2)], R[(2, 2)]) } else { mv(R, &b.axis) };
        if b.revolute {
            let v = cross(&z, &(e - data.p_world[i]));
            col[..3].copy_from_slice(v.as_slice());
            col[3..].copy_from_slice(z.as_slice());
        } else {
            col[..3].copy_from_slice(z.as_slice());
        }
    }
    &data.J6
}

/// End-point Jacobian `[J_q J_delta] = d p / d x` of eq. (2.4), into `data.J` (also computes `data.p`).
///
/// Columns are in coordinate order `[q; delta]`; bodies beyond the end point give zero columns.
/// Built from [`frame_jacobian`]; the yaw-pitch-roll rows are `S(Phi)` times the angular rows.
pub fn jacobian<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>) -> &'a nalgebra::DMatrix<T> {
    frame_jacobian(model, data, x);
    write_task_point(model, data);
    let ts = model.task_space();
    let S = if ts == TaskSpace::PositionYawPitchRoll || ts == TaskSpace::PositionYawPitch {
        let phi = crate::orientation::yaw_pitch_roll(&data.end_rot_world);
        crate::orientation::ypr_rate_map(&phi)
    } else {
        Matrix3::identity()
    };
    for col in 0..data.J6.ncols() {
        let lin: Vector3<T> = data.J6.fixed_view::<3, 1>(0, col).into_owned();
        let ang: Vector3<T> = data.J6.fixed_view::<3, 1>(3, col).into_owned();
        write_task_column(ts, &mut data.J, col, &lin, &ang, &S);
    }
    &data.J
}

#[inline]
fn write_task_column<T: Real>(
    ts: TaskSpace,
    J: &mut nalgebra::DMatrix<T>,
    col: usize,
    lin: &Vector3<T>,
    ang: &Vector3<T>,
    S: &Matrix3<T>,
) {
    match ts {
        TaskSpace::PlanarXY => {
            J[(0, col)] = lin.x;
            J[(1, col)] = lin.y;
        }
        TaskSpace::PlanarXYTheta => {
            J[(0, col)] = lin.x;
            J[(1, col)] = lin.y;
            J[(2, col)] = ang.z;
        }
        TaskSpace::Position => {
            for r in 0..3 {
                J[(r, col)] = lin[r];
            }
        }
        TaskSpace::PositionYawPitchRoll | TaskSpace::PositionYawPitch => {
            let a = S * ang;
            for r in 0..3 {
                J[(r, col)] = lin[r];
            }
            for r in 3..J.nrows() {
                J[(r, col)] = a[r - 3];
            }
        }
    }
}

/// The end point's linear acceleration, the end frame's angular acceleration and angular velocity
/// at `x_ddot = 0` (world frame), by the classical acceleration recursion; computes the placements.
fn end_accelerations<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
) -> (Vector3<T>, Vector3<T>, Vector3<T>) {
    check_sizes(model, data, v);
    end_point(model, data, x);
    let mut w_p = Vector3::zeros();
    let mut al_p = Vector3::zeros();
    let mut a_p = Vector3::zeros();
    let mut o_p = Vector3::zeros();
    for i in 0..=data.end_body {
        let b = &data.bodies[i];
        let qd = v[b.coord];
        let z = data.R_world[i] * b.axis;
        let r = data.p_world[i] - o_p;
        let mut a_i = a_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r));
        if b.revolute {
            let zq = z * qd;
            al_p += w_p.cross(&zq);
            w_p += zq;
        } else {
            a_i += w_p.cross(&(z * qd)) * (T::one() + T::one());
        }
        a_p = a_i;
        o_p = data.p_world[i];
    }
    let r = data.end_pos - o_p;
    let a_e = a_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r));
    (a_e, al_p, w_p)
}

/// Geometric velocity-product term `N_dot q_dot` of the end frame (Fu 5.7-33): the end point's
/// linear acceleration (rows 0..3) and the end frame's angular acceleration (rows 3..6) at
/// `x_ddot = 0`, in base axes. Also computes the placements.
pub fn frame_jdot_v<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
) -> nalgebra::Vector6<T> {
    let (a_e, al, _) = end_accelerations(model, data, x, v);
    nalgebra::Vector6::new(a_e.x, a_e.y, a_e.z, al.x, al.y, al.z)
}

/// Velocity-product term `J_dot x_dot` of eq. (2.4): the task acceleration at `x_ddot = 0`, into `data.Jdv`.
///
/// Computed by the classical acceleration recursion (world frame), not by differentiating `J`.
pub fn jdot_v<'a, T: Real>(model: &Model, data: &'a mut Data<T>, x: &DVector<T>, v: &DVector<T>) -> &'a DVector<T> {
    let (a_e, al_p, w_p) = end_accelerations(model, data, x, v);
    match model.task_space() {
        TaskSpace::PlanarXY => {
            data.Jdv[0] = a_e.x;
            data.Jdv[1] = a_e.y;
        }
        TaskSpace::PlanarXYTheta => {
            data.Jdv[0] = a_e.x;
            data.Jdv[1] = a_e.y;
            data.Jdv[2] = al_p.z;
        }
        TaskSpace::Position => data.Jdv.fixed_rows_mut::<3>(0).copy_from(&a_e),
        TaskSpace::PositionYawPitchRoll | TaskSpace::PositionYawPitch => {
            // Phi_ddot = S (Omega_dot - B_dot Phi_dot), with Omega = B(Phi) Phi_dot (Fu eq. 5.7-6).
            let phi = crate::orientation::yaw_pitch_roll(&data.end_rot_world);
            let S = crate::orientation::ypr_rate_map(&phi);
            let phid = S * w_p;
            let (sb, cb) = phi.y.sin_cos();
            let (sg, cg) = phi.z.sin_cos();
            let (bd, gd) = (phid.y, phid.z);
            let z = T::zero();
            #[rustfmt::skip]
            let Bdot = Matrix3::new(
                -cg * sb * bd - sg * cb * gd, -cg * gd, z,
                -sg * sb * bd + cg * cb * gd, -sg * gd, z,
                -cb * bd,                     z,        z,
            );
            data.Jdv.fixed_rows_mut::<3>(0).copy_from(&a_e);
            let ang = S * (al_p - Bdot * phid);
            for r in 3..data.Jdv.len() {
                data.Jdv[r] = ang[r - 3];
            }
        }
    }
    &data.Jdv
}
