//! The scenario file ([`Scenario`]: serde types of TOML and JSON), building the run's inputs from it,
//! and the CSV files read and written.
mod scenario;

pub use scenario::*;
