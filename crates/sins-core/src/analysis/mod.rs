//! What a user asks of many runs: which error dominates ([`Budget`], [`VarianceBudget`]), how the
//! errors spread over the uncertainty and the sensor noise ([`Statistics`]), and whether a sensor set
//! meets a required accuracy ([`Verdict`]).
mod budget;
mod inputs;
mod requirements;
mod statistics;
mod variance_budget;
mod verdict;

pub use budget::*;
pub use inputs::*;
pub use requirements::*;
pub use statistics::*;
pub use variance_budget::*;
pub use verdict::*;
