//! The error model, eq. (8) (docs/METHOD.md section 4), linearised about the nominal flight:
//! ```text
//! d(dV)/dt = A dW + dA W + dg,   dg = G(rho) dR
//! d(dR)/dt = dV
//! d(dA)/dt = A dOmega + dA Omega
//! ```
//! with `dW = b_a + M_a W` and `dOmega = skew(b_g + M_g omega)` (section 3). The fourth line of (8),
//! `dA/dt = A Omega`, is the nominal attitude of [`crate::model`], integrated in the same step.
use crate::model::derivative_with_gravity;
use crate::model::mul_skew;
use crate::model::AffineError;
use crate::model::BodyInputs;
use crate::model::Gravity;
use crate::model::NavState;
use crate::model::{rk4_step, OdeState};
use nalgebra::{Matrix3, Vector3};

#[cfg(target_arch = "x86_64")]
mod avx2;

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
    pub const ZERO: Self = Self {
        dv_m_s: Vector3::new(0.0, 0.0, 0.0),
        dr_m: Vector3::new(0.0, 0.0, 0.0),
        da: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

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

/// The true inputs at one RK4 stage time with the sensor errors they cause (section 3), computed
/// once per distinct time of a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrivenInputs {
    /// True `W` and `omega`.
    pub truth: BodyInputs,
    /// `dW`, m/s^2.
    pub accel_error_m_s2: Vector3<f64>,
    /// `d omega`, rad/s.
    pub rate_error_rad_s: Vector3<f64>,
}

impl SensorErrors {
    /// The sensor errors at the true inputs.
    #[inline]
    #[must_use]
    pub fn drive(&self, truth: &BodyInputs) -> DrivenInputs {
        DrivenInputs {
            truth: *truth,
            accel_error_m_s2: self.accelerometer.error(&truth.accel_m_s2),
            rate_error_rad_s: self.gyro.error(&truth.rate_rad_s),
        }
    }
}

/// The right-hand side of (8) at one instant: nominal attitude `a`, the driven inputs, and the
/// gravity error `dg = G dR` at the nominal position.
#[inline]
#[must_use]
pub fn error_derivative(a: &Matrix3<f64>, e: &ErrorState, d: &DrivenInputs, dg_m_s2: &Vector3<f64>) -> ErrorState {
    ErrorState {
        dv_m_s: a * d.accel_error_m_s2 + e.da * d.truth.accel_m_s2 + dg_m_s2,
        dr_m: e.dv_m_s,
        // A dOmega + dA Omega, each product with a skew matrix done column-wise.
        da: mul_skew(a, &d.rate_error_rad_s) + mul_skew(&e.da, &d.truth.rate_rad_s),
    }
}

/// The nominal flight and its errors, integrated together in one RK4 step (section 4: the nominal
/// `R(t)` that `dg` needs comes from the same integration).
#[inline]
#[must_use]
pub fn joint_derivative(x: &(NavState, ErrorState), d: &DrivenInputs, gravity: &Gravity) -> (NavState, ErrorState) {
    let (nominal, error) = x;
    let (g, dg) = gravity.acceleration_and_error(&nominal.r_m, &error.dr_m);
    (derivative_with_gravity(nominal, &d.truth, &g), error_derivative(&nominal.a, error, d, &dg))
}

/// One RK4 step of the joint system over `x`, from the true inputs at the step's start, middle and
/// end: `*x = rk4_step(x, h, &driven, |x, d| joint_derivative(x, d, gravity))` with `driven` the
/// inputs through [`SensorErrors::drive`], bit for bit. Where the CPU has AVX2 the step runs on one
/// 256-bit register per 3-vector and DCM column, with the state kept in registers through the four
/// stages and the sensor errors computed there too (`avx2.rs`). It updates `x` in place: returned
/// by value, the state was copied by `memcpy`, whose wide loads of the step's narrower stores the
/// CPU cannot forward.
#[inline]
pub fn joint_rk4_step(
    x: &mut (NavState, ErrorState),
    h_s: f64,
    inputs: &[BodyInputs; 3],
    sensors: &SensorErrors,
    gravity: &Gravity,
) {
    // The fused step has point-mass gravity only; J2 takes the generic step.
    #[cfg(target_arch = "x86_64")]
    if gravity.is_point_mass() && std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { avx2::joint_rk4_step(x, h_s, inputs, sensors, gravity) };
        return;
    }
    let driven = [sensors.drive(&inputs[0]), sensors.drive(&inputs[1]), sensors.drive(&inputs[2])];
    *x = rk4_step(x, h_s, &driven, |x, d| joint_derivative(x, d, gravity));
}
