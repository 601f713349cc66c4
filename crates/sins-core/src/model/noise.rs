//! Random sensor errors that change in time (docs/METHOD.md section 8): per axis of each triad,
//! independent of each other and of the random constants, added to the sensor errors of section 3.
//!
//! | process | model | SI parameter |
//! |---|---|---|
//! | white noise (angle / velocity random walk) | `n`, two-sided PSD `N^2` | `N`: rad/sqrt(s), m/s/sqrt(s) |
//! | bias instability (first-order Gauss-Markov) | `b' = -b/T + w`, `b(0) ~ N(0, s^2)`, PSD of `w` = `2 s^2/T` | `s`: rad/s, m/s^2; `T`: s |
//! | rate / acceleration random walk | `b' = w`, `b(0) = 0`, PSD `K^2` | `K`: rad/s/sqrt(s), m/s^2/sqrt(s) |
//!
//! The scenario gives them in `[uncertainty.gyro]` and `[uncertainty.accelerometer]` in datasheet
//! units, converted here once (the constants of [`crate::units`]). They are always Gaussian,
//! whatever `distribution` says of the constants. [`NOISE_SOURCE_NAMES`] lists the 18 sources.
use crate::error::{Result, SinsError};

/// Number of independent noise sources: 3 processes x 3 axes x 2 triads.
pub const NOISE_SOURCES: usize = 18;

/// Number of time-correlated bias states (Gauss-Markov and random walk, per axis and triad).
pub const BIAS_STATES: usize = 12;

/// The sources, in the order of every per-source array: per triad (gyro first) white noise,
/// Gauss-Markov bias, random walk, each on x, y, z.
pub const NOISE_SOURCE_NAMES: [&str; NOISE_SOURCES] = [
    "gyro.angle_random_walk.x",
    "gyro.angle_random_walk.y",
    "gyro.angle_random_walk.z",
    "gyro.bias_instability.x",
    "gyro.bias_instability.y",
    "gyro.bias_instability.z",
    "gyro.rate_random_walk.x",
    "gyro.rate_random_walk.y",
    "gyro.rate_random_walk.z",
    "accelerometer.velocity_random_walk.x",
    "accelerometer.velocity_random_walk.y",
    "accelerometer.velocity_random_walk.z",
    "accelerometer.bias_instability.x",
    "accelerometer.bias_instability.y",
    "accelerometer.bias_instability.z",
    "accelerometer.acceleration_random_walk.x",
    "accelerometer.acceleration_random_walk.y",
    "accelerometer.acceleration_random_walk.z",
];

/// Which triad a source acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Triad {
    /// Added to the measured rate `omega`: drives `phi' = A d_omega`.
    Gyro,
    /// Added to the measured specific force `W`: drives `dV' = A dW`.
    Accelerometer,
}

/// The kind of a source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Process {
    /// White noise on the rate or the specific force.
    White,
    /// First-order Gauss-Markov bias, stationary from the start.
    GaussMarkov,
    /// Random walk bias, zero at the start.
    RandomWalk,
}

/// The noise of one triad, SI, per axis. Zero everywhere means no noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TriadNoise {
    /// White-noise density `N` (square root of the two-sided PSD): rad/sqrt(s) or m/s/sqrt(s).
    pub white: [f64; 3],
    /// Gauss-Markov sigma `s`: rad/s or m/s^2.
    pub bias_sigma: [f64; 3],
    /// Gauss-Markov correlation time `T`, s (used where `bias_sigma` is nonzero).
    pub correlation_s: [f64; 3],
    /// Random-walk density `K`: rad/s/sqrt(s) or m/s^2/sqrt(s).
    pub random_walk: [f64; 3],
}

/// The noise of both triads, SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseModel {
    /// Gyro noise (rad/s based).
    pub gyro: TriadNoise,
    /// Accelerometer noise (m/s^2 based).
    pub accelerometer: TriadNoise,
}

/// One source in the form the propagation and the sampling use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourceModel {
    /// The triad it acts on.
    pub triad: Triad,
    /// Its process.
    pub process: Process,
    /// Its body axis, 0..3.
    pub axis: usize,
    /// Its bias state (index into the [`BIAS_STATES`]), for a Gauss-Markov or random walk.
    pub bias_state: Option<usize>,
    /// White noise: its PSD `N^2`; a bias: the PSD of its driving noise (`2 s^2 / T`, `K^2`).
    pub psd: f64,
    /// A bias: `1/T` (0 for a random walk), 1/s.
    pub decay_per_s: f64,
    /// A bias: its initial variance (`s^2`, 0 for a random walk).
    pub initial_variance: f64,
    /// The Gauss-Markov sigma `s` (0 for the others).
    pub sigma: f64,
}

impl SourceModel {
    /// True when the source contributes anything.
    #[must_use]
    pub fn is_active(&self) -> bool {
        self.psd > 0.0 || self.initial_variance > 0.0
    }
}

impl NoiseModel {
    /// Source `j` (in the order of [`NOISE_SOURCE_NAMES`]).
    #[must_use]
    pub fn source(&self, j: usize) -> SourceModel {
        let (triad, noise) =
            if j < 9 { (Triad::Gyro, &self.gyro) } else { (Triad::Accelerometer, &self.accelerometer) };
        let local = j % 9;
        let axis = local % 3;
        let offset = if triad == Triad::Gyro { 0 } else { 6 };
        match local / 3 {
            0 => SourceModel {
                triad,
                process: Process::White,
                axis,
                bias_state: None,
                psd: noise.white[axis].powi(2),
                decay_per_s: 0.0,
                initial_variance: 0.0,
                sigma: 0.0,
            },
            1 => {
                let (s, t) = (noise.bias_sigma[axis], noise.correlation_s[axis]);
                let active = s > 0.0;
                SourceModel {
                    triad,
                    process: Process::GaussMarkov,
                    axis,
                    bias_state: Some(offset + axis),
                    psd: if active { 2.0 * s * s / t } else { 0.0 },
                    decay_per_s: if active { 1.0 / t } else { 0.0 },
                    initial_variance: s * s,
                    sigma: s,
                }
            }
            _ => SourceModel {
                triad,
                process: Process::RandomWalk,
                axis,
                bias_state: Some(offset + 3 + axis),
                psd: noise.random_walk[axis].powi(2),
                decay_per_s: 0.0,
                initial_variance: 0.0,
                sigma: 0.0,
            },
        }
    }

    /// All 18 sources.
    #[must_use]
    pub fn sources(&self) -> [SourceModel; NOISE_SOURCES] {
        std::array::from_fn(|j| self.source(j))
    }

    /// True when no source contributes.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        !self.sources().iter().any(SourceModel::is_active)
    }

    /// The model with source `j` alone (every other source zero).
    #[must_use]
    pub fn only(&self, j: usize) -> Self {
        let mut out = Self::default();
        let (from, to) =
            if j < 9 { (&self.gyro, &mut out.gyro) } else { (&self.accelerometer, &mut out.accelerometer) };
        let axis = j % 3;
        match (j % 9) / 3 {
            0 => to.white[axis] = from.white[axis],
            1 => {
                to.bias_sigma[axis] = from.bias_sigma[axis];
                to.correlation_s[axis] = from.correlation_s[axis];
            }
            _ => to.random_walk[axis] = from.random_walk[axis],
        }
        out
    }

    /// Checks a model built in code: every value finite and >= 0, a correlation time > 0 wherever
    /// its Gauss-Markov sigma is nonzero. Errors name the SI field (`noise.gyro.correlation_s[2]`).
    pub fn validate(&self) -> Result<()> {
        for (name, t) in [("gyro", &self.gyro), ("accelerometer", &self.accelerometer)] {
            for (field, values) in [
                ("white", &t.white),
                ("bias_sigma", &t.bias_sigma),
                ("correlation_s", &t.correlation_s),
                ("random_walk", &t.random_walk),
            ] {
                for (i, v) in values.iter().enumerate() {
                    check_value(&format!("noise.{name}.{field}[{i}]"), *v)?;
                }
            }
            for i in 0..3 {
                if t.bias_sigma[i] > 0.0 && t.correlation_s[i] <= 0.0 {
                    return Err(correlation_error(&format!("noise.{name}.correlation_s[{i}]"), t.correlation_s[i]));
                }
            }
        }
        Ok(())
    }
}

pub(crate) fn check_value(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(SinsError::NonFinite { field: field.into(), value: v });
    }
    if v < 0.0 {
        return Err(SinsError::OutOfRange { field: field.into(), value: v, reason: "must be >= 0".into() });
    }
    Ok(())
}

pub(crate) fn correlation_error(field: &str, v: f64) -> SinsError {
    SinsError::OutOfRange {
        field: field.into(),
        value: v,
        reason:
            "a Gauss-Markov correlation time is never negative, and must be > 0 s where its bias instability is nonzero"
                .into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_keeps_one_source_and_the_sources_partition_the_model() {
        let t =
            TriadNoise { white: [1.0, 2.0, 3.0], bias_sigma: [4.0; 3], correlation_s: [5.0; 3], random_walk: [6.0; 3] };
        let m = NoiseModel { gyro: t, accelerometer: t };
        for j in 0..NOISE_SOURCES {
            let only = m.only(j);
            for k in 0..NOISE_SOURCES {
                assert_eq!(only.source(k).is_active(), k == j, "{j} {k}");
            }
            assert_eq!(only.source(j), m.source(j));
        }
        assert!((m.source(4).psd - 2.0 * 16.0 / 5.0).abs() < 1e-15);
        assert_eq!(m.source(16).bias_state, Some(10));
    }
}
