//! The state of the aided covariance (docs/METHOD.md section 10): the navigation error in the phi
//! form of section 8, `x = (phi, dV, dR)`, the random constants that have a spread, and the
//! Gauss-Markov and random-walk bias states that have a process; which of them the filter models
//! and which it corrects.
use crate::analysis::{Aided, AidingKind, Uncertainty};
use crate::error::{Result, SinsError};
use crate::model::{NoiseModel, Process, SourceModel, Triad, NOISE_SOURCE_NAMES};
use crate::run::GROUPS;

/// Rows of the navigation error `(phi, dV, dR)`, the first states.
pub const NAV_STATES: usize = 9;

/// The navigation blocks' names in `[filter]` and their first state.
pub const NAV_BLOCKS: [(&str, usize); 3] = [("attitude", 0), ("velocity", 3), ("position", 6)];

/// The noise processes that have a state, as `[filter]` names them.
pub const BIAS_PROCESS_NAMES: [&str; 4] = [
    "gyro.bias_instability",
    "gyro.rate_random_walk",
    "accelerometer.bias_instability",
    "accelerometer.acceleration_random_walk",
];

/// A bias state of the noise: where it sits and what drives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasSlot {
    /// Its index in the state.
    pub state: usize,
    /// Its source, in the order of [`NOISE_SOURCE_NAMES`].
    pub source: usize,
    /// The process.
    pub model: SourceModel,
}

impl BiasSlot {
    /// The navigation block it drives (`phi` for a gyro, `dV` for an accelerometer).
    #[must_use]
    pub fn block(&self) -> usize {
        if self.model.triad == Triad::Gyro {
            0
        } else {
            3
        }
    }
}

/// The states and the filter's view of them.
#[derive(Debug, Clone, PartialEq)]
pub struct StateLayout {
    /// The random constants that are states: indices into the article's parameters (0..24, the
    /// sensor errors with a spread), at states `NAV_STATES..`.
    pub constants: Vec<usize>,
    /// The bias states of the noise, after the constants.
    pub biases: Vec<BiasSlot>,
    /// Whether the filter carries each state (estimated or considered).
    pub modelled: Vec<bool>,
    /// Whether the filter corrects each state (estimated).
    pub corrected: Vec<bool>,
}

fn group_name(source: usize) -> &'static str {
    let name = NOISE_SOURCE_NAMES[source];
    &name[..name.len() - 2]
}

fn filter_error(list: &str, k: usize, reason: String) -> SinsError {
    SinsError::Invalid { field: format!("filter.{list}[{k}]"), reason }
}

impl StateLayout {
    /// The layout for `uncertainty` and `noise`, with the filter of `aided`; refuses an unknown
    /// name, a name in both lists, a source named that has no spread or process, and an attitude
    /// aiding whose filter does not estimate the attitude.
    pub fn new(uncertainty: &Uncertainty, noise: &NoiseModel, aided: &Aided) -> Result<Self> {
        let constants: Vec<usize> = (0..24).filter(|&j| uncertainty.spread_si[j] > 0.0).collect();
        let mut biases = Vec::new();
        let mut state = NAV_STATES + constants.len();
        for (source, model) in noise.sources().into_iter().enumerate() {
            if model.process != Process::White && model.is_active() {
                biases.push(BiasSlot { state, source, model });
                state += 1;
            }
        }
        let dim = state;
        let mut out = Self { constants, biases, modelled: vec![false; dim], corrected: vec![false; dim] };
        let default_estimate: Vec<String>;
        let estimate: &[String] = if let Some(e) = &aided.filter.estimate {
            e
        } else {
            default_estimate = out.default_estimate();
            &default_estimate
        };
        for (list, names, corrected) in [("estimate", estimate, true), ("consider", &aided.filter.consider[..], false)]
        {
            for (k, name) in names.iter().enumerate() {
                let states = out.states_named(name).map_err(|reason| filter_error(list, k, reason))?;
                if states.is_empty() {
                    return Err(filter_error(
                        list,
                        k,
                        format!("'{name}' has no spread in [uncertainty] (or no process in its noise): there is nothing to model"),
                    ));
                }
                for s in states {
                    if out.modelled[s] {
                        return Err(filter_error(list, k, format!("'{name}' is named twice in [filter]")));
                    }
                    out.modelled[s] = true;
                    out.corrected[s] = corrected;
                }
            }
        }
        for (i, a) in aided.aidings.iter().enumerate() {
            if a.kind == AidingKind::Attitude && !out.corrected[0] {
                return Err(SinsError::Invalid {
                    field: format!("aiding[{i}].kind"),
                    reason:
                        "attitude fixes need the filter to estimate the attitude: add \"attitude\" to [filter] estimate"
                            .into(),
                });
            }
        }
        Ok(out)
    }

    /// Number of states.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.modelled.len()
    }

    /// The default `estimate`: the navigation error, the two biases that have a spread, and the
    /// noise's bias states.
    #[must_use]
    pub fn default_estimate(&self) -> Vec<String> {
        let mut out: Vec<String> = ["position", "velocity", "attitude"].map(String::from).to_vec();
        for group in ["accelerometer.bias", "gyro.bias"] {
            if self.states_named(group).is_ok_and(|s| !s.is_empty()) {
                out.push(group.into());
            }
        }
        for process in BIAS_PROCESS_NAMES {
            if self.biases.iter().any(|b| group_name(b.source) == process) {
                out.push(process.into());
            }
        }
        out
    }

    /// The states a `[filter]` name stands for (empty: a source without a spread); an unknown
    /// name is refused, listing the known ones.
    fn states_named(&self, name: &str) -> std::result::Result<Vec<usize>, String> {
        if let Some((_, first)) = NAV_BLOCKS.iter().find(|(n, _)| *n == name) {
            return Ok((*first..first + 3).collect());
        }
        if let Some((_, range)) = GROUPS[..6].iter().find(|(n, _)| *n == name) {
            return Ok(self
                .constants
                .iter()
                .enumerate()
                .filter(|(_, j)| range.contains(j))
                .map(|(k, _)| NAV_STATES + k)
                .collect());
        }
        if BIAS_PROCESS_NAMES.contains(&name) {
            return Ok(self.biases.iter().filter(|b| group_name(b.source) == name).map(|b| b.state).collect());
        }
        let known: Vec<&str> = NAV_BLOCKS
            .iter()
            .map(|(n, _)| *n)
            .chain(GROUPS[..6].iter().map(|(n, _)| *n))
            .chain(BIAS_PROCESS_NAMES)
            .collect();
        Err(format!("unknown state '{name}': the states are {}", known.join(", ")))
    }

    /// True when the filter carries every state (then its covariance is the truth's).
    #[must_use]
    pub fn models_everything(&self) -> bool {
        self.modelled.iter().all(|m| *m)
    }
}
