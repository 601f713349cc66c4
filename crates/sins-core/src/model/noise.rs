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
use crate::io::{Scenario, UncertaintySpec};
use crate::units::{
    DEG_PER_H, DEG_PER_H_PER_RT_H, DEG_PER_H_PER_RT_HZ, DEG_PER_RT_H, DEG_PER_S_PER_RT_HZ, MICRO_G, MICRO_G_PER_RT_HZ,
    M_S2_PER_RT_H, M_S_PER_RT_H,
};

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

fn check_value(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(SinsError::NonFinite { field: field.into(), value: v });
    }
    if v < 0.0 {
        return Err(SinsError::OutOfRange { field: field.into(), value: v, reason: "must be >= 0".into() });
    }
    Ok(())
}

fn correlation_error(field: &str, v: f64) -> SinsError {
    SinsError::OutOfRange {
        field: field.into(),
        value: v,
        reason:
            "a Gauss-Markov correlation time is never negative, and must be > 0 s where its bias instability is nonzero"
                .into(),
    }
}

/// Converts one key's values: checked finite and >= 0, times `unit`.
fn convert(field: &str, values: Option<[f64; 3]>, unit: f64) -> Result<Option<[f64; 3]>> {
    let Some(values) = values else { return Ok(None) };
    for (i, v) in values.iter().enumerate() {
        check_value(&format!("{field}[{i}]"), *v)?;
    }
    Ok(Some(values.map(|v| v * unit)))
}

/// One of several spellings of a key, each `(key, values, unit)`: an error naming two of them
/// when more than one is given.
fn one_of(section: &str, spellings: &[(&str, Option<[f64; 3]>, f64)]) -> Result<[f64; 3]> {
    let given: Vec<&str> = spellings.iter().filter(|(_, v, _)| v.is_some()).map(|(k, _, _)| *k).collect();
    if let [first, second, ..] = given[..] {
        return Err(SinsError::Invalid {
            field: format!("{section}.{first}"),
            reason: format!("give {section}.{first} or {section}.{second}, not both"),
        });
    }
    for (key, values, unit) in spellings {
        if let Some(si) = convert(&format!("{section}.{key}"), *values, *unit)? {
            return Ok(si);
        }
    }
    Ok([0.0; 3])
}

/// The Gauss-Markov pair: sigma (SI) and correlation times, checked together. A correlation time
/// is required (> 0) only where its sigma is nonzero; elsewhere it may be 0 or absent, as `sins allan`
/// prints it for an axis whose bias the record cannot see.
fn gauss_markov(section: &str, sigma_key: &str, sigma: [f64; 3], correlation: Option<[f64; 3]>) -> Result<[f64; 3]> {
    let key = format!("{section}.bias_correlation_s");
    let Some(t) = correlation else {
        if let Some(i) = sigma.iter().position(|s| *s > 0.0) {
            return Err(SinsError::Invalid {
                field: key,
                reason: format!("{section}.{sigma_key}[{i}] is nonzero: its correlation time is required"),
            });
        }
        return Ok([0.0; 3]);
    };
    for (i, v) in t.iter().enumerate() {
        let field = format!("{key}[{i}]");
        if !v.is_finite() {
            return Err(SinsError::NonFinite { field, value: *v });
        }
        if *v < 0.0 || (*v == 0.0 && sigma[i] > 0.0) {
            return Err(correlation_error(&field, *v));
        }
    }
    Ok(t)
}

impl UncertaintySpec {
    /// The noise processes of `[uncertainty.gyro]` and `[uncertainty.accelerometer]` in SI. Errors
    /// name the key (`uncertainty.gyro.bias_correlation_s[2]`): a negative or non-finite value, a
    /// correlation time <= 0 or missing where its bias instability is nonzero, both spellings of
    /// one key.
    pub fn noise_si(&self) -> Result<NoiseModel> {
        let (g, a) = (&self.gyro, &self.accelerometer);
        let gs = "uncertainty.gyro";
        let gyro_sigma =
            convert(&format!("{gs}.bias_instability_deg_h"), g.bias_instability_deg_h, DEG_PER_H)?.unwrap_or_default();
        let gyro = TriadNoise {
            white: one_of(
                gs,
                &[
                    ("angle_random_walk_deg_rt_h", g.angle_random_walk_deg_rt_h, DEG_PER_RT_H),
                    ("angle_random_walk_deg_h_rt_hz", g.angle_random_walk_deg_h_rt_hz, DEG_PER_H_PER_RT_HZ),
                    ("angle_random_walk_deg_s_rt_hz", g.angle_random_walk_deg_s_rt_hz, DEG_PER_S_PER_RT_HZ),
                ],
            )?,
            bias_sigma: gyro_sigma,
            correlation_s: gauss_markov(gs, "bias_instability_deg_h", gyro_sigma, g.bias_correlation_s)?,
            random_walk: convert(
                &format!("{gs}.rate_random_walk_deg_h_rt_h"),
                g.rate_random_walk_deg_h_rt_h,
                DEG_PER_H_PER_RT_H,
            )?
            .unwrap_or_default(),
        };
        let as_ = "uncertainty.accelerometer";
        let white = one_of(
            as_,
            &[
                ("velocity_random_walk_m_s_rt_h", a.velocity_random_walk_m_s_rt_h, M_S_PER_RT_H),
                ("velocity_random_walk_ug_rt_hz", a.velocity_random_walk_ug_rt_hz, MICRO_G_PER_RT_HZ),
            ],
        )?;
        let accel_sigma = one_of(
            as_,
            &[
                ("bias_instability_m_s2", a.bias_instability_m_s2, 1.0),
                ("bias_instability_ug", a.bias_instability_ug, MICRO_G),
            ],
        )?;
        let sigma_key = if a.bias_instability_ug.is_some() { "bias_instability_ug" } else { "bias_instability_m_s2" };
        let accelerometer = TriadNoise {
            white,
            bias_sigma: accel_sigma,
            correlation_s: gauss_markov(as_, sigma_key, accel_sigma, a.bias_correlation_s)?,
            random_walk: convert(
                &format!("{as_}.acceleration_random_walk_m_s2_rt_h"),
                a.acceleration_random_walk_m_s2_rt_h,
                M_S2_PER_RT_H,
            )?
            .unwrap_or_default(),
        };
        Ok(NoiseModel { gyro, accelerometer })
    }
}

impl Scenario {
    /// The noise processes of the `[uncertainty]` section in SI (zero without one).
    pub fn noise_si(&self) -> Result<NoiseModel> {
        self.uncertainty.as_ref().map_or(Ok(NoiseModel::default()), UncertaintySpec::noise_si)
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
