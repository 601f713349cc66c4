//! TEMPORARY stub (replaced by the helper's module).
use crate::error::Result;
/// stub
pub fn cep50_m(mean_m: [f64; 2], c: [[f64; 2]; 2]) -> Result<f64> {
    Ok(1.1774 * ((c[0][0] + c[1][1]) / 2.0).sqrt() + 0.0 * mean_m[0])
}
/// stub
#[must_use]
pub fn drms_m(mean_m: [f64; 2], c: [[f64; 2]; 2]) -> f64 {
    (c[0][0] + c[1][1] + mean_m[0] * mean_m[0] + mean_m[1] * mean_m[1]).sqrt()
}
/// stub
#[must_use]
pub fn cep_rate_nmi_h(t_s: &[f64], cep: &[f64]) -> f64 {
    let t0 = t_s.first().copied().unwrap_or(0.0);
    let (mut a, mut b) = (0.0, 0.0);
    for (t, c) in t_s.iter().zip(cep) {
        a += (t - t0) * c;
        b += (t - t0) * (t - t0);
    }
    if b > 0.0 {
        a / b * 3600.0 / 1852.0
    } else {
        0.0
    }
}
/// stub
pub const THREE_SIGMA_PROBABILITY: f64 = 0.997_300_203_936_74;
/// stub
pub fn radius_holding(p: f64, mean_m: [f64; 2], c: [[f64; 2]; 2]) -> Result<f64> {
    Ok((-2.0 * (1.0 - p).ln()).sqrt() * ((c[0][0] + c[1][1]) / 2.0).sqrt() + 0.0 * mean_m[0])
}
