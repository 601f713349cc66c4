//! Attitude: the direction-cosine matrix of eq. (2) and its inverse (docs/METHOD.md section 1).
//!
//! `A` maps body (B) to inertial (I) axes, `v_I = A v_B`, and is
//! `A = R_Y(psi) R_Z(theta) R_X(gamma)`: yaw psi about Y, pitch theta about Z, roll gamma about X,
//! all right-handed. Angle triples are ordered `[psi, theta, gamma]` (yaw, pitch, roll), in radians.
use crate::error::{Result, SinsError};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::f64::consts::PI;

/// Tolerance on `|A^T A - I|` (Frobenius) for a matrix given by a user to count as a rotation.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// The DCM of eq. (2) from `[psi, theta, gamma]` in radians.
#[must_use]
pub fn dcm_from_angles(angles_rad: &Vector3<f64>) -> Matrix3<f64> {
    let (sp, cp) = angles_rad[0].sin_cos();
    let (st, ct) = angles_rad[1].sin_cos();
    let (sg, cg) = angles_rad[2].sin_cos();
    // The entries a11..a33 of docs/METHOD.md section 1, row by row.
    Matrix3::new(
        ct * cp,
        sg * sp - cg * cp * st,
        sg * cp * st + cg * sp,
        st,
        cg * ct,
        -sg * ct,
        -ct * sp,
        cg * sp * st + sg * cp,
        cg * cp - sg * sp * st,
    )
}

/// `[psi, theta, gamma]` from a DCM, the inverse of eq. (2): `psi = atan2(-a31, a11)`,
/// `theta = asin(a21)`, `gamma = atan2(-a23, a22)`. The asin argument is clamped to [-1, 1]
/// because `A + dA` of the error model is only orthogonal to first order.
#[must_use]
pub fn angles_from_dcm(a: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new((-a[(2, 0)]).atan2(a[(0, 0)]), a[(1, 0)].clamp(-1.0, 1.0).asin(), (-a[(1, 2)]).atan2(a[(1, 1)]))
}

/// `|cos theta|` of a DCM: the distance of the yaw-pitch-roll set from its singularity at
/// theta = +-90 deg, where yaw and roll errors are amplified by about `1/|cos theta|`.
#[must_use]
pub fn singularity_distance(a: &Matrix3<f64>) -> f64 {
    a[(0, 0)].hypot(a[(2, 0)])
}

/// The cross-product matrix: `skew(w) x = w x x`.
#[must_use]
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `m * skew(w)` without forming `skew(w)`: column j is `m (w x e_j)`, 27 flops instead of 45.
/// This product is the attitude kinematics `A Omega` of eq. (7) and (8), the inner loop's largest term.
#[inline]
#[must_use]
pub fn mul_skew(m: &Matrix3<f64>, w: &Vector3<f64>) -> Matrix3<f64> {
    let (c0, c1, c2) = (m.column(0), m.column(1), m.column(2));
    Matrix3::from_columns(&[c1 * w.z - c2 * w.y, c2 * w.x - c0 * w.z, c0 * w.y - c1 * w.x])
}

/// The vector of the antisymmetric part of `m`: `vee(skew(w)) = w` and, for any `m`,
/// `skew(vee(m)) = (m - m^T) / 2`.
#[must_use]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

/// Wraps an angle difference to (-pi, pi].
#[must_use]
pub fn wrap_pi(angle_rad: f64) -> f64 {
    let shifted = angle_rad + PI;
    // `rem_euclid` of a value already in [0, 2 pi) is that value exactly: skip its fmod, the
    // costliest part of an angle error (batches take three per row and output time).
    let wrapped = if (0.0..2.0 * PI).contains(&shifted) { shifted } else { shifted.rem_euclid(2.0 * PI) } - PI;
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else {
        wrapped
    }
}

/// The rotation `exp(skew(phi))` (Rodrigues), for a rotation vector `phi` in radians.
#[must_use]
pub fn rotation_exp(phi_rad: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*phi_rad).into_inner()
}

/// The rotation vector of a rotation matrix (the inverse of [`rotation_exp`]). The angle is
/// `atan2(|vee(r)|, (tr r - 1)/2)`, not `acos((tr r - 1)/2)`: an integrated DCM is orthogonal only to
/// rounding, its trace can exceed 3, and acos then gives NaN (and it loses small angles below ~1e-8 rad).
#[must_use]
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let (v, sin) = (vee(r), vee(r).norm());
    if sin > 0.0 {
        v * (sin.atan2(0.5 * (r.trace() - 1.0)) / sin)
    } else {
        Vector3::zeros()
    }
}

/// The rotation nearest to `m` in the Frobenius norm (the orthogonal factor of its polar
/// decomposition, `U V^T` of the SVD with the sign fixed so that the determinant is +1).
#[must_use]
pub fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    // The polar factor does not change with a positive scale; without it, the SVD of a matrix with
    // entries above ~1e154 overflows to NaN.
    let svd = (m / m.amax().max(f64::MIN_POSITIVE)).svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return *m;
    };
    let mut fix = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        fix[(2, 2)] = -1.0;
    }
    u * fix * v_t
}

/// `|A^T A - I|` in the Frobenius norm.
#[must_use]
pub fn orthogonality_error(a: &Matrix3<f64>) -> f64 {
    (a.transpose() * a - Matrix3::identity()).norm()
}

/// Accepts `a` as a body-to-inertial DCM if it is finite, orthogonal to [`ROTATION_TOLERANCE`]
/// and proper (det = +1); `field` names it in the error.
pub fn check_rotation(field: &str, a: &Matrix3<f64>) -> Result<()> {
    for (i, v) in a.iter().enumerate() {
        if !v.is_finite() {
            // nalgebra iterates column-major; name the entry as row/column.
            return Err(SinsError::NonFinite { field: format!("{field}[{}][{}]", i % 3, i / 3), value: *v });
        }
    }
    let orthogonality_error = orthogonality_error(a);
    let det = a.determinant();
    if orthogonality_error > ROTATION_TOLERANCE || det <= 0.0 {
        return Err(SinsError::NotRotation { field: field.to_owned(), orthogonality_error, det });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::DEG;

    fn rx(g: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), g).into_inner()
    }
    fn ry(p: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), p).into_inner()
    }
    fn rz(t: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), t).into_inner()
    }

    #[test]
    fn eq2_is_the_product_of_elementary_rotations() {
        // Independent of the hand-expanded entries: nalgebra's axis-angle rotations.
        let angles = Vector3::new(30.0 * DEG, -50.0 * DEG, 110.0 * DEG);
        let expected = ry(angles[0]) * rz(angles[1]) * rx(angles[2]);
        assert!((dcm_from_angles(&angles) - expected).norm() < 1e-15);
    }

    #[test]
    fn angles_round_trip_in_every_quadrant() {
        for &psi in &[-170.0, -60.0, 0.0, 45.0, 135.0, 179.0] {
            for &theta in &[-89.0, -30.0, 0.0, 60.0, 89.0] {
                for &gamma in &[-150.0, -10.0, 0.0, 100.0, 180.0] {
                    let a = Vector3::new(psi * DEG, theta * DEG, gamma * DEG);
                    let back = angles_from_dcm(&dcm_from_angles(&a));
                    for i in 0..3 {
                        assert!(wrap_pi(back[i] - a[i]).abs() < 1e-12, "{a:?} -> {back:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn skew_is_the_cross_product_and_vee_inverts_it() {
        let w = Vector3::new(0.3, -1.2, 2.5);
        let x = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&w) * x - w.cross(&x)).norm() < 1e-15);
        assert_eq!(vee(&skew(&w)), w);
    }

    #[test]
    fn mul_skew_is_the_product_with_skew() {
        let m = Matrix3::new(1.0, -2.0, 3.0, 0.5, 4.0, -1.5, 2.5, 0.25, -3.0);
        let w = Vector3::new(0.3, -1.2, 2.5);
        assert!((mul_skew(&m, &w) - m * skew(&w)).norm() < 1e-14);
    }

    #[test]
    fn wrap_pi_lands_in_the_half_open_interval() {
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_pi(-0.1) + 0.1).abs() < 1e-15);
    }

    #[test]
    fn wrap_pi_skips_fmod_without_changing_a_bit() {
        // The definition, with the fmod always taken.
        let reference = |a: f64| {
            let w = (a + PI).rem_euclid(2.0 * PI) - PI;
            if w <= -PI {
                w + 2.0 * PI
            } else {
                w
            }
        };
        let mut x = 0.123_456_789_f64;
        let edges = [0.0, -0.0, PI, -PI, 2.0 * PI, -2.0 * PI, PI - 1e-16, -PI + 1e-16, 1e-300, 7.0, -7.0, 1e10];
        for a in edges.into_iter().chain((0..20_000).map(|_| {
            x = (x * 9301.0 + 0.2113).fract();
            (x - 0.5) * 4.0 * PI
        })) {
            assert_eq!(wrap_pi(a).to_bits(), reference(a).to_bits(), "{a:e}");
        }
        assert!(wrap_pi(f64::NAN).is_nan());
    }

    #[test]
    fn nearest_rotation_of_a_scaled_rotation_is_the_rotation() {
        let r = dcm_from_angles(&Vector3::new(0.4, 0.2, -1.0));
        assert!((nearest_rotation(&(1.7 * r)) - r).norm() < 1e-12);
        assert!(check_rotation("A", &r).is_ok());
        assert!(matches!(check_rotation("A", &(1.01 * r)), Err(SinsError::NotRotation { .. })));
        assert!(matches!(check_rotation("A", &(-r)), Err(SinsError::NotRotation { .. })));
    }

    #[test]
    fn exp_and_log_are_inverse() {
        let phi = Vector3::new(0.1, -0.2, 0.3);
        assert!((rotation_log(&rotation_exp(&phi)) - phi).norm() < 1e-14);
        assert!((rotation_exp(&phi) - (Matrix3::identity() + skew(&phi))).norm() < 0.1);
    }
}
