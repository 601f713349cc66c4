//! The Earth's constants, one set for gravity (point mass and J2) and for the launch site's
//! ellipsoid and rotation.

/// The article's `b00`, the Earth's gravitational parameter, m^3/s^2.
pub const MU_EARTH_M3_S2: f64 = 3.986e14;
/// The Earth's mean radius used for the launch-centred frame, m.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// WGS84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared, `f (2 - f)`.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// The Earth's rotation rate (WGS84), rad/s.
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;

/// The Earth's second zonal harmonic (WGS84 / EGM96 value), dimensionless.
pub const J2_EARTH: f64 = 1.082_63e-3;
/// The Earth's equatorial radius, m: the `a` the J2 value belongs to (the WGS84 semi-major axis).
pub const EQUATORIAL_RADIUS_M: f64 = WGS84_A_M;
