//! Sensor error model of a triad (docs/METHOD.md section 3), the same form for the accelerometers and
//! the gyros (the article's ДУС).
//!
//! ```text
//! dx = bx + kx x + (1+kx) phi1 y - (1+kx) phi2 z
//! dy = by + ky y - (1+ky) phi3 x + (1+ky) phi4 z
//! dz = bz + kz z + (1+kz) phi5 x - (1+kz) phi6 y
//! ```
//! i.e. `d = b + M x` with `M = (I + K)(I + N) - I`, evaluated at the true value `x`.
use crate::error::{all_finite, Result, SinsError};
use crate::units::{ARCMIN, DEG_PER_H, MILLI_G, PPM};
use nalgebra::{Matrix3, Vector3};

/// The largest |scale-factor error| [`TriadErrors::validate`] accepts: 1e3 (100 000 %). Far above
/// any sensor; above it the error is a mistyped number or unit, and the run would overflow.
pub const MAX_SCALE_ERROR: f64 = 1e3;
/// The largest |non-orthogonality| accepted, rad (1e3 rad; the model is one of small angles).
pub const MAX_NONORTHOGONALITY_RAD: f64 = 1e3;
/// The largest |bias| accepted, in the sensor's SI unit: 1e6 m/s^2 (about 100 000 g) for an
/// accelerometer, 1e6 rad/s (about 2e11 deg/h) for a gyro. Below it a bias times any duration the
/// grid allows (at most 1e9 steps) stays far from overflow.
pub const MAX_BIAS_SI: f64 = 1e6;

/// Errors of one sensor triad, in SI: bias in the measured unit (m/s^2 or rad/s), dimensionless
/// scale-factor errors, non-orthogonality coefficients phi1..phi6 in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TriadErrors {
    /// Constant offset (the article's "dead zone"), per axis, in the sensor's SI unit.
    pub bias: Vector3<f64>,
    /// Scale-factor errors kx, ky, kz (0.01 = 1 %).
    pub scale: Vector3<f64>,
    /// Non-orthogonality phi1..phi6, radians.
    pub nonorthogonality_rad: [f64; 6],
}

impl TriadErrors {
    /// No errors.
    pub const ZERO: Self =
        Self { bias: Vector3::new(0.0, 0.0, 0.0), scale: Vector3::new(0.0, 0.0, 0.0), nonorthogonality_rad: [0.0; 6] };

    /// Accelerometer errors from engineering units: bias in m/s^2, scale (fraction),
    /// non-orthogonality in arc-minutes.
    #[must_use]
    pub fn accelerometer(bias_m_s2: [f64; 3], scale: [f64; 3], nonorthogonality_arcmin: [f64; 6]) -> Self {
        Self::from_units(bias_m_s2, 1.0, scale, 1.0, nonorthogonality_arcmin)
    }

    /// Accelerometer errors with the bias in milli-g and the scale in ppm.
    #[must_use]
    pub fn accelerometer_mg_ppm(bias_mg: [f64; 3], scale_ppm: [f64; 3], nonorthogonality_arcmin: [f64; 6]) -> Self {
        Self::from_units(bias_mg, MILLI_G, scale_ppm, PPM, nonorthogonality_arcmin)
    }

    /// Gyro errors from engineering units: bias in deg/h, scale (fraction), non-orthogonality in
    /// arc-minutes.
    #[must_use]
    pub fn gyro(bias_deg_h: [f64; 3], scale: [f64; 3], nonorthogonality_arcmin: [f64; 6]) -> Self {
        Self::from_units(bias_deg_h, DEG_PER_H, scale, 1.0, nonorthogonality_arcmin)
    }

    fn from_units(bias: [f64; 3], bias_unit: f64, scale: [f64; 3], scale_unit: f64, phi_arcmin: [f64; 6]) -> Self {
        Self {
            bias: Vector3::from(bias) * bias_unit,
            scale: Vector3::from(scale) * scale_unit,
            nonorthogonality_rad: phi_arcmin.map(|p| p * ARCMIN),
        }
    }

    /// The SI parameters as the 12 numbers `[b (3), k (3), phi1..phi6]`: the order of one triad in
    /// a batch parameter row.
    #[must_use]
    pub fn to_array(&self) -> [f64; 12] {
        let mut out = [0.0; 12];
        out[..3].copy_from_slice(self.bias.as_slice());
        out[3..6].copy_from_slice(self.scale.as_slice());
        out[6..].copy_from_slice(&self.nonorthogonality_rad);
        out
    }

    /// The inverse of [`Self::to_array`]; `field` names the source in the error for a non-finite
    /// entry.
    pub fn from_array(field: &str, p: &[f64; 12]) -> Result<Self> {
        all_finite(field, p)?;
        let mut phi = [0.0; 6];
        phi.copy_from_slice(&p[6..]);
        Ok(Self {
            bias: Vector3::new(p[0], p[1], p[2]),
            scale: Vector3::new(p[3], p[4], p[5]),
            nonorthogonality_rad: phi,
        })
    }

    /// `N`, the non-orthogonality matrix `[[0, phi1, -phi2], [-phi3, 0, phi4], [phi5, -phi6, 0]]`.
    #[must_use]
    pub fn nonorthogonality_matrix(&self) -> Matrix3<f64> {
        let p = &self.nonorthogonality_rad;
        Matrix3::new(0.0, p[0], -p[1], -p[2], 0.0, p[3], p[4], -p[5], 0.0)
    }

    /// `M = (I + K)(I + N) - I`: the error is `b + M x`.
    #[must_use]
    pub fn matrix(&self) -> Matrix3<f64> {
        let i = Matrix3::identity();
        (i + Matrix3::from_diagonal(&self.scale)) * (i + self.nonorthogonality_matrix()) - i
    }

    /// Checks that every parameter is finite and within [`MAX_BIAS_SI`], [`MAX_SCALE_ERROR`] and
    /// [`MAX_NONORTHOGONALITY_RAD`], naming `field.bias[i]`, `field.scale[i]`,
    /// `field.nonorthogonality[i]` (SI values), so that an absurd error is refused as such rather
    /// than overflowing the run later.
    pub fn validate(&self, field: &str) -> Result<()> {
        all_finite(&format!("{field}.bias"), self.bias.as_slice())?;
        all_finite(&format!("{field}.scale"), self.scale.as_slice())?;
        all_finite(&format!("{field}.nonorthogonality"), &self.nonorthogonality_rad)?;
        let unit = if field.starts_with("gyro") { "rad/s" } else { "m/s^2" };
        for (name, values, bound, what) in [
            ("bias", self.bias.as_slice(), MAX_BIAS_SI, format!("|bias| above 1e6 {unit}")),
            ("scale", self.scale.as_slice(), MAX_SCALE_ERROR, "|scale-factor error| above 1e3 (100000 %)".to_owned()),
            (
                "nonorthogonality",
                &self.nonorthogonality_rad[..],
                MAX_NONORTHOGONALITY_RAD,
                "|non-orthogonality| above 1e3 rad".to_owned(),
            ),
        ] {
            if let Some(i) = values.iter().position(|v| v.abs() > bound) {
                return Err(SinsError::OutOfRange {
                    field: format!("{field}.{name}[{i}]"),
                    value: values[i],
                    reason: format!("{what} is not a sensor error (check the number and its unit)"),
                });
            }
        }
        Ok(())
    }

    /// Precomputes `(b, M)` for the inner loop.
    #[must_use]
    pub fn affine(&self) -> AffineError {
        AffineError { bias: self.bias, matrix: self.matrix() }
    }
}

/// A triad's error as the affine map `x -> b + M x`, precomputed once per run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineError {
    /// `b`, in the sensor's SI unit.
    pub bias: Vector3<f64>,
    /// `M = (I + K)(I + N) - I`.
    pub matrix: Matrix3<f64>,
}

impl AffineError {
    /// The measurement error at the true value `x`: `b + M x`.
    #[inline]
    #[must_use]
    pub fn error(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.bias + self.matrix * x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_form_equals_the_articles_rows() {
        let e = TriadErrors {
            bias: Vector3::new(0.1, -0.2, 0.3),
            scale: Vector3::new(0.01, -0.02, 0.03),
            nonorthogonality_rad: [1e-3, -2e-3, 3e-3, -4e-3, 5e-3, -6e-3],
        };
        let (w, b, k, p) = (Vector3::new(3.0, -5.0, 7.0), e.bias, e.scale, e.nonorthogonality_rad);
        // The three rows of docs/METHOD.md section 3, written out.
        let rows = Vector3::new(
            b.x + k.x * w.x + (1.0 + k.x) * p[0] * w.y - (1.0 + k.x) * p[1] * w.z,
            b.y + k.y * w.y - (1.0 + k.y) * p[2] * w.x + (1.0 + k.y) * p[3] * w.z,
            b.z + k.z * w.z + (1.0 + k.z) * p[4] * w.x - (1.0 + k.z) * p[5] * w.y,
        );
        assert!((e.affine().error(&w) - rows).norm() < 1e-15);
    }

    #[test]
    fn engineering_units_convert_to_si() {
        let g = TriadErrors::gyro([1.0; 3], [0.01; 3], [1.0; 6]);
        assert!((g.bias.x - 4.848_136_811_095_36e-6).abs() < 1e-18);
        assert!((g.nonorthogonality_rad[0] - 2.908_882_086_657_216e-4).abs() < 1e-18);
        let a = TriadErrors::accelerometer_mg_ppm([1.0; 3], [100.0; 3], [0.0; 6]);
        assert!((a.bias.y - 0.009_806_65).abs() < 1e-15);
        assert!((a.scale.z - 1e-4).abs() < 1e-18);
        let back = TriadErrors::from_array("x", &g.to_array()).unwrap();
        assert_eq!(back, g);
    }
}
