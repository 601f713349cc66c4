//! The one error type of `sins-core`. Every variant carries what a user needs to find the fault:
//! the field, the row and column, or the simulated time. Numbers print as `{:?}`, the shortest
//! text that reads back to the same value (`1e-300`, not 300 zeros).
use thiserror::Error;

/// Everything that can go wrong, from a bad scenario key to a run that left the finite numbers.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SinsError {
    /// A value that must be a finite number is NaN or infinite.
    #[error("{field} is not finite ({value:?})")]
    NonFinite { field: String, value: f64 },

    /// A value outside the range the method accepts (a non-positive step, say).
    #[error("{field} = {value:?} is invalid: {reason}")]
    OutOfRange { field: String, value: f64, reason: String },

    /// Sample times must increase strictly.
    #[error("flight time is not strictly increasing at row {row}: t = {t_s:?} s after {previous_s:?} s")]
    TimeNotIncreasing { row: usize, t_s: f64, previous_s: f64 },

    /// A tabulated flight needs at least two samples to interpolate.
    #[error("flight has {count} sample(s); at least 2 are needed")]
    TooFewSamples { count: usize },

    /// Arrays that must have one entry per sample (or a fixed width) do not.
    #[error("{field} has length {found}, expected {expected}")]
    LengthMismatch { field: String, expected: usize, found: usize },

    /// The step is longer than the simulated span.
    #[error("step_s = {step_s:?} s is longer than the flight ({duration_s:?} s)")]
    StepLongerThanFlight { step_s: f64, duration_s: f64 },

    /// The requested span runs past the end of the flight data.
    #[error("duration_s = {duration_s:?} s runs past the end of the flight data ({available_s:?} s available)")]
    DurationBeyondFlight { duration_s: f64, available_s: f64 },

    /// A position (initial, or on the nominal path or the SINS's solution at `t_s`) closer to the
    /// Earth's centre than the radius where point-mass gravity passes 1000 m/s^2: gravity is
    /// singular at the centre and no flight goes there.
    #[error("{field} at t = {t_s:?} s is {distance_m:.6} m from the Earth's centre, inside the {limit_m:.6} m radius where point-mass gravity passes 1000 m/s^2: the path runs through the Earth (check gravity.earth_center_m, the initial state and the flight)")]
    AtEarthCenter { field: String, t_s: f64, distance_m: f64, limit_m: f64 },

    /// A given direction-cosine matrix is not a proper rotation.
    #[error("{field} is not a rotation matrix: |A^T A - I| = {orthogonality_error:.3e}, det = {det:?}")]
    NotRotation { field: String, orthogonality_error: f64, det: f64 },

    /// The run produced a non-finite or overflowing state (a flight through the Earth's centre, a
    /// step far too large for the dynamics).
    #[error("the integration became non-finite at t = {t_s:?} s (step too large for the dynamics, or a pass through the Earth's centre)")]
    Diverged { t_s: f64 },

    /// The integrated attitude matrix stopped being a rotation: the step is too large for the body
    /// rates (RK4 of `dA/dt = A Omega` needs `|omega| h` well below 1).
    #[error("at t = {t_s:?} s the attitude matrix is no longer a rotation (|A^T A - I| = {orthogonality_error:.3e}): step_s is too large for the body rates")]
    StepTooLarge { t_s: f64, orthogonality_error: f64 },

    /// The run was stopped through [`crate::Problem::cancel`].
    #[error("the run was cancelled at t = {t_s:?} s")]
    Cancelled { t_s: f64 },

    /// A Monte Carlo was stopped through its cancel flag.
    #[error("the Monte Carlo was cancelled after {done} of {runs} samples")]
    MonteCarloCancelled { done: usize, runs: usize },

    /// A scenario or requirements text could not be parsed; `message` names the key and the line.
    #[error("parse error: {message}")]
    Parse { message: String },

    /// A flight CSV cell or header is wrong.
    #[error("flight CSV {path}: row {row}, column {column}: {reason}")]
    Csv { path: String, row: usize, column: String, reason: String },

    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },

    /// A scenario field is missing or contradicts another one.
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
}

/// The crate's result type.
pub type Result<T, E = SinsError> = std::result::Result<T, E>;

/// `Ok(value)` when finite, else [`SinsError::NonFinite`] naming `field`.
pub(crate) fn finite(field: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SinsError::NonFinite { field: field(), value })
    }
}

/// Checks every component of a slice, naming the first bad one as `field[i]`.
pub(crate) fn all_finite(field: &str, values: &[f64]) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        finite(|| format!("{field}[{i}]"), *v)?;
    }
    Ok(())
}
