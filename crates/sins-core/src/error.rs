//! The one error type of `sins-core`. Every variant carries what a user needs to find the fault:
//! the field, the file line and column (or the 0-based index into an array), or the simulated
//! time. Times and values print through [`short`]: rounded to 12 significant digits, then the
//! shortest text that reads back to that (`0.1`, not `0.09999999999999999`; `1e-300`, not 300
//! zeros; `-0.0` as `0.0`). Counts (`output_every`, `runs`) print as integers.
use thiserror::Error;

/// Everything that can go wrong, from a bad scenario key to a run that left the finite numbers.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SinsError {
    /// A value that must be a finite number is NaN or infinite.
    #[error("{field} is not finite ({})", short(*.value))]
    NonFinite { field: String, value: f64 },

    /// A value outside the range the method accepts (a non-positive step, say).
    #[error("{field} = {} is invalid: {reason}", short(*.value))]
    OutOfRange { field: String, value: f64, reason: String },

    /// A count outside the range the method accepts (`output_every = 0`, `runs = 1`).
    #[error("{field} = {value} is invalid: {reason}")]
    CountOutOfRange { field: String, value: usize, reason: String },

    /// Sample times must increase strictly; `row` is the 0-based index of the sample in the arrays.
    #[error("flight time is not strictly increasing at index {row}: t = {} s after {} s", short(*.t_s), short(*.previous_s))]
    TimeNotIncreasing { row: usize, t_s: f64, previous_s: f64 },

    /// Two samples (0-based indices `index` and `index + 1`) so close in time that the change
    /// between them overflows the slope.
    #[error("flight samples at index {index} and {} are {} s apart: too close for the change between them (the slope overflows)", .index + 1, short(*.dt_s))]
    SamplesTooClose { index: usize, dt_s: f64 },

    /// A tabulated flight needs at least two samples to interpolate.
    #[error("flight has {count} sample(s); at least 2 are needed")]
    TooFewSamples { count: usize },

    /// Arrays that must have one entry per sample (or a fixed width) do not.
    #[error("{field} has length {found}, expected {expected}")]
    LengthMismatch { field: String, expected: usize, found: usize },

    /// The step is longer than the simulated span.
    #[error("step_s = {} s is longer than the flight ({} s)", short(*.step_s), short(*.duration_s))]
    StepLongerThanFlight { step_s: f64, duration_s: f64 },

    /// The requested span runs past the end of the flight data.
    #[error("duration_s = {} s runs past the end of the flight data ({} s available)", short(*.duration_s), short(*.available_s))]
    DurationBeyondFlight { duration_s: f64, available_s: f64 },

    /// A position (initial, or on the nominal path or the SINS's solution at `t_s`) closer to the
    /// Earth's centre than the radius where point-mass gravity passes 1000 m/s^2: gravity is
    /// singular at the centre and no flight goes there.
    #[error("{field} at t = {} s is {} m from the Earth's centre, inside the {} m radius where point-mass gravity passes 1000 m/s^2: the path runs through the Earth (check gravity.earth_center_m, the initial state and the flight)", short(*.t_s), short(*.distance_m), short(*.limit_m))]
    AtEarthCenter { field: String, t_s: f64, distance_m: f64, limit_m: f64 },

    /// A given direction-cosine matrix is not a proper rotation.
    #[error("{field} is not a rotation matrix: |A^T A - I| = {orthogonality_error:.3e}, det = {}", short(*.det))]
    NotRotation { field: String, orthogonality_error: f64, det: f64 },

    /// The run produced a non-finite or overflowing state (a flight through the Earth's centre, a
    /// step far too large for the dynamics, inputs or initial errors that overflow; sensor errors
    /// too large to be errors are refused before, by [`crate::TriadErrors::validate`]).
    #[error("the integration became non-finite at t = {} s (a step too large for the dynamics, a pass through the Earth's centre, or flight inputs or initial errors large enough to overflow; absurd sensor errors are refused before the run)", short(*.t_s))]
    Diverged { t_s: f64 },

    /// The integrated attitude matrix stopped being a rotation: the step is too large for the body
    /// rates (RK4 of `dA/dt = A Omega` needs `|omega| h` well below 1).
    #[error("at t = {} s the attitude matrix is no longer a rotation (|A^T A - I| = {orthogonality_error:.3e}): step_s is too large for the body rates", short(*.t_s))]
    StepTooLarge { t_s: f64, orthogonality_error: f64 },

    /// The run was stopped through [`crate::Problem::cancel`].
    #[error("the run was cancelled at t = {} s", short(*.t_s))]
    Cancelled { t_s: f64 },

    /// A Monte Carlo was stopped through its cancel flag.
    #[error("the Monte Carlo was cancelled after {done} of {runs} samples")]
    MonteCarloCancelled { done: usize, runs: usize },

    /// A scenario or requirements text could not be parsed; `message` names the key and the line.
    #[error("parse error: {message}")]
    Parse { message: String },

    /// A flight CSV cell or header is wrong. `row` is the file's line number as an editor shows it
    /// (1 = the first line, blank and comment lines counted); `column` is `-` when no one column
    /// is at fault.
    #[error("flight CSV {path}: line {row}{}: {reason}", column_part(.column))]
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

/// A time or value for a message: rounded to 12 significant digits, then the shortest text that
/// reads back to the rounded value (`0.1 + 0.2` prints `0.3`, `1e-300` stays `1e-300`); `-0.0`
/// prints `0.0`; NaN and infinities as `NaN`, `inf`, `-inf`. Every variant of [`SinsError`] that
/// prints a time or a value uses it.
#[must_use]
pub fn short(value: f64) -> String {
    if value == 0.0 {
        return "0.0".to_owned();
    }
    if !value.is_finite() {
        return format!("{value:?}");
    }
    let rounded: f64 = format!("{value:.11e}").parse().unwrap_or(value);
    // Rounding up past the largest f64 would print inf: keep the value as it is.
    let shown = if rounded.is_finite() { rounded } else { value };
    format!("{shown:?}")
}

/// The Rust type names that serde puts in its messages, and what the user wrote instead. Those
/// of a struct read from a sequence (`struct Scenario with 11 elements`, a JSON array) come first.
const SERDE_WORDS: [(&str, &str); 25] = [
    ("struct Scenario with 14 elements", "a table of the scenario's keys (duration_s, step_s, [flight], ...)"),
    ("struct Scenario", "a table of the scenario's keys (duration_s, step_s, [flight], ...)"),
    ("struct GravitySpec", "the [gravity] section (a table)"),
    ("struct LaunchSpec", "the [launch] section (a table)"),
    ("struct InitialSpec", "the [initial] section (a table)"),
    ("struct FlightSpec", "the [flight] section (a table)"),
    ("struct SegmentSpec", "a [[flight.segment]] table"),
    ("struct InitialErrorsSpec", "the [initial_errors] section (a table)"),
    ("struct AccelerometerSpec", "the [accelerometer] section (a table)"),
    ("struct GyroSpec", "the [gyro] section (a table)"),
    ("struct UncertaintySpec", "the [uncertainty] section (a table)"),
    ("struct AidingSpec", "an [[aiding]] table"),
    ("struct FilterSpec", "the [filter] section (a table)"),
    ("untagged enum SigmaSpec", "a sigma (a number, or a list of numbers)"),
    ("struct Requirements", "a requirements file of [[requirement]] tables"),
    ("struct Requirement", "a [[requirement]] table"),
    ("expected usize", "expected a whole number >= 0"),
    ("expected u64", "expected a whole number >= 0"),
    ("expected f64", "expected a number"),
    ("expected a sequence", "expected a list (an array, or [[...]] tables)"),
    ("wanted string or table", "expected a name in quotes"),
    ("invalid type: map", "invalid type: table"),
    ("invalid type: sequence", "invalid type: array"),
    ("unit variant", "name"),
    ("string only", "a name in quotes"),
];

/// A `toml` or `serde_json` message in the user's words: the Rust type names serde shows
/// (`expected struct GravitySpec`, `expected struct Scenario with 12 elements`, `expected usize`)
/// become what the file holds there (`the [gravity] section`, `a whole number >= 0`).
#[must_use]
pub fn in_user_words(message: &str) -> String {
    let mut out = message.to_owned();
    for (internal, words) in SERDE_WORDS {
        if out.contains(internal) {
            out = out.replace(internal, words);
        }
    }
    // Any other struct a sequence was read into: its number of fields means nothing to a user.
    while let Some(start) = out.find("struct ") {
        let rest = &out[start + "struct ".len()..];
        let name_end = rest.find(|c: char| !c.is_alphanumeric() && c != '_').unwrap_or(rest.len());
        let mut end = start + "struct ".len() + name_end;
        if let Some(with) = out[end..].strip_prefix(" with ") {
            if let Some(elements) = with.find(" elements").or_else(|| with.find(" element")) {
                end += " with ".len() + elements + if with[elements..].starts_with(" elements") { 9 } else { 8 };
            }
        }
        let name = out[start + "struct ".len()..start + "struct ".len() + name_end].to_owned();
        out.replace_range(start..end, &format!("a table ({name})"));
    }
    out
}

fn column_part(column: &str) -> String {
    if column.is_empty() || column == "-" {
        String::new()
    } else {
        format!(", column {column}")
    }
}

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
