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
/// One micro-g in m/s^2.
pub const MICRO_G: f64 = STANDARD_GRAVITY_M_S2 * 1e-6;
/// Angle random walk: one deg/sqrt(h) in rad/sqrt(s) (docs/METHOD.md section 8).
pub const DEG_PER_RT_H: f64 = DEG / 60.0;
/// Angle random walk as a datasheet's rate noise density: one deg/h/sqrt(Hz) in rad/sqrt(s), a
/// two-sided density like [`MICRO_G_PER_RT_HZ`] (1 deg/h/sqrt(Hz) = 1/60 deg/sqrt(h)).
pub const DEG_PER_H_PER_RT_HZ: f64 = DEG_PER_H;
/// Angle random walk as a MEMS datasheet's rate noise density: one deg/s/sqrt(Hz) in rad/sqrt(s)
/// (two-sided; 1 deg/s/sqrt(Hz) = 60 deg/sqrt(h)).
pub const DEG_PER_S_PER_RT_HZ: f64 = DEG_PER_S;
/// Velocity random walk: one m/s/sqrt(h) in m/s/sqrt(s).
pub const M_S_PER_RT_H: f64 = 1.0 / 60.0;
/// Velocity random walk: one ug/sqrt(Hz) in m/s/sqrt(s) (a two-sided density, the usual datasheet
/// reading).
pub const MICRO_G_PER_RT_HZ: f64 = MICRO_G;
/// Rate random walk: one deg/h/sqrt(h) in rad/s/sqrt(s).
pub const DEG_PER_H_PER_RT_H: f64 = DEG_PER_H / 60.0;
/// Acceleration random walk: one m/s^2/sqrt(h) in m/s^2/sqrt(s).
pub const M_S2_PER_RT_H: f64 = 1.0 / 60.0;
