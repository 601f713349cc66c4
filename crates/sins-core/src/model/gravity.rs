//! Gravity `g(R)` and its gradient, which drives the gravity error `dg = G dR` of eq. (8): the
//! point mass `g = -mu rho / |rho|^3` (docs/METHOD.md section 2), the default, or the point mass
//! plus the Earth's oblateness term J2 (docs/METHOD.md section 9).
//!
//! Sign: `G = -(mu/|rho|^3) (I - 3 rho rho^T / |rho|^2)`, the true derivative of `g`. The article
//! prints the opposite overall sign; with it the circular-orbit test against Clohessy-Wiltshire
//! fails (docs/METHOD.md section 4).
//!
//! J2, with `u = rho/|rho|`, `e` the unit polar axis, `zeta = u . e`, `k = 1.5 J2 mu a^2`:
//! `g_J2 = -(k/|rho|^4) ((1 - 5 zeta^2) u + 2 zeta e)` (docs/METHOD.md eq. (9.1)), the gradient of
//! the potential `-(J2 mu a^2 / (2 |rho|^3)) (3 zeta^2 - 1)`; differentiated,
//! `G_J2 = -(k/|rho|^5) ((1 - 5 zeta^2) I + (35 zeta^2 - 5) u u^T - 10 zeta (u e^T + e u^T) + 2 e e^T)`
//! (eq. (9.2)), symmetric and traceless as the Hessian of a potential outside its masses must be.
use crate::error::{all_finite, finite, Result, SinsError};
use crate::model::{EARTH_RADIUS_M, EQUATORIAL_RADIUS_M, J2_EARTH, MU_EARTH_M3_S2};
use nalgebra::{Matrix3, Vector3};

/// The strongest gravity a nominal path may meet, m/s^2 (about 100 g): see
/// [`Gravity::min_distance_m`].
pub const MAX_GRAVITY_M_S2: f64 = 1000.0;

/// How far the polar axis may be from unit norm: the J2 term is quadratic in it, so an axis off
/// by more is a mistake, not rounding.
pub const POLAR_AXIS_NORM_TOLERANCE: f64 = 1e-9;

/// Which field beyond the point mass, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GravityModel {
    /// `-mu rho / |rho|^3` only (the article's model).
    PointMass,
    /// The point mass plus the J2 term.
    J2(J2Term),
}

/// The oblateness term's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct J2Term {
    /// The second zonal harmonic, dimensionless.
    pub j2: f64,
    /// The equatorial radius `a` the harmonic is referred to, m.
    pub equatorial_radius_m: f64,
    /// The Earth's spin axis `e` in the inertial frame, a unit vector.
    pub polar_axis: Vector3<f64>,
}

impl J2Term {
    /// The Earth's J2 and equatorial radius about `polar_axis`.
    #[must_use]
    pub fn earth(polar_axis: Vector3<f64>) -> Self {
        Self { j2: J2_EARTH, equatorial_radius_m: EQUATORIAL_RADIUS_M, polar_axis }
    }
}

/// Gravity in the inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Gravitational parameter, m^3/s^2; 0 switches gravity off (the J2 term too).
    pub mu_m3_s2: f64,
    /// Position of the Earth's centre `c` in the inertial frame, m.
    pub earth_center_m: Vector3<f64>,
    /// Point mass (default) or point mass plus J2.
    pub model: GravityModel,
}

impl Default for Gravity {
    /// The launch-centred frame of the article's example: Y up, centre at `(0, -R_E, 0)`.
    fn default() -> Self {
        Self {
            mu_m3_s2: MU_EARTH_M3_S2,
            earth_center_m: Vector3::new(0.0, -EARTH_RADIUS_M, 0.0),
            model: GravityModel::PointMass,
        }
    }
}

impl Gravity {
    /// No gravity.
    pub const OFF: Self =
        Self { mu_m3_s2: 0.0, earth_center_m: Vector3::new(0.0, 0.0, 0.0), model: GravityModel::PointMass };

    /// Geocentric frame (`c = 0`) with the Earth's `mu`.
    #[must_use]
    pub fn geocentric() -> Self {
        Self { mu_m3_s2: MU_EARTH_M3_S2, earth_center_m: Vector3::zeros(), model: GravityModel::PointMass }
    }

    /// The same field with the Earth's J2 about `polar_axis` added.
    #[must_use]
    pub fn with_j2(self, polar_axis: Vector3<f64>) -> Self {
        Self { model: GravityModel::J2(J2Term::earth(polar_axis)), ..self }
    }

    /// Whether the field is the point mass alone (the batch engine and the fused step have it
    /// only).
    #[must_use]
    pub fn is_point_mass(&self) -> bool {
        matches!(self.model, GravityModel::PointMass)
    }

    /// Checks the settings: finite, `mu >= 0`; for J2 `a >= 0` and a polar axis of unit norm.
    pub fn validate(&self) -> Result<()> {
        let mu = finite(|| "gravity.mu_m3_s2".into(), self.mu_m3_s2)?;
        if mu < 0.0 {
            return Err(SinsError::OutOfRange {
                field: "gravity.mu_m3_s2".into(),
                value: mu,
                reason: "must be >= 0 (0 switches gravity off)".into(),
            });
        }
        all_finite("gravity.earth_center_m", self.earth_center_m.as_slice())?;
        if let GravityModel::J2(term) = &self.model {
            finite(|| "gravity.j2".into(), term.j2)?;
            let a = finite(|| "gravity.equatorial_radius_m".into(), term.equatorial_radius_m)?;
            if a < 0.0 {
                return Err(SinsError::OutOfRange {
                    field: "gravity.equatorial_radius_m".into(),
                    value: a,
                    reason: "must be >= 0".into(),
                });
            }
            all_finite("gravity.polar_axis", term.polar_axis.as_slice())?;
            let norm = term.polar_axis.norm();
            if (norm - 1.0).abs() > POLAR_AXIS_NORM_TOLERANCE {
                return Err(SinsError::OutOfRange {
                    field: "gravity.polar_axis".into(),
                    value: norm,
                    reason: format!("the spin axis must have norm 1 (to {POLAR_AXIS_NORM_TOLERANCE:e})"),
                });
            }
        }
        Ok(())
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

    /// `g(R)`, m/s^2 (with J2, eq. (9.1)).
    #[inline]
    #[must_use]
    pub fn acceleration(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        if self.mu_m3_s2 == 0.0 {
            return Vector3::zeros();
        }
        let rho = r_m - self.earth_center_m;
        let r2 = rho.norm_squared();
        let point_mass = -self.mu_m3_s2 / (r2 * r2.sqrt()) * rho;
        match &self.model {
            GravityModel::PointMass => point_mass,
            GravityModel::J2(term) => point_mass + J2Local::new(self.mu_m3_s2, term, &rho, r2).acceleration(),
        }
    }

    /// `g(R)` and the gravity error `dg = G dR` of eq. (8) together, sharing `|rho|`, without forming
    /// `G`: `G dR = (mu/|rho|^3) (3 rho (rho . dR) / |rho|^2 - dR)` (with J2, plus eq. (9.2) times dR).
    #[inline]
    #[must_use]
    pub fn acceleration_and_error(&self, r_m: &Vector3<f64>, dr_m: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        if self.mu_m3_s2 == 0.0 {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let rho = r_m - self.earth_center_m;
        let r2 = rho.norm_squared();
        let mu_r3 = self.mu_m3_s2 / (r2 * r2.sqrt());
        let point_mass = (-mu_r3 * rho, mu_r3 * ((3.0 * rho.dot(dr_m) / r2) * rho - dr_m));
        match &self.model {
            GravityModel::PointMass => point_mass,
            GravityModel::J2(term) => {
                let j2 = J2Local::new(self.mu_m3_s2, term, &rho, r2);
                (point_mass.0 + j2.acceleration(), point_mass.1 + j2.error(dr_m))
            }
        }
    }

    /// `g(R)` and its gradient `G = dg/dR` (s^-2) together, sharing `|rho|` (with J2, eq. (9.2)).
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
        match &self.model {
            GravityModel::PointMass => (g, gradient),
            GravityModel::J2(term) => {
                let j2 = J2Local::new(self.mu_m3_s2, term, &rho, r2);
                (g + j2.acceleration(), gradient + j2.gradient())
            }
        }
    }
}

/// The J2 term's quantities at one position, shared by `g_J2`, `G_J2` and `G_J2 dR`.
struct J2Local {
    /// `u = rho / |rho|`.
    u: Vector3<f64>,
    /// `e`, the polar axis.
    e: Vector3<f64>,
    /// `zeta = u . e`, the sine of the geocentric latitude.
    zeta: f64,
    /// `k / |rho|^4`, m/s^2.
    k_r4: f64,
    /// `k / |rho|^5`, s^-2.
    k_r5: f64,
}

impl J2Local {
    #[inline]
    fn new(mu_m3_s2: f64, term: &J2Term, rho: &Vector3<f64>, r2: f64) -> Self {
        let r = r2.sqrt();
        let u = rho / r;
        let e = term.polar_axis;
        let k_r4 = j2_k(mu_m3_s2, term) / (r2 * r2);
        Self { u, e, zeta: u.dot(&e), k_r4, k_r5: k_r4 / r }
    }

    /// `g_J2 = -(k/|rho|^4) ((1 - 5 zeta^2) u + 2 zeta e)`, eq. (9.1).
    #[inline]
    fn acceleration(&self) -> Vector3<f64> {
        let z = self.zeta;
        -self.k_r4 * ((1.0 - 5.0 * z * z) * self.u + (2.0 * z) * self.e)
    }

    /// `G_J2`, eq. (9.2).
    #[inline]
    fn gradient(&self) -> Matrix3<f64> {
        let (u, e, z) = (&self.u, &self.e, self.zeta);
        let ue = u * e.transpose();
        let bracket = Matrix3::from_diagonal_element(1.0 - 5.0 * z * z) + (35.0 * z * z - 5.0) * (u * u.transpose())
            - (10.0 * z) * (ue + ue.transpose())
            + 2.0 * (e * e.transpose());
        -self.k_r5 * bracket
    }

    /// `G_J2 dR` without forming `G_J2`: eq. (9.2) applied to `dR`.
    #[inline]
    fn error(&self, dr_m: &Vector3<f64>) -> Vector3<f64> {
        self.error_terms().apply(dr_m)
    }

    /// The coefficients of eq. (9.2) applied to a `dR`.
    #[inline]
    fn error_terms(&self) -> J2ErrorTerms {
        let z = self.zeta;
        J2ErrorTerms {
            u: self.u,
            e: self.e,
            dr_factor: 1.0 - 5.0 * z * z,
            u_factor: 35.0 * z * z - 5.0,
            ten_zeta: 10.0 * z,
            minus_k_r5: -self.k_r5,
        }
    }
}

/// `G_J2 dR` at one position as coefficients, so that the batch engine's lanes apply to many `dR`
/// the operations of [`J2ErrorTerms::apply`], in its order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct J2ErrorTerms {
    pub u: Vector3<f64>,
    pub e: Vector3<f64>,
    /// `1 - 5 zeta^2`.
    pub dr_factor: f64,
    /// `35 zeta^2 - 5`.
    pub u_factor: f64,
    /// `10 zeta`.
    pub ten_zeta: f64,
    /// `-k / |rho|^5`.
    pub minus_k_r5: f64,
}

impl J2ErrorTerms {
    /// `-(k/|rho|^5) ((1 - 5 zeta^2) dR + ((35 zeta^2 - 5) u.dR - 10 zeta e.dR) u + (2 e.dR - 10 zeta u.dR) e)`.
    #[inline]
    pub(crate) fn apply(&self, dr_m: &Vector3<f64>) -> Vector3<f64> {
        let (u, e) = (&self.u, &self.e);
        let (u_dr, e_dr) = (u.dot(dr_m), e.dot(dr_m));
        let bracket = self.dr_factor * dr_m
            + (self.u_factor * u_dr - self.ten_zeta * e_dr) * u
            + (2.0 * e_dr - self.ten_zeta * u_dr) * e;
        self.minus_k_r5 * bracket
    }
}

impl Gravity {
    /// The J2 part of `G dR` at `r_m` as coefficients (`None` for the point mass or without
    /// gravity), for the batch engine.
    pub(crate) fn j2_error_terms(&self, r_m: &Vector3<f64>) -> Option<J2ErrorTerms> {
        match &self.model {
            GravityModel::J2(term) if self.mu_m3_s2 != 0.0 => {
                let rho = r_m - self.earth_center_m;
                Some(J2Local::new(self.mu_m3_s2, term, &rho, rho.norm_squared()).error_terms())
            }
            _ => None,
        }
    }

    /// The J2 term's `k = 1.5 J2 mu a^2` and polar axis (`None` for the point mass or without
    /// gravity), for the batch engine's lanes, which evaluate eq. (9.1) as [`Gravity::acceleration`]
    /// does.
    pub(crate) fn j2_constant(&self) -> Option<(f64, Vector3<f64>)> {
        match &self.model {
            GravityModel::J2(term) if self.mu_m3_s2 != 0.0 => Some((j2_k(self.mu_m3_s2, term), term.polar_axis)),
            _ => None,
        }
    }
}

/// `k = 1.5 J2 mu a^2`.
#[inline]
fn j2_k(mu_m3_s2: f64, term: &J2Term) -> f64 {
    1.5 * term.j2 * mu_m3_s2 * term.equatorial_radius_m * term.equatorial_radius_m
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
