//! The navigation equations a SINS solves, eq. (7) (docs/METHOD.md section 2), in the inertial frame:
//! `dV/dt = A W + g(R)`, `dR/dt = V`, `dA/dt = A Omega`, with `Omega = skew(omega)`.
use crate::model::mul_skew;
use crate::model::Gravity;
use crate::model::OdeState;
use nalgebra::{Matrix3, Vector3};

/// The true sensor inputs at one instant, body axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyInputs {
    /// Apparent (specific) acceleration `W`, m/s^2.
    pub accel_m_s2: Vector3<f64>,
    /// Absolute angular rate `omega`, rad/s.
    pub rate_rad_s: Vector3<f64>,
}

/// Position, velocity (inertial frame) and attitude (body to inertial DCM).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// Position `R`, m.
    pub r_m: Vector3<f64>,
    /// Inertial velocity `V`, m/s.
    pub v_m_s: Vector3<f64>,
    /// DCM `A`, body to inertial.
    pub a: Matrix3<f64>,
}

impl OdeState for NavState {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self { r_m: self.r_m + h * k.r_m, v_m_s: self.v_m_s + h * k.v_m_s, a: self.a + h * k.a }
    }
}

impl NavState {
    /// True when every component is finite (the sum is, unless one is NaN or infinite, or the
    /// state is absurdly large).
    #[inline]
    #[must_use]
    pub fn is_finite(&self) -> bool {
        (self.r_m.sum() + self.v_m_s.sum() + self.a.sum()).is_finite()
    }
}

/// The right-hand side of eq. (7) for inputs `W`, `omega` as measured.
#[inline]
#[must_use]
pub fn derivative(x: &NavState, inputs: &BodyInputs, gravity: &Gravity) -> NavState {
    derivative_with_gravity(x, inputs, &gravity.acceleration(&x.r_m))
}

/// The right-hand side of eq. (7) with `g(R)` already evaluated (m/s^2).
#[inline]
#[must_use]
pub fn derivative_with_gravity(x: &NavState, inputs: &BodyInputs, g_m_s2: &Vector3<f64>) -> NavState {
    NavState { r_m: x.v_m_s, v_m_s: x.a * inputs.accel_m_s2 + g_m_s2, a: mul_skew(&x.a, &inputs.rate_rad_s) }
}
