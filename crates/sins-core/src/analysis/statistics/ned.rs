//! The statistics in the local level of a geodetic (aircraft) flight (docs/METHOD.md section 9,
//! eqs. 9.11-9.15): the covariance, the mean and the Monte Carlos of the components mapped by the
//! first-order [`ned_map`] to north, east, down, the NED velocity and roll, pitch, heading, the
//! same map as the runs' `errors_ned.csv`, so the two agree exactly.
use crate::analysis::{mapped, mapped_moments, sigma_of, Covariance, MonteCarlo};
use crate::flight::LaunchFrame;
use crate::model::NavState;
use crate::run::{ned_map, COMPONENT_COUNT, NED_ERROR_COUNT};
use nalgebra::SMatrix;

/// The nine local-level errors at one time, in the order of [`crate::run::NED_CSV_HEADER`] after
/// `t` (m, m/s, rad).
pub type NedRow = [f64; NED_ERROR_COUNT];

/// The statistics of a geodetic flight's errors in the local level, at the rows of the inertial
/// ones, sensor noise included.
#[derive(Debug, Clone, PartialEq)]
pub struct NedStatistics {
    /// The rows' times, s.
    pub t_s: Vec<f64>,
    /// The mean (the linear model at the present values) mapped.
    pub mean: Vec<NedRow>,
    /// The covariance `M P M^T`, `M` the local-level map of the components (m, m/s, rad).
    pub covariance: Vec<SMatrix<f64, NED_ERROR_COUNT, NED_ERROR_COUNT>>,
    /// Its diagonal's square root.
    pub sigma: Vec<NedRow>,
    /// The linear-model Monte Carlo's mean and sigma, when it ran.
    pub monte_carlo: Option<(Vec<NedRow>, Vec<NedRow>)>,
    /// The exact-error Monte Carlo's, when it ran.
    pub nonlinear: Option<(Vec<NedRow>, Vec<NedRow>)>,
}

impl NedStatistics {
    /// The statistics of the components in `covariance` (and the Monte Carlos) in the local level
    /// over `frame`, the nominal vehicle `nominal` at each row, `start_s` the frame's time. Roll
    /// and heading are NaN within 1 deg of pitch +-90 deg, as in the runs (where they are
    /// undefined).
    #[must_use]
    pub fn compute(
        frame: &LaunchFrame,
        start_s: f64,
        nominal: &[NavState],
        covariance: &Covariance,
        monte_carlo: Option<&MonteCarlo>,
        nonlinear: Option<&MonteCarlo>,
    ) -> Self {
        let maps: Vec<SMatrix<f64, NED_ERROR_COUNT, COMPONENT_COUNT>> =
            covariance.t_s.iter().zip(nominal).map(|(t, n)| ned_map(frame, t - start_s, n)).collect();
        let full: Vec<_> = maps.iter().zip(&covariance.covariance).map(|(m, p)| m * p * m.transpose()).collect();
        Self {
            t_s: covariance.t_s.clone(),
            mean: maps.iter().zip(&covariance.mean).map(|(m, x)| mapped(m, x)).collect(),
            sigma: full.iter().map(sigma_of).collect(),
            covariance: full,
            monte_carlo: monte_carlo.and_then(|mc| mapped_moments(&maps, mc)),
            nonlinear: nonlinear.and_then(|mc| mapped_moments(&maps, mc)),
        }
    }
}
