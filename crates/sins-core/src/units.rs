//! Engineering units, converted to SI at the edges only. Multiply a value in the named unit by
//! the constant to get SI (radians, m/s^2, rad/s, dimensionless).
use std::f64::consts::PI;

/// One degree in radians.
pub const DEG: f64 = PI / 180.0;
/// One arc-minute in radians.
pub const ARCMIN: f64 = PI / (180.0 * 60.0);
/// One degree per hour in rad/s.
pub const DEG_PER_H: f64 = PI / (180.0 * 3600.0);
/// One degree per second in rad/s.
pub const DEG_PER_S: f64 = PI / 180.0;
/// Standard gravity in m/s^2 (for milli-g).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;
/// One milli-g in m/s^2.
pub const MILLI_G: f64 = STANDARD_GRAVITY_M_S2 * 1e-3;
/// One part per million (dimensionless).
pub const PPM: f64 = 1e-6;
