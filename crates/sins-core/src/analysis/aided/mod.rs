//! Aided navigation by linear covariance analysis (docs/METHOD.md section 10): the SINS's error
//! corrected by fixes (GNSS position or velocity, an altimeter, a star tracker, zero velocity on
//! a pad) through an error-state Kalman filter whose model may carry fewer states than the
//! truth; the true covariance, the filter's own, each source's part, and the filter's Monte Carlo.
//!
//! # The `[[aiding]]` and `[filter]` sections of a scenario
//! ```toml
//! [[aiding]]
//! kind = "position"        # "position" | "velocity" | "altitude" | "attitude" | "zero_velocity"
//! every_s = 1.0            # fixes at start_s + k every_s, k >= 1, up to end_s; on the step grid
//! start_s = 0.0            # default: the flight's start; end_s default: its end
//! sigma_m = [2.0, 2.0, 2.0]  # position: inertial x, y, z; with a site north, east, up
//! lever_arm_m = [0.0, 0.0, 0.0]   # the aiding sensor from the IMU, body axes
//! outages_s = [[200.0, 260.0]]    # a fix at t is dropped when a <= t < b
//!
//! [filter]
//! estimate = ["position", "velocity", "attitude", "accelerometer.bias", "gyro.bias"]
//! consider = []            # Schmidt consider states: modelled, not corrected
//! ```
mod discrete;
mod fixes;
mod layout;
mod lincov;
mod monte_carlo;
mod spec;
mod statistics;

pub use layout::*;
pub(crate) use lincov::{aided_covariance, Keep, Setup};
pub use lincov::{AidedCovariance, NavVector};
pub use monte_carlo::*;
pub use spec::*;
pub use statistics::AidedStatistics;
pub(crate) use statistics::{aided_statistics, component_maps};
