//! What a user asks of many runs: which error dominates ([`Budget`], [`VarianceBudget`]), how the
//! errors spread over the uncertainty and the sensor noise ([`Statistics`]), and whether a sensor set
//! meets a required accuracy ([`Verdict`]).
//!
//! ```
//! use sins_core::analysis::{statistics, MonteCarloPlan};
//! use sins_core::Scenario;
//!
//! // A gyro bias of 1 deg/h (1 sigma) on each axis, over 60 s of a constant-thrust flight.
//! let scenario = Scenario::from_toml_str(
//!     "duration_s = 60.0\nstep_s = 0.1\noutput_every = 100\n[flight]\n[[flight.segment]]\n\
//!      duration_s = 60.0\naccel_m_s2 = [20.0, 0.0, 0.0]\n[uncertainty]\ndistribution = \"normal\"\n\
//!      [uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n",
//! )?;
//! // The covariance alone (no Monte Carlo): the attitude error phi grows as the bias times t.
//! let stats = statistics(&scenario.inputs()?, &MonteCarloPlan::default())?;
//! let end = stats.covariance.sigma.last().expect("rows");
//! let expected_rad = 1.0_f64.to_radians() / 3600.0 * 60.0;
//! assert!((end[9] - expected_rad).abs() < 1e-9 * expected_rad);
//! # Ok::<(), sins_core::SinsError>(())
//! ```
mod aided;
mod budget;
mod horizontal;
mod inputs;
mod requirements;
mod statistics;
mod variance_budget;
mod verdict;

pub use aided::*;
pub use budget::*;
pub use horizontal::*;
pub use inputs::*;
pub use requirements::*;
pub use statistics::*;
pub use variance_budget::*;
pub use verdict::*;
