//! `sins.sensitivity`, `sins.budget`, `sins.variance_budget`, `sins.statistics` and `sins.check`:
//! the error budget, the statistics and the requirements verdict of `sins_core::{sensitivity,
//! budget, statistics, requirements}`, as Python objects holding numpy arrays. Every computation
//! runs with the interpreter released and behind the panic guard; the numerics are all in the core.
//!
//! Files: `sensitivities` (`sins.sensitivity`), `budgets` (`sins.budget`, `sins.variance_budget`),
//! `stats` (`sins.statistics`), `earth_stats` (its `earth`), `requirements` (`sins.check`), and `arrays`, the conversions they
//! share. (A file cannot share its name with the `#[pyfunction]` it holds: the macro defines a
//! module of the function's name, which the re-export below would clash with.)
mod arrays;
mod budgets;
mod earth_stats;
mod requirements;
mod sensitivities;
mod stats;

pub(crate) use budgets::{budget, variance_budget, PyBudget, PyInfluenceTable, PyVarianceBudget};
pub(crate) use earth_stats::{PyEarthStatistics, PyNedStatistics};
pub(crate) use requirements::{check, PyVerdict};
pub(crate) use sensitivities::{sensitivity, PySensitivity};
pub(crate) use stats::{statistics, statistics_object, stats_rows, PyStatistics, StatsAt};
