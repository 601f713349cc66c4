//! Attitude errors from `A` and `dA`, eq. (9) (docs/METHOD.md section 5):
//! `dpsi = psi(A + dA) - psi(A)` and likewise for theta and gamma, with atan2, a clamped asin and
//! each difference wrapped to (-pi, pi]; and the singularity-free small rotation `phi`,
//! `skew(phi) = antisymmetric part of dA A^T`, in inertial axes.
//!
//! Two properties users must know: near theta = +-90 deg `dpsi` and `dgamma` grow like
//! `1/cos(theta)` while `phi` does not; and because `A + dA` is not orthogonal, (9) carries a
//! second-order term (about `tan(theta) delta^2 / 2` in a pitch turn), which
//! [`AttitudeExtraction::Projected`] removes by first projecting `A + dA` onto the nearest rotation.
use crate::error::short;
use crate::model::{angles_from_dcm, nearest_rotation, vee, wrap_pi};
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
    angle_errors_with(a, &angles_from_dcm(a), da, extraction)
}

/// [`angle_errors`] with the nominal's angles `angles_from_dcm(a)` already computed (a batch
/// shares them between its rows).
#[must_use]
pub fn angle_errors_with(
    a: &Matrix3<f64>,
    angles_rad: &Vector3<f64>,
    da: &Matrix3<f64>,
    extraction: AttitudeExtraction,
) -> Vector3<f64> {
    let computed = match extraction {
        AttitudeExtraction::Article => a + da,
        AttitudeExtraction::Projected => nearest_rotation(&(a + da)),
    };
    angle_differences(&angles_from_dcm(&computed), angles_rad)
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

/// How close to pitch = +-90 deg the nominal may come before a warning: 1 deg.
pub const PITCH_WARNING_RAD: f64 = std::f64::consts::PI / 180.0;

/// Watches the nominal attitude at every step and collects the spans of time during which its
/// pitch is within [`PITCH_WARNING_RAD`] of +-90 deg, where `dpsi` and `dgamma` of (9) are
/// amplified by `1/cos(pitch)` and mean little (a 0.01 deg `phi` can read as 45 deg of yaw).
#[derive(Debug, Clone, Default)]
pub struct PitchSingularityWatch {
    /// Start of the span in progress, s.
    open_since: Option<f64>,
    /// The last time seen, s.
    last: f64,
    /// Closed spans `(from, to)`, s.
    spans: Vec<(f64, f64)>,
}

impl PitchSingularityWatch {
    /// Looks at the nominal `a` at `t_s` (times in increasing order).
    #[inline]
    pub fn observe(&mut self, t_s: f64, a: &Matrix3<f64>) {
        let near = crate::model::singularity_distance(a) < PITCH_WARNING_RAD.sin();
        match (near, self.open_since) {
            (true, None) => self.open_since = Some(t_s),
            (false, Some(start_s)) => {
                self.spans.push((start_s, self.last));
                self.open_since = None;
            }
            _ => {}
        }
        self.last = t_s;
    }

    /// The spans `(from, to)` in s, closed at the last time seen.
    #[must_use]
    pub fn spans_s(&self) -> Vec<(f64, f64)> {
        let mut spans = self.spans.clone();
        spans.extend(self.open_since.map(|start_s| (start_s, self.last)));
        spans
    }

    /// One warning per span.
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        self.spans_s()
            .into_iter()
            .map(|(from_s, to_s)| {
                let when = if from_s == to_s {
                    format!("at t = {} s", short(from_s))
                } else {
                    format!("from t = {} s to {} s", short(from_s), short(to_s))
                };
                format!(
                    "the nominal pitch is within 1 deg of +-90 deg {when}: dpsi and dgamma of eq. (9) are ill-defined \
                     there (amplified by 1/cos(pitch)); use phi, the small rotation, instead"
                )
            })
            .collect()
    }
}
