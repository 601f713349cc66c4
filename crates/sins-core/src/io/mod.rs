//! The files: the scenario ([`Scenario`]: serde types of TOML and JSON), the run's inputs built from
//! it ([`Scenario::to_problem`], [`Scenario::inputs`]), the `[uncertainty]` section turned into SI,
//! the CSV files read (a flight table, a trajectory) and the CSV files written, atomically.
mod build;
mod csv_read;
mod csv_write;
mod scenario;
mod uncertainty;

pub use csv_read::*;
pub use scenario::*;
