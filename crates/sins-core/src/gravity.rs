//! Point-mass gravity `g(R) = -mu rho / |rho|^3` (docs/METHOD.md section 2) and its gradient, which
//! drives the gravity error `dg = G dR` of eq. (8).
//!
//! Sign: `G = -(mu/|rho|^3) (I - 3 rho rho^T / |rho|^2)`, the true derivative of `g`. The article
//! prints the opposite overall sign; with it the circular-orbit test against Clohessy-Wiltshire
//! fails (docs/METHOD.md section 4).
use crate::error::{all_finite, finite, Result, SinsError};
use nalgebra::{Matrix3, Vector3};

/// The article's `b00`, the Earth's gravitational parameter, m^3/s^2.
pub const MU_EARTH_M3_S2: f64 = 3.986e14;
/// The Earth's mean radius used for the launch-centred frame, m.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// The strongest gravity a nominal path may meet, m/s^2 (about 100 g): see
/// [`Gravity::min_distance_m`].
pub const MAX_GRAVITY_M_S2: f64 = 1000.0;

/// Point-mass gravity in the inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Gravitational parameter, m^3/s^2; 0 switches gravity off.
    pub mu_m3_s2: f64,
    /// Position of the Earth's centre `c` in the inertial frame, m.
    pub earth_center_m: Vector3<f64>,
}

impl Default for Gravity {
    /// The launch-centred frame of the article's example: Y up, centre at `(0, -R_E, 0)`.
    fn default() -> Self {
        Self { mu_m3_s2: MU_EARTH_M3_S2, earth_center_m: Vector3::new(0.0, -EARTH_RADIUS_M, 0.0) }
    }
}

impl Gravity {
    /// No gravity.
    pub const OFF: Self = Self { mu_m3_s2: 0.0, earth_center_m: Vector3::new(0.0, 0.0, 0.0) };

    /// Geocentric frame (`c = 0`) with the Earth's `mu`.
    #[must_use]
    pub fn geocentric() -> Self {
        Self { mu_m3_s2: MU_EARTH_M3_S2, earth_center_m: Vector3::zeros() }
    }

    /// Checks the settings: finite, `mu >= 0`.
    pub fn validate(&self) -> Result<()> {
        let mu = finite(|| "gravity.mu_m3_s2".into(), self.mu_m3_s2)?;
        if mu < 0.0 {
            return Err(SinsError::OutOfRange {
                field: "gravity.mu_m3_s2".into(),
                value: mu,
                reason: "must be >= 0 (0 switches gravity off)".into(),
            });
        }
        all_finite("gravity.earth_center_m", self.earth_center_m.as_slice())
    }

    /// The radius inside which a path is refused: where point-mass gravity passes
    /// [`MAX_GRAVITY_M_S2`], `sqrt(mu / g_max)` (631 km for the Earth; 0 with gravity off). Nothing
    /// flies there: such a path has gone through the Earth, and near the singular centre every
    /// step size fails (a fall through it leaves at 1e8 m/s).
    #[must_use]
    pub fn min_distance_m(&self) -> f64 {
        (self.mu_m3_s2 / MAX_GRAVITY_M_S2).sqrt()
    }

    /// Checks that `what` at `t_s` is no closer to the Earth's centre than [`Self::min_distance_m`].
    #[inline]
    pub fn check_distance(&self, what: &str, t_s: f64, r_m: &Vector3<f64>) -> Result<()> {
        if self.mu_m3_s2 > 0.0 {
            let (distance_m, limit_m) = ((r_m - self.earth_center_m).norm(), self.min_distance_m());
            if distance_m.is_nan() || distance_m < limit_m {
                return Err(SinsError::AtEarthCenter { field: what.into(), t_s, distance_m, limit_m });
            }
        }
        Ok(())
    }

    /// `g(R)`, m/s^2.
    #[inline]
    #[must_use]
    pub fn acceleration(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        if self.mu_m3_s2 == 0.0 {
            return Vector3::zeros();
        }
        let rho = r_m - self.earth_center_m;
        let r2 = rho.norm_squared();
        -self.mu_m3_s2 / (r2 * r2.sqrt()) * rho
    }

    /// `g(R)` and the gravity error `dg = G dR` of eq. (8) together, sharing `|rho|`, without forming
    /// `G`: `G dR = (mu/|rho|^3) (3 rho (rho . dR) / |rho|^2 - dR)`.
    #[inline]
    #[must_use]
    pub fn acceleration_and_error(&self, r_m: &Vector3<f64>, dr_m: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        if self.mu_m3_s2 == 0.0 {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let rho = r_m - self.earth_center_m;
        let r2 = rho.norm_squared();
        let mu_r3 = self.mu_m3_s2 / (r2 * r2.sqrt());
        (-mu_r3 * rho, mu_r3 * ((3.0 * rho.dot(dr_m) / r2) * rho - dr_m))
    }

    /// `g(R)` and its gradient `G = dg/dR` (s^-2) together, sharing `|rho|`.
    #[inline]
    #[must_use]
    pub fn acceleration_and_gradient(&self, r_m: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        if self.mu_m3_s2 == 0.0 {
            return (Vector3::zeros(), Matrix3::zeros());
        }
        let rho = r_m - self.earth_center_m;
        let r2 = rho.norm_squared();
        let mu_r3 = self.mu_m3_s2 / (r2 * r2.sqrt());
        let g = -mu_r3 * rho;
        let gradient = (3.0 * mu_r3 / r2) * rho * rho.transpose() - Matrix3::from_diagonal_element(mu_r3);
        (g, gradient)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_is_the_derivative_of_g() {
        // Central differences of g, independent of the closed form of G.
        let gravity = Gravity::default();
        let r = Vector3::new(250_000.0, 40_000.0, -90_000.0);
        let (_, gradient) = gravity.acceleration_and_gradient(&r);
        let h = 100.0; // truncation ~ (h/r)^2 ~ 1e-10, cancellation ~ 1e-16 g / (h G) ~ 1e-11
        for j in 0..3 {
            let mut e = Vector3::zeros();
            e[j] = h;
            let column = (gravity.acceleration(&(r + e)) - gravity.acceleration(&(r - e))) / (2.0 * h);
            for i in 0..3 {
                assert!((gradient[(i, j)] - column[i]).abs() < 1e-8 * gradient.norm(), "G[{i}][{j}]");
            }
        }
    }

    #[test]
    fn gravity_error_is_the_gradient_times_the_position_error() {
        let gravity = Gravity::default();
        let (r, dr) = (Vector3::new(250_000.0, 40_000.0, -90_000.0), Vector3::new(30.0, -12.0, 7.0));
        let (g, gradient) = gravity.acceleration_and_gradient(&r);
        let (g2, dg) = gravity.acceleration_and_error(&r, &dr);
        assert_eq!(g, g2);
        assert!((dg - gradient * dr).norm() < 1e-15 * (gradient * dr).norm().max(1e-300) * 10.0);
    }

    #[test]
    fn surface_gravity_points_to_the_centre() {
        let g = Gravity::default().acceleration(&Vector3::zeros());
        assert!((g.y + MU_EARTH_M3_S2 / EARTH_RADIUS_M.powi(2)).abs() < 1e-12);
        assert_eq!((g.x, g.z), (0.0, 0.0));
        assert_eq!(Gravity::OFF.acceleration(&Vector3::new(1.0, 2.0, 3.0)), Vector3::zeros());
    }
}
