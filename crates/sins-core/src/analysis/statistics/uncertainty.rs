//! The spread of the random constants in SI ([`Uncertainty`]): the distribution of every article
//! parameter (bias, scale, non-orthogonality per axis, initial errors), its 1-sigma or half-width,
//! and the mean the samples are drawn around (the problem's present values).
use crate::error::{Result, SinsError};
use crate::run::{ArticleParameters, AttitudeParametrization, Problem, ARTICLE_PARAMETERS};
use serde::{Deserialize, Serialize};

/// The distribution of every uncertain parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Normal; the values are 1-sigma.
    Normal,
    /// Uniform on `[mean - w, mean + w]`; the values are the half-widths `w`.
    Uniform,
}

/// The uncertainty in SI, in the order of [`ArticleParameters::values`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// The distribution of every parameter.
    pub distribution: Distribution,
    /// 1-sigma (normal) or half-width (uniform) per parameter, SI (m/s^2, 1, rad, rad/s, m, m/s,
    /// rad).
    pub spread_si: [f64; ARTICLE_PARAMETERS],
    /// How the attitude spread is given (`None`: not given, zero).
    pub attitude: Option<AttitudeParametrization>,
}

/// The largest initial position spread `io::UncertaintySpec::to_uncertainty` accepts, m (1e10 m).
pub const MAX_POSITION_SPREAD_M: f64 = 1e10;
/// The largest initial velocity spread accepted, m/s (1e8 m/s, a third of the speed of light).
pub const MAX_VELOCITY_SPREAD_M_S: f64 = 1e8;
/// The largest initial attitude spread accepted, rad (1e3 rad; the model is one of small angles).
pub const MAX_ATTITUDE_SPREAD_RAD: f64 = 1e3;

impl Uncertainty {
    /// The standard deviation of each parameter: the spread (normal) or `half_width / sqrt(3)`
    /// (uniform).
    #[must_use]
    pub fn standard_deviation(&self) -> [f64; ARTICLE_PARAMETERS] {
        match self.distribution {
            Distribution::Normal => self.spread_si,
            Distribution::Uniform => self.spread_si.map(|w| w / 3.0_f64.sqrt()),
        }
    }

    /// The mean of the samples: the problem's present values, with the attitude error read as
    /// the uncertainty gives it. A problem whose initial attitude error is zero takes the
    /// uncertainty's parametrization; a nonzero one in the other parametrization is an error.
    pub fn mean_for(&self, problem: &Problem) -> Result<ArticleParameters> {
        let mut mean = ArticleParameters::from_problem(problem);
        if let Some(kind) = self.attitude {
            if kind != mean.attitude {
                if mean.values[30..].iter().any(|v| *v != 0.0) {
                    return Err(SinsError::Invalid {
                        field: "uncertainty.initial_errors".into(),
                        reason: format!(
                            "the attitude spread is given as {} but the initial attitude error as {}; use the same key",
                            key(kind),
                            key(mean.attitude)
                        ),
                    });
                }
                mean.attitude = kind;
            }
        }
        Ok(mean)
    }

    /// True when any parameter of group `g` (index into [`crate::run::GROUPS`]) has a
    /// spread.
    #[must_use]
    pub fn group_is_uncertain(&self, g: usize) -> bool {
        crate::run::GROUPS[g].1.clone().any(|j| self.spread_si[j] != 0.0)
    }
}

fn key(kind: AttitudeParametrization) -> &'static str {
    match kind {
        AttitudeParametrization::Angles => "attitude_deg",
        AttitudeParametrization::Rotation => "rotation_rad",
    }
}
