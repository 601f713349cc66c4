//! Flights and sensor sets shared by the top-level tests.
#![allow(dead_code)]
use nalgebra::Vector3;
use sins::{BodyInputs, Flight, Problem, TriadErrors};

/// A smooth flight that rotates about all three axes and accelerates: thrust-like W along body X
/// with wobbles, rates of a few deg/s.
pub fn tumbling_flight() -> Flight {
    Flight::from_fn(|t| BodyInputs {
        accel_m_s2: Vector3::new(25.0 + 3.0 * (0.3 * t).sin(), 2.0 * (0.2 * t).cos(), -1.5 + 0.5 * (0.7 * t).sin()),
        rate_rad_s: Vector3::new(0.05 * (0.5 * t).sin(), 0.03 + 0.01 * (0.4 * t).cos(), -0.04 * (0.1 * t).cos()),
    })
}

/// The article's sensor table (docs/METHOD.md section 7), the same on every axis, all positive.
pub fn article_triads() -> (TriadErrors, TriadErrors) {
    (TriadErrors::accelerometer([0.01; 3], [0.01; 3], [1.0; 6]), TriadErrors::gyro([1.0; 3], [0.01; 3], [1.0; 6]))
}

/// Scales every error source of a problem (sensors and initial errors) by `factor`.
pub fn scale_errors(p: &Problem, factor: f64) -> Problem {
    let mut q = p.with_sensor_parameters(&p.sensor_parameters().map(|v| v * factor)).expect("finite");
    q.initial_errors.position_m *= factor;
    q.initial_errors.velocity_m_s *= factor;
    q.initial_errors.attitude = match q.initial_errors.attitude {
        sins::AttitudeError::Angles(d) => sins::AttitudeError::Angles(d * factor),
        sins::AttitudeError::Rotation(r) => sins::AttitudeError::Rotation(r * factor),
    };
    q
}

/// Largest |a - b| over a series, divided by the largest |b|.
pub fn max_relative_difference(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let scale = b.iter().map(nalgebra::Matrix::norm).fold(0.0, f64::max);
    a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max) / scale
}
