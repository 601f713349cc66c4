//! Attitude errors from `A` and `dA`, eq. (9) (docs/METHOD.md section 5):
//! `dpsi = psi(A + dA) - psi(A)` and likewise for theta and gamma, with atan2, a clamped asin and
//! each difference wrapped to (-pi, pi]; and the singularity-free small rotation `phi`,
//! `skew(phi) = antisymmetric part of dA A^T`, in inertial axes.
//!
//! Two properties users must know: near theta = +-90 deg `dpsi` and `dgamma` grow like
//! `1/cos(theta)` while `phi` does not; and because `A + dA` is not orthogonal, (9) carries a
//! second-order term (about `tan(theta) delta^2 / 2` in a pitch turn), which
//! [`AttitudeExtraction::Projected`] removes by first projecting `A + dA` onto the nearest rotation.
use crate::attitude::{angles_from_dcm, nearest_rotation, vee, wrap_pi};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// How angle errors are taken from `A + dA`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttitudeExtraction {
    /// Eq. (9) as the article defines it, applied to `A + dA` directly.
    #[default]
    Article,
    /// Eq. (9) applied to the rotation nearest to `A + dA`.
    Projected,
}

/// `[dpsi, dtheta, dgamma]` in radians by eq. (9), each wrapped to (-pi, pi].
#[must_use]
pub fn angle_errors(a: &Matrix3<f64>, da: &Matrix3<f64>, extraction: AttitudeExtraction) -> Vector3<f64> {
    let computed = match extraction {
        AttitudeExtraction::Article => a + da,
        AttitudeExtraction::Projected => nearest_rotation(&(a + da)),
    };
    angle_differences(&angles_from_dcm(&computed), &angles_from_dcm(a))
}

/// `computed - true`, component by component, wrapped to (-pi, pi].
#[must_use]
pub fn angle_differences(computed_rad: &Vector3<f64>, true_rad: &Vector3<f64>) -> Vector3<f64> {
    (computed_rad - true_rad).map(wrap_pi)
}

/// The small rotation `phi` (rad, inertial axes) with `A + dA ~ (I + skew(phi)) A`.
#[must_use]
pub fn small_rotation(a: &Matrix3<f64>, da: &Matrix3<f64>) -> Vector3<f64> {
    vee(&(da * a.transpose()))
}
