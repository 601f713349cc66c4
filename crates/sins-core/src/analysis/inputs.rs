//! What every analysis reads, once: the problem, the random constants' spread and the sensor noise,
//! in SI ([`Inputs`], built from a scenario by `Scenario::inputs`), and what the statistics' Monte
//! Carlos run ([`MonteCarloPlan`]).
use crate::analysis::{Aided, OutputRows, Uncertainty};
use crate::error::{Result, SinsError};
use crate::model::NoiseModel;
use crate::run::Problem;

/// The inputs of every analysis: a run and what is random about it.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The run: flight, sensor errors (the means of the random constants), initial errors, step.
    pub problem: Problem,
    /// The spread of the random constants (`[uncertainty]`), if any.
    pub uncertainty: Option<Uncertainty>,
    /// The sensors' random processes (zero: none).
    pub noise: NoiseModel,
    /// The fixes that aid the SINS and the filter's model (`[[aiding]]`, `[filter]`), if any.
    pub aiding: Option<Aided>,
}

impl Inputs {
    /// A problem with nothing random about it.
    #[must_use]
    pub fn new(problem: Problem) -> Self {
        Self { problem, uncertainty: None, noise: NoiseModel::default(), aiding: None }
    }

    /// The same inputs with the random constants spread as `uncertainty`.
    #[must_use]
    pub fn with_uncertainty(self, uncertainty: Uncertainty) -> Self {
        Self { uncertainty: Some(uncertainty), ..self }
    }

    /// The same inputs aided as `aiding`.
    #[must_use]
    pub fn with_aiding(self, aiding: Aided) -> Self {
        Self { aiding: Some(aiding), ..self }
    }

    /// The same inputs with the sensor noise `noise`.
    #[must_use]
    pub fn with_noise(self, noise: NoiseModel) -> Self {
        Self { noise, ..self }
    }

    /// The uncertainty an analysis needs; without one the error says which (`what`, e.g.
    /// "statistics need one").
    pub fn required_uncertainty(&self, what: &str) -> Result<&Uncertainty> {
        self.uncertainty.as_ref().ok_or_else(|| SinsError::Invalid {
            field: "uncertainty".into(),
            reason: format!("the scenario has no [uncertainty] section; {what}"),
        })
    }
}

/// The end of the error for statistics asked of inputs without an uncertainty.
pub(crate) const STATISTICS_NEED_ONE: &str = "statistics need one";

/// The Monte Carlos of the statistics: `runs` samples of the linear model and `nonlinear_runs` of
/// the exact error (0: none), drawn with `seed`, evaluated at `rows`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MonteCarloPlan {
    /// Samples of the linear model.
    pub runs: usize,
    /// The seed of every draw (samples are keyed by seed and sample index).
    pub seed: u64,
    /// Samples of the exact error.
    pub nonlinear_runs: usize,
    /// The output rows evaluated.
    pub rows: OutputRows,
}

impl MonteCarloPlan {
    /// `runs` linear and `nonlinear_runs` exact samples with `seed`, at every output row.
    #[must_use]
    pub fn new(runs: usize, seed: u64, nonlinear_runs: usize) -> Self {
        Self { runs, seed, nonlinear_runs, rows: OutputRows::All }
    }

    /// The same plan evaluated at `rows`.
    #[must_use]
    pub fn at(self, rows: OutputRows) -> Self {
        Self { rows, ..self }
    }
}

impl Default for MonteCarloPlan {
    /// No Monte Carlo: the covariance alone, at every output row.
    fn default() -> Self {
        Self::new(0, 0, 0)
    }
}
