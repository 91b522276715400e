//! Orientation maths of the hand, in one place: yaw-pitch-roll angles (Fu, Gonzalez & Lee
//! eq. (5.7-2)) and their inverse, the maps between their rates and the angular velocity
//! ((5.7-6), (5.7-7)) with the derivative of (5.7-6), the orientation error (5.7-28), hand-frame
//! rates in base axes (5.7-24) and the twist between two poses (5.7-39). The kinematics writes
//! yaw-pitch-roll task coordinates with [`yaw_pitch_roll`]; the resolved-motion laws of
//! `flexarm-control` use the rest.

use flexarm_numeric::{Real, lit};
use nalgebra::{Matrix3, Vector3};

/// Yaw-pitch-roll `(alpha, beta, gamma)` of `R = Rz(gamma) Ry(beta) Rx(alpha)`, Fu et al. eq. (5.7-2).
pub fn yaw_pitch_roll<T: Real>(R: &Matrix3<T>) -> Vector3<T> {
    let alpha = R[(2, 1)].atan2(R[(2, 2)]);
    let beta = (-R[(2, 0)]).atan2((R[(0, 0)] * R[(0, 0)] + R[(1, 0)] * R[(1, 0)]).sqrt());
    let gamma = R[(1, 0)].atan2(R[(0, 0)]);
    Vector3::new(alpha, beta, gamma)
}

/// `S(Phi)` of Fu et al. eq. (5.7-7): `Phi_dot = S(Phi) Omega`.
pub fn ypr_rate_map<T: Real>(phi: &Vector3<T>) -> Matrix3<T> {
    let (sb, cb) = phi.y.sin_cos();
    let (sg, cg) = phi.z.sin_cos();
    let z = T::zero();
    #[rustfmt::skip]
    let m = Matrix3::new(
        cg,       sg,       z,
        -sg * cb, cg * cb,  z,
        cg * sb,  sg * sb,  cb,
    ) / cb;
    m
}

/// Hand-frame rates to base axes, Fu et al. eq. (5.7-24): `x_dot = diag(0R_h, 0R_h) h_x_dot` with `0R_h` the
/// hand's rotation `[n s a]`; resolving them by (5.7-25), `q_dot = N^-1 diag(0R_h, 0R_h) h_x_dot`,
/// is (5.7-18) of the rotated rates.
pub fn hand_to_base<T: Real>(R_h: &Matrix3<T>, hand: &nalgebra::Vector6<T>) -> nalgebra::Vector6<T> {
    let v = R_h * Vector3::new(hand[0], hand[1], hand[2]);
    let w = R_h * Vector3::new(hand[3], hand[4], hand[5]);
    nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// The orientation error, Fu et al. eq. (5.7-28): `e_o = (n x n^d + s x s^d + a x a^d) / 2` of the columns of `R`, `R^d`.
pub fn orientation_error<T: Real>(R: &Matrix3<T>, Rd: &Matrix3<T>) -> Vector3<T> {
    let half = lit::<T>(0.5);
    let mut e = Vector3::zeros();
    for c in 0..3 {
        let (r, rd): (Vector3<T>, Vector3<T>) = (R.column(c).into_owned(), Rd.column(c).into_owned());
        e += r.cross(&rd);
    }
    e * half
}

/// `R = Rz(gamma) Ry(beta) Rx(alpha)` of the yaw-pitch-roll angles, Fu et al. eq. (5.7-2): the
/// inverse of [`yaw_pitch_roll`].
pub fn ypr_rotation<T: Real>(phi: &Vector3<T>) -> Matrix3<T> {
    let (sa, ca) = phi.x.sin_cos();
    let (sb, cb) = phi.y.sin_cos();
    let (sg, cg) = phi.z.sin_cos();
    Matrix3::new(
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    )
}

/// `B(Phi)` of Fu et al. eq. (5.7-6), `Omega = B Phi_dot` (the inverse of [`ypr_rate_map`]), and its
/// time derivative at `Phi_dot`.
pub fn ypr_omega_map<T: Real>(phi: &Vector3<T>, phid: &Vector3<T>) -> (Matrix3<T>, Matrix3<T>) {
    let (sb, cb) = phi.y.sin_cos();
    let (sg, cg) = phi.z.sin_cos();
    let (bd, gd) = (phid.y, phid.z);
    let z = T::zero();
    let B = Matrix3::new(cg * cb, -sg, z, sg * cb, cg, z, -sb, z, T::one());
    let Bdot = Matrix3::new(
        -cg * sb * bd - sg * cb * gd,
        -cg * gd,
        z,
        -sg * sb * bd + cg * cb * gd,
        -sg * gd,
        z,
        -cb * bd,
        z,
        z,
    );
    (B, Bdot)
}

/// The hand twist `[v; omega]` (hand axes) between two poses `Delta t` apart, by Fu et al. eq. (5.7-39).
pub fn transform_twist<T: Real>(
    p0: &Vector3<T>,
    R0: &Matrix3<T>,
    p1: &Vector3<T>,
    R1: &Matrix3<T>,
    dt: T,
) -> nalgebra::Vector6<T> {
    // 0A6(t)^-1 0A6(t + dt) = [R0^T R1, R0^T (p1 - p0)].
    let Rr = R0.transpose() * R1;
    let v = R0.transpose() * (p1 - p0) / dt;
    let half = lit::<T>(0.5);
    let w = Vector3::new(Rr[(2, 1)] - Rr[(1, 2)], Rr[(0, 2)] - Rr[(2, 0)], Rr[(1, 0)] - Rr[(0, 1)]) * (half / dt);
    nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phis() -> [Vector3<f64>; 4] {
        [
            Vector3::new(0.3, -0.4, 1.1),
            Vector3::new(-2.0, 0.9, -0.2),
            Vector3::new(1.2, 0.05, 3.0),
            Vector3::new(0.0, -1.2, -2.5),
        ]
    }

    #[test]
    fn yaw_pitch_roll_inverts_the_rotation_it_names() {
        for phi in phis() {
            let R = ypr_rotation(&phi);
            assert!((R.transpose() * R - Matrix3::identity()).norm() < 1e-14);
            assert!((R.determinant() - 1.0).abs() < 1e-14);
            assert!((yaw_pitch_roll(&R) - phi).norm() < 1e-13, "{phi}");
        }
    }

    #[test]
    fn the_omega_map_is_the_inverse_of_the_rate_map_and_its_derivative_is_the_finite_difference() {
        let phid = Vector3::new(0.7, -0.3, 0.5);
        for phi in phis() {
            let (B, Bdot) = ypr_omega_map(&phi, &phid);
            assert!((B * ypr_rate_map(&phi) - Matrix3::identity()).norm() < 1e-13);
            let h = 1e-6;
            let (Bp, _) = ypr_omega_map(&(phi + phid * h), &phid);
            let (Bm, _) = ypr_omega_map(&(phi - phid * h), &phid);
            assert!(((Bp - Bm) / (2.0 * h) - Bdot).norm() < 1e-8);
            // Omega = B Phi_dot is the angular velocity of R(Phi): R_dot R^T = [Omega]_x.
            let Rdot = (ypr_rotation(&(phi + phid * h)) - ypr_rotation(&(phi - phid * h))) / (2.0 * h);
            let W = Rdot * ypr_rotation(&phi).transpose();
            let w = Vector3::new(W[(2, 1)], W[(0, 2)], W[(1, 0)]);
            assert!((w - B * phid).norm() < 1e-8);
        }
    }

    #[test]
    fn the_twist_of_a_constant_motion_is_that_motion_in_hand_axes() {
        let (p0, R0) = (Vector3::new(0.1, -0.2, 0.3), ypr_rotation(&Vector3::new(0.2, 0.1, -0.4)));
        let (v, w, dt) = (Vector3::new(0.3, 0.0, -0.1), Vector3::new(0.0, 0.0, 0.8), 1e-4);
        let R1 = R0 * *nalgebra::Rotation3::from_scaled_axis(w * dt).matrix();
        let p1 = p0 + R0 * v * dt;
        let tw = transform_twist(&p0, &R0, &p1, &R1, dt);
        assert!((Vector3::new(tw[0], tw[1], tw[2]) - v).norm() < 1e-12);
        assert!((Vector3::new(tw[3], tw[4], tw[5]) - w).norm() < 1e-8);
        let base = hand_to_base(&R0, &tw);
        assert!((Vector3::new(base[3], base[4], base[5]) - R0 * w).norm() < 1e-8);
        // The orientation error of a small rotation is its rotation vector (in base axes).
        let e = orientation_error(&R0, &(*nalgebra::Rotation3::from_scaled_axis(w * dt).matrix() * R0));
        assert!((e - w * dt).norm() < 1e-10);
    }
}
