//! The files: the scenario ([`Scenario`]: serde types of TOML and JSON), the run's inputs built from
//! it ([`Scenario::to_problem`], [`Scenario::inputs`]), the `[uncertainty]` section turned into SI,
//! the CSV files read (a flight table, a trajectory) and the CSV files written, atomically.
//!
//! ```
//! use sins_core::Scenario;
//!
//! // Unknown keys are errors naming the key, so a misspelt key never becomes a default.
//! let e = Scenario::from_toml_str("duration_s = 1.0\nstep_s = 0.1\nstep = 0.2\n").unwrap_err();
//! assert!(e.to_string().contains("step"), "{e}");
//! ```
mod aiding;
mod build;
mod csv_read;
mod csv_write;
mod scenario;
mod uncertainty;

pub use aiding::*;
pub use csv_read::*;
pub use scenario::*;
