//! The error model, eq. (8) (METHOD.md section 4), linearised about the nominal flight:
//! ```text
//! d(dV)/dt = A dW + dA W + dg,   dg = G(rho) dR
//! d(dR)/dt = dV
//! d(dA)/dt = A dOmega + dA Omega
//! ```
//! with `dW = b_a + M_a W` and `dOmega = skew(b_g + M_g omega)` (section 3). The fourth line of (8),
//! `dA/dt = A Omega`, is the nominal attitude of [`crate::navigation`], integrated in the same step.
use crate::attitude::skew;
use crate::flight::BodyInputs;
use crate::navigation::NavState;
use crate::rk4::OdeState;
use crate::sensor::AffineError;
use nalgebra::{Matrix3, Vector3};

/// The errors "computed minus true": velocity, position (inertial frame) and DCM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorState {
    /// `dV`, m/s.
    pub dv_m_s: Vector3<f64>,
    /// `dR`, m.
    pub dr_m: Vector3<f64>,
    /// `dA`, the error of the body-to-inertial DCM.
    pub da: Matrix3<f64>,
}

impl ErrorState {
    /// No error.
    pub const ZERO: Self = Self { dv_m_s: Vector3::new(0.0, 0.0, 0.0), dr_m: Vector3::new(0.0, 0.0, 0.0), da: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    /// True when every component is finite (see [`NavState::is_finite`]).
    #[inline]
    #[must_use]
    pub fn is_finite(&self) -> bool {
        (self.dv_m_s.sum() + self.dr_m.sum() + self.da.sum()).is_finite()
    }
}

impl OdeState for ErrorState {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self { dv_m_s: self.dv_m_s + h * k.dv_m_s, dr_m: self.dr_m + h * k.dr_m, da: self.da + h * k.da }
    }
}

/// The sensor errors that drive (8), as affine maps of the true inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorErrors {
    /// Accelerometer triad: `dW = b + M W`, m/s^2.
    pub accelerometer: AffineError,
    /// Gyro triad: `d omega = b + M omega`, rad/s.
    pub gyro: AffineError,
}

/// The right-hand side of (8) at one instant: nominal attitude `a`, true inputs, and the gravity
/// gradient `G` at the nominal position.
#[inline]
#[must_use]
pub fn derivative(
    a: &Matrix3<f64>,
    e: &ErrorState,
    inputs: &BodyInputs,
    sensors: &SensorErrors,
    gravity_gradient: &Matrix3<f64>,
) -> ErrorState {
    let d_accel = sensors.accelerometer.error(&inputs.accel_m_s2);
    let d_rate = sensors.gyro.error(&inputs.rate_rad_s);
    ErrorState {
        dv_m_s: a * d_accel + e.da * inputs.accel_m_s2 + gravity_gradient * e.dr_m,
        dr_m: e.dv_m_s,
        da: a * skew(&d_rate) + e.da * skew(&inputs.rate_rad_s),
    }
}

/// The nominal flight and its errors, integrated together in one RK4 step (section 4: the nominal
/// `R(t)` that `dg` needs comes from the same integration).
#[inline]
#[must_use]
pub fn joint_derivative(
    x: &(NavState, ErrorState),
    inputs: &BodyInputs,
    sensors: &SensorErrors,
    gravity: &crate::gravity::Gravity,
) -> (NavState, ErrorState) {
    let (nominal, error) = x;
    let (g, gradient) = gravity.acceleration_and_gradient(&nominal.r_m);
    (
        crate::navigation::derivative_with_gravity(nominal, inputs, &g),
        derivative(&nominal.a, error, inputs, sensors, &gradient),
    )
}
